"""The on-disk kernel cache: keyed on every kernel source (no stale kernels), kept where users
install (a read-only site-packages falls back to a per-user folder), and optional (no writable
folder: one warning, and the kernels still compile).

Each case runs fresh Python processes on a copy of the package, since what is tested is what
the next process finds on disk. The kernel run is the vertex stage (renderer/kernels/vertex.py),
which inlines the work-queue helper from another file (renderer/kernels/work_queue.py): the
case Numba's own cache gets wrong, as it keys a kernel on its own file only.
"""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Project 5 points with the vertex kernel; print the first clip-space x, whether this process
# compiled the kernel or loaded it from the cache, and the folder its cache lives in.
PROBE = r"""
import numpy as np
from renderer.kernels import vertex
from renderer.kernels.jit import cache_folder
from renderer.tile_threads import run_workers
world = np.arange(15, dtype=np.float64).reshape(5, 3) + 1.0
rel = np.zeros((5, 3), np.float32)
clip = np.zeros((5, 4))
run_workers(vertex.project_vertices, 1, world, np.zeros(3), np.eye(4), rel, clip)
hits = sum(vertex.project_vertices.stats.cache_hits.values())
print(clip[0, 0], "hit" if hits else "compiled", cache_folder())
"""


def _copy_package(dest: Path) -> Path:
    """A copy of the renderer package (sources only) under dest, importable from dest."""
    shutil.copytree(ROOT / "renderer", dest / "renderer",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    return dest


def _run(code: str, pythonpath: Path, env_extra: dict, wrap=None):
    env = {k: v for k, v in os.environ.items()
           if not k.startswith("NUMBA_CACHE") and k != "XDG_CACHE_HOME"}
    env.update(env_extra)
    env["PYTHONPATH"] = str(pythonpath)
    cmd = [sys.executable, "-c", code]
    if wrap is not None:
        cmd = wrap(cmd)
    return subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=pythonpath,
                          timeout=300)


def test_an_edit_to_an_inlined_helper_in_another_file_reaches_the_cached_kernel(tmp_path):
    src = _copy_package(tmp_path / "src")
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    first = _run(PROBE, src, env)
    assert first.returncode == 0, first.stderr
    second = _run(PROBE, src, env)
    assert second.stdout.split()[:2] == [first.stdout.split()[0], "hit"], second.stdout
    x = float(first.stdout.split()[0])
    assert x == 1.0  # world (1, 2, 3) minus the eye at 0 through the identity
    # Mutate the inlined helper only: every unit number moves one on, so the one chunk of 5
    # vertices is never claimed and the output keeps its zeros.
    queue = src / "renderer" / "kernels" / "work_queue.py"
    text = queue.read_text()
    assert "    return _fetch_add(counter, 1)\n" in text
    queue.write_text(text.replace("    return _fetch_add(counter, 1)\n",
                                  "    return _fetch_add(counter, 1) + 1\n"))
    third = _run(PROBE, src, env)
    assert third.returncode == 0, third.stderr
    assert third.stdout.split()[:2] == ["0.0", "compiled"], third.stdout


def _read_only_mounts(paths):
    """Wrap a command so it runs in a private mount namespace where `paths` are read-only."""
    def wrap(cmd):
        mounts = " && ".join(f"mount --bind {p} {p} && mount -o remount,bind,ro {p}" for p in paths)
        return ["unshare", "-m", "--propagation", "private", "sh", "-c",
                f'{mounts} && exec "$@"', "sh", *cmd]
    return wrap


def _can_mount_read_only(tmp_path) -> bool:
    probe = tmp_path / "mount_probe"
    probe.mkdir()
    if shutil.which("unshare") is None:
        return False
    result = subprocess.run(_read_only_mounts([probe])(["sh", "-c", f"! touch {probe}/x"]),
                            capture_output=True)
    return result.returncode == 0


@pytest.fixture(scope="module")
def read_only_install(tmp_path_factory):
    """A non-editable install of the package into a folder that the probes see read-only."""
    tmp_path = tmp_path_factory.mktemp("install")
    if not _can_mount_read_only(tmp_path):
        if os.environ.get("CI"):
            pytest.fail("CI must be able to make read-only bind mounts (root, util-linux unshare)")
        pytest.skip("needs root and unshare to make a read-only site-packages")
    site = tmp_path / "site-packages"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                    "--target", str(site), str(ROOT)],
                   check=True, capture_output=True, timeout=300)
    return site


def test_a_read_only_site_packages_caches_in_the_user_folder(tmp_path, read_only_install):
    home = tmp_path / "home"
    home.mkdir()
    env = {"HOME": str(home)}
    wrap = _read_only_mounts([read_only_install])
    first = _run(PROBE, read_only_install, env, wrap)
    assert first.returncode == 0, first.stderr
    assert "warning" not in first.stderr
    second = _run(PROBE, read_only_install, env, wrap)
    value, how, folder = second.stdout.split()
    assert (value, how) == ("1.0", "hit"), second.stdout
    assert Path(folder).is_relative_to(home / ".cache" / "numba"), folder
    assert any(Path(folder).glob("*.nbc"))


def test_no_writable_cache_folder_warns_once_and_still_renders(tmp_path, read_only_install):
    home = tmp_path / "home"
    home.mkdir()
    env = {"HOME": str(home)}
    wrap = _read_only_mounts([read_only_install, home])
    result = _run(PROBE, read_only_install, env, wrap)
    assert result.returncode == 0, result.stderr
    value, how, folder = result.stdout.split()
    assert (value, how, folder) == ("1.0", "compiled", "None")
    warnings = [line for line in result.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "NUMBA_CACHE_DIR" in warnings[0], result.stderr
    # A command that draws nothing imports no kernel: it works and says nothing of the cache
    # (it used to fail at import with a traceback).
    scene = ROOT / "scenes" / "spot" / "spot.obj"
    cli = _run(f"import sys; from renderer.cli import main; sys.exit(main(['info', {str(scene)!r}]))",
               read_only_install, env, wrap)
    assert cli.returncode == 0, cli.stderr
    assert cli.stderr.strip() == "", cli.stderr


# The PROBE under a file-size limit too small for the vertex kernel's cache file (its data is
# tens of kB): writing it fails with EFBIG (SIGXFSZ ignored, as a full disk fails with ENOSPC).
LIMITED_PROBE = r"""
import resource, signal
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))
""" + PROBE


def test_a_cache_that_cannot_be_written_warns_and_the_kernel_still_runs(tmp_path):
    """A full disk or a file-size limit costs a warning and a compile next run, not the frame;
    and nothing half-written is left for the next process to load."""
    src = _copy_package(tmp_path / "src")
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    limited = _run(LIMITED_PROBE, src, env)
    assert limited.returncode == 0, limited.stderr
    assert limited.stdout.split()[:2] == ["1.0", "compiled"]
    warnings = [line for line in limited.stderr.splitlines() if "could not be saved" in line]
    assert len(warnings) == 1 and "File too large" in warnings[0]
    after = _run(PROBE, src, env)  # no limit: compiles again, with the same result, and saves it
    assert after.returncode == 0, after.stderr
    assert after.stdout.split()[:2] == ["1.0", "compiled"]
    again = _run(PROBE, src, env)
    assert again.stdout.split()[:2] == ["1.0", "hit"]


def test_two_processes_needing_one_kernel_at_once_compile_it_once(tmp_path):
    """Started together on an empty cache folder (as test or cluster workers are), one process
    compiles the kernel and the other waits for it and loads it (renderer/kernels/jit.py)."""
    src = _copy_package(tmp_path / "src")
    env = {k: v for k, v in os.environ.items()
           if not k.startswith("NUMBA_CACHE") and k != "XDG_CACHE_HOME"}
    env.update(NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(src))
    procs = [subprocess.Popen([sys.executable, "-c", PROBE], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=env, cwd=src)
             for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), [err for _, err in outs]
    results = sorted(out.split()[1] for out, _ in outs)
    assert results == ["compiled", "hit"], outs
    assert outs[0][0].split()[0] == outs[1][0].split()[0]  # the same clip-space x
