"""`python -m renderer.pyrender SCRIPT [ARGS...]` (renderer/pyrender/__main__.py): an unchanged
pyrender script runs on this renderer as `python SCRIPT ARGS...` would run it, and
examples/pyrender_offscreen.py through it writes Spot's picture and depth."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import imageio.v3 as iio
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLE = os.path.join(ROOT, "examples", "pyrender_offscreen.py")
SIZE = 128  # small; the facade's default settings, so no kernel variant of its own is compiled


def _run(args, cwd, timeout=600):
    """`python -m renderer.pyrender ARGS` in cwd, with this checkout's package importable."""
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("PYOPENGL_PLATFORM", None)
    return subprocess.run([sys.executable, "-m", "renderer.pyrender", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_the_example_runs_unchanged_from_another_folder(tmp_path):
    proc = _run([EXAMPLE, "spot.png", str(SIZE)], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    color = iio.imread(tmp_path / "spot.png")
    depth = np.load(tmp_path / "spot.depth.npy")
    assert color.shape == (SIZE, SIZE, 3) and color.dtype == np.uint8
    assert depth.shape == (SIZE, SIZE) and depth.dtype == np.float32
    covered = depth > 0
    assert 0.1 < covered.mean() < 0.6  # Spot framed: neither cut off nor a speck
    assert not color[~covered & ~_near(covered)].any()  # bg_color black where nothing is drawn
    assert color[covered].mean() > 40  # lit
    assert f"Spot covers {int(covered.sum())} pixels" in proc.stdout


def _near(mask):
    """Pixels next to the mask (antialiased silhouette pixels may be covered below the depth
    buffer's single sample)."""
    grown = mask.copy()
    for axis in (0, 1):
        for shift in (1, -1):
            grown |= np.roll(mask, shift, axis=axis)
    return grown


def test_argv_path_name_and_exit_status_are_pythons(tmp_path):
    (tmp_path / "helper.py").write_text("VALUE = 42\n")
    script = tmp_path / "probe.py"
    script.write_text(
        "import json, os, sys\n"
        "import helper\n"  # found through sys.path[0], the script's folder
        "import pyrender\n"
        "from pyrender.constants import RenderFlags\n"
        "print(json.dumps({'argv': sys.argv, 'path0': sys.path[0], 'name': __name__,\n"
        "                  'file': __file__, 'helper': helper.VALUE,\n"
        "                  'pyrender': pyrender.__name__, 'flags': RenderFlags.__module__}))\n"
        "sys.exit(int(sys.argv[1]))\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    proc = _run([os.path.join("..", "probe.py"), "3", "--x", "y z"], cwd=elsewhere)
    assert proc.returncode == 3, proc.stderr
    seen = json.loads(proc.stdout)
    assert seen["argv"] == [os.path.join("..", "probe.py"), "3", "--x", "y z"]
    assert os.path.samefile(seen["path0"], tmp_path)
    assert seen["name"] == "__main__" and os.path.samefile(seen["file"], script)
    assert seen["helper"] == 42
    assert seen["pyrender"] == "renderer.pyrender"
    assert seen["flags"] == "renderer.pyrender.constants"


def test_a_missing_script_is_one_line_and_status_2(tmp_path):
    proc = _run(["no_such_script.py"], cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "python -m renderer.pyrender: error: no such script: no_such_script.py"]
    usage = _run([], cwd=tmp_path)
    assert usage.returncode == 2 and "usage:" in usage.stderr

