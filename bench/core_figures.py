"""Core pipeline figures: frame time per scene and thread count, the error of each frame against
the float64 reference renderer of the test suite, cold compile time, cached start-up, and the
CLI's whole-process time with a warm cache. Writes bench/results/core.md.

    python bench/core_figures.py [--rounds N] [--reference-scale S]

Frames use the default texture filter (trilinear); the error against the reference uses bilinear,
as the reference does. The reference ray caster is slow, so its error is measured on the same scene and camera at
1/S of the size (default S = 2, i.e. 960x540); the kernels render that size too for the comparison.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT / "tests"))

import renderer as rd  # noqa: E402
from scenes import SCENES  # noqa: E402

WIDTH, HEIGHT = 1920, 1080
BLOCK = 5

COMPILE_SNIPPET = """
import time, math
t0 = time.perf_counter()
import renderer as rd
import numpy as np
t1 = time.perf_counter()
scene = rd.Scene(ambient=(0.1, 0.1, 0.1))
scene.add(rd.Mesh([[-1, -1, -3], [1, -1, -3], [0, 1, -3]], [[0, 1, 2]],
                  uvs=[[0, 0], [1, 0], [0.5, 1]],
                  material=rd.Material(diffuse_texture=rd.Texture(np.full((4, 4, 3), 200, np.uint8)))))
scene.add(rd.PointLight((0, 0, 0), (1, 1, 1)))
cam = rd.Camera()
for shading in ("flat", "gouraud", "phong"):
    rd.render(scene, cam, 32, 32, shading=shading)
t2 = time.perf_counter()
print(f"{t1 - t0:.3f} {t2 - t1:.3f}")
"""


def timed_process(cmd, env):
    t0 = time.perf_counter()
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return time.perf_counter() - t0, out.stdout.strip()


def compile_figures():
    """(cold: import s, first renders s, whole process s), (warm: same), with a fresh cache dir."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        rows = []
        for _ in range(2):
            wall, out = timed_process([sys.executable, "-c", COMPILE_SNIPPET], env)
            imp, first = (float(x) for x in out.split())
            rows.append((imp, first, wall))
        return rows


def cli_figures(runs=3):
    """Whole-process seconds of `renderer render` on Spot at 700x700, cache warm (after one run)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "spot.png")
        cmd = [sys.executable, "-m", "renderer", "render", str(ROOT / "scenes/spot/spot.obj"),
               "-o", out, "--size", "700x700"]
        timed_process(cmd, dict(os.environ))
        return [timed_process(cmd, dict(os.environ))[0] for _ in range(runs)]


# The buffers a frame fills: colour alone (what the CLI renders without --aov), or colour with
# every AOV (the library's default).
AOV_SETS = {"colour": (), "colour + depth, normal, id": ("depth", "normal", "triangle_id")}


def frame_times(scene, camera, rounds):
    """{(aov set, threads): (seconds per frame, stats of the fastest frame)} for 1 and 2
    threads and each AOV set, alternating in blocks of BLOCK frames so that a noisy machine
    affects all alike (changing the thread count at every frame costs time of its own)."""
    keys = [(a, t) for a in AOV_SETS for t in (1, 2)]
    times = {k: [] for k in keys}
    best = {}
    for aovs, threads in keys:
        rd.render(scene, camera, WIDTH, HEIGHT, threads=threads, aovs=AOV_SETS[aovs])
    for _ in range(0, rounds, BLOCK):
        for key in keys:
            aovs, threads = key
            for _ in range(BLOCK):
                t0 = time.perf_counter()
                frame = rd.render(scene, camera, WIDTH, HEIGHT, threads=threads,
                                  aovs=AOV_SETS[aovs])
                elapsed = time.perf_counter() - t0
                if not times[key] or elapsed < min(times[key]):
                    best[key] = frame.stats
                times[key].append(elapsed)
                del frame
    return {k: (times[k], best[k]) for k in times}


def reference_error(scene, camera, scale):
    from reference_renderer import reference_render

    w, h = WIDTH // scale, HEIGHT // scale
    # The reference filters textures bilinearly at the base level; texture filtering has its
    # own truth and figures (bench/textures.py).
    frame = rd.render(scene, camera, w, h, texture_filter="bilinear")
    ref = reference_render(scene, camera, w, h, shading="phong")
    diff = np.abs(frame.color.astype(np.float64) - ref["color"]).max(axis=2)
    both = (frame.triangle_id >= 0) | (ref["triangle_id"] >= 0)
    return {
        "size": f"{w}x{h}",
        "rmse": float(np.sqrt(np.mean(diff[both] ** 2))),
        "p99": float(np.percentile(diff[both], 99)),
        "within_1e-3": float(np.mean(diff[both] <= 1e-3)),
        "id_agree": float(np.mean(frame.triangle_id[both] == ref["triangle_id"][both])),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--reference-scale", type=int, default=2)
    ap.add_argument("--skip-reference", action="store_true")
    args = ap.parse_args()

    lines = ["# Core pipeline figures", "",
             f"Machine: {os.cpu_count()} cores; `python bench/core_figures.py` "
             f"({args.rounds} timed frames per thread count after a warm-up, 1 and 2 threads alternating "
             f"in blocks of {BLOCK}; "
             "median, with the minimum in brackets; the machine is shared and noisy, so medians "
             "move by 10-30 % between runs).", "",
             f"## Frame time, {WIDTH}x{HEIGHT}, Phong, and error against the float64 reference", "",
             "| scene | triangles | buffers | 1 thread ms | 2 threads ms | speed-up | stages of the fastest 2-thread frame (ms) "
             "| reference size | RMSE | p99 abs err | pixels within 1e-3 | same triangle |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    measured = {}
    for name in ("sphere20k", "sphere330k", "spot"):
        scene, camera = SCENES[name]()
        measured[name] = (scene, camera, frame_times(scene, camera, args.rounds))
    # The reference runs after every timing: its numpy work must not disturb them.
    for name, (scene, camera, runs) in measured.items():
        if args.skip_reference:
            err = {"size": "-", "rmse": float("nan"), "p99": float("nan"), "within_1e-3": float("nan"),
                   "id_agree": float("nan")}
        else:
            err = reference_error(scene, camera, args.reference_scale)
        for aovs in AOV_SETS:
            (t1, _), (t2, stats) = runs[aovs, 1], runs[aovs, 2]
            m1, m2 = statistics.median(t1) * 1e3, statistics.median(t2) * 1e3
            stages = ", ".join(f"{k} {v * 1e3:.1f}" for k, v in stats.items() if isinstance(v, float))
            lines.append(f"| {name} | {scene.triangle_count:,} | {aovs} | {m1:.1f} [{min(t1) * 1e3:.1f}] | "
                         f"{m2:.1f} [{min(t2) * 1e3:.1f}] | {m1 / m2:.2f}x | {stages} | {err['size']} | "
                         f"{err['rmse']:.2e} | {err['p99']:.2e} | {100 * err['within_1e-3']:.2f} % | "
                         f"{100 * err['id_agree']:.2f} % |")
            print(lines[-1], flush=True)

    comp = compile_figures()
    lines += ["", "## Compile time and cached start-up (whole process, fresh NUMBA_CACHE_DIR)", "",
              "| run | import s | first renders (flat, Gouraud, Phong) s | whole process s |",
              "|---|---|---|---|"]
    for label, (imp, first, wall) in zip(("cold (compiles)", "cached"), comp):
        lines.append(f"| {label} | {imp:.2f} | {first:.2f} | {wall:.2f} |")
    cli = cli_figures()
    lines += ["", "## CLI, Spot at 700x700, cache warm (whole process)", "",
              f"`python -m renderer render scenes/spot/spot.obj -o spot.png --size 700x700`: "
              f"median {statistics.median(cli):.2f} s (min {min(cli):.2f} s, {len(cli)} runs)."]
    text = "\n".join(lines) + "\n"
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / "core.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
