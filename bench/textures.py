"""Texture filtering figures: time per frame and error against a supersampled truth for every
filter, on the grazing checkerboard plane and on textured Spot at 1920x1080, beside Mesa
llvmpipe drawing the same scenes. Writes bench/results/textures.md.

    python bench/textures.py [--frames N] [--threads T] [--size WxH]

Truths (box filter of each pixel's footprint over bilinear base-level samples, in float64):
- grazing plane: tests/texture_truth.plane_truth, 16 x 16 rays per pixel cast analytically
  onto the plane;
- Spot: this renderer with texture_filter="bilinear" and ssaa=8 (8 x 8 samples per pixel; the
  bilinear base-level path is itself checked against the float64 ray caster in the tests).
Only pixels that every sub-sample of the truth covers count, so edges (antialiasing) stay out of
the figure. Truths are cached in ~/.cache/renderer-bench, keyed by scene and size.
"""
from __future__ import annotations

import argparse
import hashlib
import pathlib
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT / "tests"))

import renderer as rd  # noqa: E402
import llvmpipe  # noqa: E402
from scenes import GRAZING_PLANE_HALF, SCENES  # noqa: E402
from texture_truth import plane_truth, rmse  # noqa: E402

OUR_FILTERS = ("nearest", "bilinear", "bicubic", "trilinear", "anisotropic", "ewa")
PEER_FILTERS = ("nearest", "bilinear", "trilinear", "anisotropic")
ANISOTROPY = 16
SPOT_TRUTH_SSAA = 8
CACHE = pathlib.Path.home() / ".cache" / "renderer-bench"


def _cached(name: str, make):
    CACHE.mkdir(parents=True, exist_ok=True)
    path = CACHE / f"{name}.npz"
    if path.exists():
        data = np.load(path)
        return data["truth"], data["mask"]
    truth, mask = make()
    np.savez_compressed(path, truth=truth, mask=mask)
    return truth, mask


def grazing_truth(scene, camera, width, height):
    tex = scene.meshes[0][0].material.diffuse_texture
    half = GRAZING_PLANE_HALF
    key = hashlib.sha1(tex.texels.tobytes() + camera.pose.tobytes()).hexdigest()[:10]
    return _cached(f"grazing-{width}x{height}-{key}", lambda: plane_truth(
        camera, width, height, (0, 0, 0), (0, 1, 0), (0, 0, 0), (1, 0, 0), (0, 0, -1), tex,
        bounds=((-half, half), (-half, half)), k=16))


def spot_truth(scene, camera, width, height):
    def make():
        k = SPOT_TRUTH_SSAA
        # Rendered at k times the size and reduced here, so that coverage is known per sample.
        big = rd.render(scene, camera, width * k, height * k, texture_filter="bilinear")
        color = big.color.reshape(height, k, width, k, 3).astype(np.float64).mean(axis=(1, 3))
        mask = (big.triangle_id >= 0).reshape(height, k, width, k).all(axis=(1, 3))
        return color, mask
    return _cached(f"spot-{width}x{height}-ssaa{SPOT_TRUTH_SSAA}", make)


BLOCK = 3  # frames per turn when two renderers alternate


def alternate(runners: dict, frames: int) -> dict:
    """Milliseconds per frame of each runner (name -> callable drawing one frame), taken in
    turns of BLOCK frames, so that a slow phase of this shared machine hits both sides alike."""
    times = {name: [] for name in runners}
    for _ in range(max(1, frames // BLOCK)):
        for name, run in runners.items():
            for _ in range(BLOCK):
                start = time.perf_counter()
                run()
                times[name].append((time.perf_counter() - start) * 1e3)
    return {name: np.array(t) for name, t in times.items()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=15)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--size", default="1920x1080")
    parser.add_argument("--out", default=str(HERE / "results" / "textures.md"))
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.size.split("x"))

    ok, reason = llvmpipe.available()
    peer = llvmpipe.GLPeer(width, height, threads=args.threads) if ok else None
    if peer is None:
        print(f"llvmpipe column skipped: {reason}")

    rows = []
    for scene_name, truth_fn in (("grazing", grazing_truth), ("spot", spot_truth)):
        scene, camera = SCENES[scene_name]()
        t0 = time.perf_counter()
        truth, mask = truth_fn(scene, camera, width, height)
        print(f"{scene_name}: truth ready in {time.perf_counter() - t0:.1f} s, "
              f"{mask.mean():.1%} of pixels fully covered")
        for name in OUR_FILTERS:
            kwargs = dict(texture_filter=name, anisotropy=ANISOTROPY, threads=args.threads)
            frame = rd.render(scene, camera, width, height, **kwargs)  # warm-up, builds pyramids
            ours_err = rmse(frame.color, truth, mask & (frame.triangle_id >= 0))
            runners = {"ours": lambda: rd.render(scene, camera, width, height, **kwargs)}
            peer_err = None
            if peer is not None and name in PEER_FILTERS:
                if name == "anisotropic" and not peer.anisotropy_supported:
                    print("  llvmpipe anisotropic: EXT_texture_filter_anisotropic not supported, skipped")
                else:
                    peer.set_scene(scene, camera, texture_filter=name, anisotropy=ANISOTROPY)
                    image = peer.render_rgba()  # also the warm-up
                    peer_err = rmse(image[..., :3], truth, mask & (image[..., 3] > 0))
                    runners["llvmpipe"] = peer.render_rgba
            times = alternate(runners, args.frames)
            rows.append((scene_name, "ours", name, times["ours"], ours_err))
            print(f"  ours     {name:12s} {np.median(times['ours']):7.1f} ms  rmse {ours_err:.5f}")
            if "llvmpipe" in times:
                rows.append((scene_name, "llvmpipe", name, times["llvmpipe"], peer_err))
                print(f"  llvmpipe {name:12s} {np.median(times['llvmpipe']):7.1f} ms  rmse {peer_err:.5f}")

    write_table(args, width, height, rows, peer, reason)
    return 0


def write_table(args, width, height, rows, peer, reason):
    lines = [
        "# Texture filtering: time per frame and error",
        "",
        f"{width}x{height}, Phong shading, {args.threads} threads (LP_NUM_THREADS={args.threads} for "
        f"llvmpipe), {args.frames} frames after a warm-up, taken in turns of {BLOCK} frames with "
        "llvmpipe's so that the shared machine's slow phases hit both alike; ms per frame min / "
        "median. RMSE in linear "
        "colour against the box-filtered truth (bench/textures.py docstring) over the pixels the truth "
        "covers fully. Anisotropic and EWA at anisotropy "
        f"{ANISOTROPY}. llvmpipe frames include glFinish and reading the float colour buffer back.",
        "",
        f"Command: `python bench/textures.py --frames {args.frames} --threads {args.threads} "
        f"--size {width}x{height}`",
        "",
    ]
    if peer is not None:
        lines += [f"Peer: {peer.gl_renderer}, max anisotropy {peer.max_anisotropy:g}.", ""]
    else:
        lines += [f"llvmpipe column skipped: {reason}", ""]
    lines += ["| scene | renderer | filter | min ms | median ms | RMSE |", "|---|---|---|---|---|---|"]
    for scene, who, name, times, err in rows:
        lines.append(f"| {scene} | {who} | {name} | {times.min():.1f} | {np.median(times):.1f} | {err:.5f} |")
    lines.append("")
    for scene in ("grazing", "spot"):
        ours = [r for r in rows if r[0] == scene and r[1] == "ours" and r[2] == "trilinear"]
        theirs = [r for r in rows if r[0] == scene and r[1] == "llvmpipe" and r[2] == "trilinear"]
        if ours and theirs:
            ratio = np.median(ours[0][3]) / np.median(theirs[0][3])
            lines.append(f"- {scene}, trilinear: ours / llvmpipe time = {ratio:.2f} (target <= 1.3); "
                         f"RMSE {ours[0][4]:.5f} vs {theirs[0][4]:.5f}.")
    pathlib.Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    pathlib.Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    sys.exit(main())
