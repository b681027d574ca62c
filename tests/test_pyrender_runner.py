"""`python -m renderer.pyrender SCRIPT [ARGS...]` (renderer/pyrender/__main__.py): an unchanged
pyrender script runs on this renderer as `python SCRIPT ARGS...` would run it, and
examples/pyrender_offscreen.py through it writes Spot's picture and depth. The README's figures
beside pyrender are those of bench/results/pyrender_side_by_side.md."""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import imageio.v3 as iio
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLE = os.path.join(ROOT, "examples", "pyrender_offscreen.py")
RESULTS = os.path.join(ROOT, "bench", "results", "pyrender_side_by_side.md")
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


def test_the_readmes_pyrender_figures_come_from_the_results_file():
    """Every figure of the README's section beside pyrender (a number with a unit) and every
    error it quotes is in the bench's results file, which bench/pyrender_side_by_side.py writes."""
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as fh:
        readme = fh.read()
    section = re.search(r"^## Coming from pyrender\n(.*?)^## ", readme, re.M | re.S)
    assert section, "README.md has no 'Coming from pyrender' section"
    text = re.sub(r"^```.*?^```", "", section.group(1), flags=re.M | re.S)  # the prose and table
    with open(RESULTS, encoding="utf-8") as fh:
        results = fh.read()
    figures = re.findall(r"\d+(?:\.\d+)?\s*(?:s|MB|%)(?!\w)", text)
    errors = [e for e in re.findall(r"`([^`]+)`", text) if re.match(r"\w+(Error|Exception):", e)]
    assert len(figures) >= 5 and len(errors) >= 3
    where = os.path.relpath(RESULTS, ROOT)
    for quoted in figures + errors:
        assert quoted in results, f"README quotes {quoted!r}, which is not in {where}"
