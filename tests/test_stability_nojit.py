"""Stability: the kernels give the same buffers with NUMBA_DISABLE_JIT=1 (plain Python and numpy
executing the same code) as compiled.

A subprocess renders a selection of the stability scenes (stability_scenes.nojit_cases: tiny
frames, 16 x 16 to 32 x 32, covering coverage ties, painter, back-face culling, near-plane and
guard-band clipping, trilinear textures at UV 1e4, shininess 1e4, a light on a pixel centre
(colours ~1e20), a scene at (1e6, -1e6, 1e6) and 2 x 2 supersampling) with the JIT disabled and
saves its buffers as .npy files; this process renders the same scenes compiled and compares.

Bounds: triangle_id (and so coverage) exactly equal. Colour, depth and normal: within one float32
ulp of each other on every entry (|a - b| <= spacing(max(|a|, |b|))) and bit-identical on
>= 99.9 % of entries. Why that can be asked: without fastmath, LLVM may neither reassociate nor
contract (fuse) float operations, so compiled code performs the same IEEE float64 operations in
the same order as the interpreter; only libm calls (pow, exp in environment lookups) could
differ, by an ulp of float64, which a float32 output shows only when it sits on a rounding
boundary. (Measured: identical on every entry of every scene but one.)

renderer/kernels/resolve.py starts its sums as np.float64(0.0), so the interpreter sums in float64 as
Numba does (a bare 0.0 would follow NumPy 2's scalar promotion and sum float32 samples in
float32), and renderer/kernels/work_queue.py gives a plain-Python counter when the JIT is disabled (its
atomic fetch-and-add is an intrinsic, which pure Python cannot run; prange runs sequentially
there).
"""
from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np
import pytest

import renderer as rd
from stability_scenes import nojit_cases

TESTS_DIR = os.path.dirname(os.path.abspath(__file__))
BUFFERS = ("color", "depth", "normal", "triangle_id")

SCRIPT = r'''
import os, sys
sys.path.insert(0, {tests!r})
out = sys.argv[1]
import numba
import numpy as np
import renderer as rd
import renderer.kernels.clip
from stability_scenes import nojit_cases
assert numba.config.DISABLE_JIT and not hasattr(renderer.kernels.clip.count_subtriangles, "signatures")  # plain Python
for k, (name, build) in enumerate(nojit_cases()):
    scene, cam, w, h, kw = build()
    frame = rd.render(scene, cam, width=w, height=h, **kw)
    for buf in {buffers!r}:
        np.save(os.path.join(out, f"{{k}}.{{buf}}.npy"), getattr(frame, buf))
print("ok")
'''


def run_without_jit(out_dir, timeout=240):
    script = os.path.join(out_dir, "render_nojit.py")
    with open(script, "w") as fh:
        fh.write(SCRIPT.format(tests=TESTS_DIR, buffers=BUFFERS))
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, script, str(out_dir)], env=env, capture_output=True, text=True,
                          timeout=timeout, cwd=TESTS_DIR)
    return proc, time.perf_counter() - start


def test_render_runs_without_jit(tmp_path):
    """With NUMBA_DISABLE_JIT=1 and nothing patched, the renderer renders (a tiny triangle)."""
    code = ("import renderer as rd\n"
            "s = rd.Scene(); s.add(rd.Mesh([[-1, -1, -3], [1, -1, -3], [0, 1, -3]], [[0, 1, 2]]))\n"
            "f = rd.render(s, rd.Camera(), 8, 8)\n"
            "assert (f.triangle_id >= 0).sum() > 10\n")
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_buffers_without_jit_match_the_compiled_kernels(tmp_path):
    proc, seconds = run_without_jit(tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    print(f"\n[no-JIT] {len(nojit_cases())} scenes rendered without the JIT in {seconds:.1f} s")
    for k, (name, build) in enumerate(nojit_cases()):
        scene, cam, w, h, kw = build()
        frame = rd.render(scene, cam, width=w, height=h, **kw)
        assert (frame.triangle_id >= 0).any() or name == "none", name
        report = []
        for buf in BUFFERS:
            py = np.load(os.path.join(tmp_path, f"{k}.{buf}.npy"))
            jit = getattr(frame, buf)
            assert py.shape == jit.shape and py.dtype == jit.dtype, (name, buf)
            if buf == "triangle_id":
                np.testing.assert_array_equal(py, jit, err_msg=f"{name}: triangle ids")
                continue
            assert np.all(np.isfinite(py)), (name, buf)
            diff = np.abs(py.astype(np.float64) - jit.astype(np.float64))
            ulp = np.spacing(np.maximum(np.abs(py), np.abs(jit)).astype(np.float32)).astype(np.float64)
            equal = float(np.mean(py == jit))
            report.append(f"{buf} max |diff| {diff.max():.1e} ({equal * 100:.2f} % identical)")
            assert np.all(diff <= ulp), f"{name}: {buf} differs by more than 1 float32 ulp (max {diff.max():.3e})"
            assert equal >= 0.999, f"{name}: {buf} identical on only {100 * equal:.3f} %"
        print(f"    {name}: " + ", ".join(report))
