"""Side by side with Mesa llvmpipe: the same scenes, camera, lights and Blinn-Phong (Phong
frequency, trilinear textures) at the same size and thread count, drawn by this renderer and by
llvmpipe (bench/llvmpipe.GLPeer), with each side's error against our quality="reference" frame,
our stage breakdown, our 1-thread times (parallel efficiency) and the peak memory of a 1080p
render process. Prints the figures beside their targets and writes bench/results/vs_llvmpipe.md.

    python bench/vs_llvmpipe.py [--frames N] [--scenes CASE [CASE ...]] [--skip-memory] [--out PATH]

CASE is one of sphere20k_textured, sphere330k_textured, spot_1080p, spot_700 (default: all).

- Our frames: rd.render(..., shading="phong", texture_filter="trilinear", threads=2, aovs=()),
  colour only, since llvmpipe draws colour only too (a depth renderbuffer, never read back).
  llvmpipe: LP_NUM_THREADS=2, GL_LINEAR_MIPMAP_LINEAR over the glGenerateMipmap chain of the
  texture (8-bit sRGB when the texture is a PNG); a frame is clear + draw + glFinish + reading
  the RGBA32F colour buffer into numpy, as ours ends with its numpy colour buffer.
- Times: milliseconds per frame, median after warm-up (minimum in brackets). Ours with 2
  threads, ours with 1 thread and llvmpipe take turns of BLOCK frames, so that the slow phases
  of this shared 2-core machine hit all three alike.
- Errors: against rd.render(..., quality="reference") at the same size (float64, 8 x 8
  jittered strata, EWA), over all pixels, silhouettes included (ours and llvmpipe are both
  aliased there): RMSE over every pixel and channel, and the 99th percentile of a pixel's
  largest channel error. References are cached in ~/.cache/renderer-bench, keyed by scene,
  size, REFERENCE_VERSION and a digest of the scene's data.
- Memory: the peak RSS of a child process that renders the 330k textured sphere at 1080p
  MEMORY_FRAMES times, colour only as the frames above (the target's case) and with the
  library's default AOVs (for scale, as are children that stop after the imports and after
  building the scene), and of the CLI rendering Spot at 1080p; each child MEMORY_REPEATS
  times, since where glibc's heap puts the buffers moves the peak by about 12 MB.
"""
from __future__ import annotations

import argparse
import hashlib
import importlib
import math
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import renderer as rd  # noqa: E402
import llvmpipe  # noqa: E402
from scenes import SCENES, SPHERE_TEXTURE_REPEATS  # noqa: E402
from texture_cases import TEXTURE_CASES  # noqa: E402

# The driver module (renderer.render is the function): its reference constants and AOV names.
render_module = importlib.import_module("renderer.render")
THREADS = 2
TEXTURE_FILTER = "trilinear"
BLOCK = 3   # frames per turn
WARMUP = 2  # untimed frames per side before the turns (compiles, builds the mip pyramid)
REFERENCE_VERSION = "1"  # bump when the reference's definition changes
CACHE = pathlib.Path.home() / ".cache" / "renderer-bench"

# case -> (SCENES key, width, height)
CASES = {
    "sphere20k_textured": ("sphere20k_textured", 1920, 1080),
    "sphere330k_textured": ("sphere330k_textured", 1920, 1080),
    "spot_1080p": ("spot", 1920, 1080),
    "spot_700": ("spot", 700, 700),
}
RATIO_TARGET = 0.5     # ours / llvmpipe, medians
SPEEDUP_TARGET = 1.9   # ours, 1 thread / 2 threads, on the 1080p cases
ALL_CASES = list(CASES) + list(TEXTURE_CASES)  # the scenes above, then bench/texture_cases.py
MEMORY_TARGET_MB = 400  # 10^6 bytes
MEMORY_SCENE, MEMORY_SIZE, MEMORY_FRAMES = "sphere330k_textured", (1920, 1080), 3
MEMORY_REPEATS = 3
MEMORY_CLI = ["-m", "renderer", "render", "scenes/spot/spot.obj", "--size", "1920x1080", "-o"]

MEMORY_CHILD = """
import sys
sys.path.insert(0, {bench!r})
import renderer as rd
from scenes import SCENES
scene, camera = SCENES[{scene!r}]()
for _ in range({frames}):
    frame = rd.render(scene, camera, {width}, {height}, shading="phong",
                      texture_filter={texture_filter!r}, threads={threads}{aovs})
"""


def ours_frame(scene, camera, width, height, threads):
    """One frame of ours as the benchmark draws it (colour only)."""
    return rd.render(scene, camera, width, height, shading="phong", texture_filter=TEXTURE_FILTER,
                     threads=threads, aovs=())


def scene_digest(scene, camera) -> str:
    """A short hash of everything the reference image depends on in the scene and camera, so a
    changed benchmark scene never reads a stale cached reference."""
    h = hashlib.sha1()

    def add(*values):
        for value in values:
            h.update(np.ascontiguousarray(np.asarray(value, np.float64)).tobytes())

    for mesh, pose in scene.meshes:
        add(mesh.vertices, mesh.faces, pose)
        for optional in (mesh.normals, mesh.uvs):
            add([] if optional is None else optional)
        mat = mesh.material
        add(mat.ambient, mat.diffuse, mat.specular, [mat.shininess])
        if mat.diffuse_texture is not None:
            add(mat.diffuse_texture.texels)
            h.update(repr(mat.diffuse_texture.wrap).encode())
    for light in scene.lights:
        h.update(type(light).__name__.encode())
        add(getattr(light, "position", getattr(light, "direction", None)), light.intensity)
    add(scene.ambient, scene.background, camera.pose,
        [camera.yfov, camera.znear, -1.0 if camera.zfar is None else camera.zfar])
    h.update(f"{render_module.REFERENCE_SAMPLES} {render_module.REFERENCE_SEED}".encode())
    return h.hexdigest()[:12]


def reference(scene_name, scene, camera, width, height) -> np.ndarray:
    """Our quality="reference" colour, (H, W, 3) float64, from the cache when it holds one."""
    CACHE.mkdir(parents=True, exist_ok=True)
    path = CACHE / (f"vs_llvmpipe-{scene_name}-{width}x{height}-v{REFERENCE_VERSION}-"
                    f"{scene_digest(scene, camera)}.npz")
    if path.exists():
        return np.load(path)["color"]
    t0 = time.perf_counter()
    color = rd.render(scene, camera, width, height, shading="phong", quality="reference",
                      aovs=()).color.astype(np.float64)
    print(f"  reference rendered in {time.perf_counter() - t0:.1f} s, cached in {path}", flush=True)
    np.savez_compressed(path, color=color)
    return color


def errors(image, truth) -> tuple[float, float]:
    """(RMSE over all pixels and channels, 99th percentile of each pixel's largest channel
    error), linear colour."""
    diff = np.abs(np.asarray(image, np.float64) - truth)
    return float(np.sqrt(np.mean(diff * diff))), float(np.percentile(diff.max(axis=2), 99))


def take_turns(runners: dict, frames: int) -> dict:
    """{name: (ms per frame (n,), (ms, stats) of the fastest frame)} for runners {name: callable
    drawing one frame and returning its stats dict or None}, each timed for at least `frames`
    frames in turns of BLOCK, so that a slow phase of the machine hits every runner alike."""
    times = {name: [] for name in runners}
    fastest = {}
    for _ in range(max(1, math.ceil(frames / BLOCK))):
        for name, run in runners.items():
            for _ in range(BLOCK):
                start = time.perf_counter()
                stats = run()
                ms = (time.perf_counter() - start) * 1e3
                if not times[name] or ms < min(times[name]):
                    fastest[name] = (ms, stats)
                times[name].append(ms)
    return {name: (np.array(times[name]), fastest[name]) for name in runners}


class Peers:
    """GLPeers by frame size, made on first need (a GLPeer's framebuffer has a fixed size);
    every one shares the process's llvmpipe screen and its THREADS rasterizer threads."""

    def __init__(self):
        self.ok, self.reason = llvmpipe.available()
        self.by_size: dict = {}
        self.gl_renderer = None
        self.threads = None

    def get(self, width, height):
        """The GLPeer for width x height, or None (self.reason says why)."""
        if not self.ok:
            return None
        if (width, height) not in self.by_size:
            try:
                peer = llvmpipe.GLPeer(width, height, threads=THREADS)
            except Exception as exc:  # a driver that probes fine but fails here: report ours only
                self.ok, self.reason = False, f"GLPeer({width}, {height}) failed: {exc}"
                return None
            self.by_size[width, height] = peer
            self.gl_renderer, self.threads = peer.gl_renderer, peer.threads
        return self.by_size[width, height]

    def release(self):
        """Free every context."""
        for peer in self.by_size.values():
            peer.release()
        self.by_size = {}


def measure_case(case, frames, peers) -> dict:
    """Times, errors and stage breakdown of one case (see the module docstring)."""
    if case in TEXTURE_CASES:
        factory, width, height = TEXTURE_CASES[case]
        scene, camera, sources = factory()
        scene_name = case
    else:
        scene_name, width, height = CASES[case]
        scene, camera = SCENES[scene_name]()
        sources = ()
    print(f"{case}: {width}x{height}, {scene.triangle_count:,} triangles", flush=True)
    truth = reference(scene_name, scene, camera, width, height)

    for threads in (THREADS, 1):
        for _ in range(WARMUP):
            ours_frame(scene, camera, width, height, threads)
    ours_color = np.array(ours_frame(scene, camera, width, height, THREADS).color)
    runners = {
        "ours": lambda: ours_frame(scene, camera, width, height, THREADS).stats,
        "ours_1t": lambda: ours_frame(scene, camera, width, height, 1).stats,
    }
    result = {"case": case, "scene": scene_name, "width": width, "height": height,
              "triangles": scene.triangle_count, "ours_err": errors(ours_color, truth),
              "texture": ", ".join(kind for _, _, kind in sources) or "PNG file"}

    peer = peers.get(width, height)
    if peer is not None:
        try:
            peer.set_scene(scene, camera, texture_filter=TEXTURE_FILTER, shading="phong",
                           sources=sources)
            for _ in range(WARMUP):
                peer.render()
            result["llvmpipe_err"] = errors(peer.render(), truth)
            result["upload"] = peer.texture_upload

            def peer_frame():
                peer.render()  # no stats: llvmpipe's time is one opaque call

            runners["llvmpipe"] = peer_frame
        except Exception as exc:  # keep our side of the figures
            result["llvmpipe_skipped"] = f"{type(exc).__name__}: {exc}"
    else:
        result["llvmpipe_skipped"] = peers.reason

    result["runs"] = take_turns(runners, frames)
    print_case(result)
    return result


def median_min(times) -> str:
    """'median [min]' in ms."""
    return f"{np.median(times):.1f} [{times.min():.1f}]"


def verdict(ok) -> str:
    """PASS / FAIL, or n/a when a figure is missing (None)."""
    return "n/a" if ok is None else ("PASS" if ok else "FAIL")


def ratio_of(result):
    """ours / llvmpipe of the medians, or None without llvmpipe."""
    runs = result["runs"]
    if "llvmpipe" not in runs:
        return None
    return float(np.median(runs["ours"][0]) / np.median(runs["llvmpipe"][0]))


def speedup_of(result) -> float:
    """Ours, 1-thread median / 2-thread median."""
    runs = result["runs"]
    return float(np.median(runs["ours_1t"][0]) / np.median(runs["ours"][0]))


def speedup_of_minima(result) -> float:
    """Ours, 1-thread minimum / 2-thread minimum: the frames least disturbed by the machine's
    other load, which slows a 2-thread frame (it needs both cores) more than a 1-thread one."""
    runs = result["runs"]
    return float(runs["ours_1t"][0].min() / runs["ours"][0].min())


def speedup_applies(result) -> bool:
    """The parallel-efficiency target is set for the 1080p cases."""
    return (result["width"], result["height"]) == (1920, 1080)


def print_case(result):
    """The case's figures beside their targets, on the console."""
    runs = result["runs"]
    rmse, p99 = result["ours_err"]
    print(f"  ours 2 threads {median_min(runs['ours'][0])} ms   RMSE {rmse:.2e}  p99 {p99:.2e}")
    ratio = ratio_of(result)
    if ratio is not None:
        rmse, p99 = result["llvmpipe_err"]
        print(f"  llvmpipe       {median_min(runs['llvmpipe'][0])} ms   RMSE {rmse:.2e}  p99 {p99:.2e}")
        print(f"  ratio ours/llvmpipe {ratio:.2f} (target <= {RATIO_TARGET}) "
              f"{verdict(ratio <= RATIO_TARGET)}")
    else:
        print(f"  llvmpipe skipped: {result['llvmpipe_skipped']}")
    speedup = speedup_of(result)
    target = f"target >= {SPEEDUP_TARGET}" if speedup_applies(result) else "no target below 1080p"
    ok = speedup >= SPEEDUP_TARGET if speedup_applies(result) else None
    print(f"  ours 1 thread  {median_min(runs['ours_1t'][0])} ms   speed-up {speedup:.2f}x "
          f"({target}) {verdict(ok)}", flush=True)


# Runs argv[1:] and prints its ru_maxrss (KiB). A small process must start the measured one:
# exec records the hiwater RSS of the process image it replaces in the child's ru_maxrss, and
# Python's subprocess forks with vfork, whose image is the parent's, so a child started from this
# benchmark process reports this process's peak (measured: a `pass` child of a process that had
# touched 1 GB reported 1 GB; through this wrapper it reports 14 MB).
MEMORY_WRAPPER = """
import resource, subprocess, sys
subprocess.run(sys.argv[1:], check=True)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
"""


def peak_rss_kib(code: str | None, argv: list | None = None) -> tuple[int, int | None]:
    """(ru_maxrss, VmHWM) in KiB of `python -c code` (or of `python *argv`) run to completion:
    getrusage(RUSAGE_CHILDREN).ru_maxrss after it exits, taken in MEMORY_WRAPPER, and for code
    the child's own high-water mark (/proc/self/status VmHWM, printed as its last line) as a
    cross-check (None for argv)."""
    if code is not None:
        code += "\nprint(open('/proc/self/status').read().split('VmHWM:')[1].split()[0])\n"
        argv = ["-c", code]
    out = subprocess.run([sys.executable, "-c", MEMORY_WRAPPER, sys.executable, *argv],
                         capture_output=True, text=True, cwd=ROOT)
    if out.returncode != 0:
        raise RuntimeError(f"memory child failed: {out.stderr.strip().splitlines()[-1:]}")
    values = [int(v) for v in out.stdout.split()]
    return (values[-1], values[-2]) if code is not None else (values[-1], None)


def measure_memory() -> list:
    """[(label, [ru_maxrss MB of each repeat], [VmHWM MB or None], target applies)] for the
    render child with aovs=() (the target's case) and with the default AOVs, for the CLI
    rendering Spot at 1080p, and, for scale, for children that stop after the imports and after
    building the scene."""
    scene, camera = SCENES[MEMORY_SCENE]()
    width, height = MEMORY_SIZE
    # Fill the Numba cache for both AOV sets here, so the children load kernels and never
    # compile them (compiling would add LLVM's memory to the figure).
    for aovs in ((), render_module.DEFAULT_AOVS):
        rd.render(scene, camera, width, height, texture_filter=TEXTURE_FILTER, threads=THREADS,
                  aovs=aovs)
    del scene, camera
    runs = [("import only (renderer, numpy, Numba, trimesh via bench/scenes.py)", None, "", False),
            ("import + build the scene, no frame", 0, "", False),
            (f"{MEMORY_FRAMES} frames, aovs=() (colour only, as the frames above)", MEMORY_FRAMES,
             ", aovs=()", True),
            (f"{MEMORY_FRAMES} frames, default AOVs (colour, depth, normal, triangle_id: 42 MB "
             "more per frame, two frames alive)", MEMORY_FRAMES, "", False),
            ("CLI: `renderer render scenes/spot/spot.obj --size 1920x1080`", "cli", "", True)]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, frames, aovs, applies in runs:
            code = MEMORY_CHILD.format(bench=str(HERE), scene=MEMORY_SCENE, frames=frames or 0,
                                       width=width, height=height, texture_filter=TEXTURE_FILTER,
                                       threads=THREADS, aovs=aovs)
            if frames is None:
                code = code.split("scene, camera =")[0]  # the imports alone
            rss, hwm = [], []
            for _ in range(MEMORY_REPEATS):
                if frames == "cli":
                    kib = peak_rss_kib(None, MEMORY_CLI + [os.path.join(tmp, "spot.png")])
                else:
                    kib = peak_rss_kib(code)
                rss.append(kib[0] * 1024 / 1e6)
                hwm.append(None if kib[1] is None else kib[1] * 1024 / 1e6)
            rows.append((label, rss, hwm, applies))
            target = (f"target < {MEMORY_TARGET_MB} MB {verdict(max(rss) < MEMORY_TARGET_MB)}"
                      if applies else "(for scale)")
            print(f"  peak RSS, {label}: {span(rss)} MB {target}", flush=True)
    return rows


def span(values) -> str:
    """'a-b' (the smallest and the largest, MB) or 'a' when they round alike."""
    lo, hi = f"{min(values):.0f}", f"{max(values):.0f}"
    return lo if lo == hi else f"{lo}-{hi}"


def stage_table(results) -> list:
    """Markdown rows: ms per stage of the fastest frame of each case and thread count."""
    stages = []
    for result in results:
        for name in ("ours", "ours_1t"):
            for key, value in result["runs"][name][1][1].items():
                if isinstance(value, float) and key not in stages:
                    stages.append(key)
    lines = ["| case | threads | frame ms | " + " | ".join(stages) + " | other |",
             "|---|---|---|" + "---|" * (len(stages) + 1)]
    for result in results:
        for name, threads in (("ours", THREADS), ("ours_1t", 1)):
            ms, stats = result["runs"][name][1]
            parts = [stats.get(key, 0.0) * 1e3 for key in stages]
            # other: the driver outside the timed stages (argument checks, thread count, Frame).
            lines.append(f"| {result['case']} | {threads} | {ms:.1f} | "
                         + " | ".join(f"{p:.1f}" for p in parts) + f" | {ms - sum(parts):.1f} |")
    return lines


def load_average() -> str:
    """The 1-minute load average (Linux), or '?': other work on this shared machine slows our
    2-thread frames most, since every parallel stage waits for its slowest thread."""
    try:
        return pathlib.Path("/proc/loadavg").read_text().split()[0]
    except OSError:
        return "?"


def write_results(args, results, peers, memory, path, loads):
    """bench/results/vs_llvmpipe.md: the figures, their targets and the stage breakdown."""
    command = f"python bench/vs_llvmpipe.py --frames {args.frames}"
    if args.scenes != ALL_CASES:
        command += " --scenes " + " ".join(args.scenes)
    if args.skip_memory:
        command += " --skip-memory"
    lines = [
        "# Ours vs Mesa llvmpipe: time per frame, error, stages, memory", "",
        f"Command: `{command}`. Machine: {os.cpu_count()} cores, shared and noisy (medians move "
        f"by 10-30 % between runs); 1-minute load average {loads[0]} at the start of the run, "
        f"{loads[1]} at the end.", "",
        f"Both sides: the same scene data, camera, lights and Blinn-Phong at Phong frequency, "
        f"trilinear textures (ours texture_filter=\"{TEXTURE_FILTER}\"; llvmpipe "
        "GL_LINEAR_MIPMAP_LINEAR over the glGenerateMipmap chain), colour only (ours aovs=(), "
        f"since llvmpipe renders colour only too), {THREADS} threads (ours threads={THREADS}, "
        f"LP_NUM_THREADS={THREADS}). ms per frame: median after {WARMUP} warm-up frames, minimum "
        f"in brackets, {args.frames}+ frames each, taken in turns of {BLOCK} frames (ours 2 threads, "
        "ours 1 thread, llvmpipe) so that slow phases of the machine hit all alike. An llvmpipe "
        "frame is clear + draw + glFinish + glReadPixels of the RGBA32F buffer into numpy; ours is "
        "rd.render returning its float32 colour buffer.", "",
        "Error: against our quality=\"reference\" frame at the same size (float64, 8 x 8 jittered "
        "strata, EWA), over all pixels including the silhouettes (both fast renderers are aliased "
        "there): RMSE over all pixels and channels, and p99 = the 99th percentile of a pixel's "
        "largest channel error; linear colour.", "",
        "Scenes (bench/scenes.py): sphere20k/330k_textured = trimesh icospheres of 20,480 and "
        "327,680 triangles (subdivisions 5 and 7) with their exact normals, lat-long UVs of the "
        "vertex directions with the seam's vertices duplicated at u + 1 (same triangle count; "
        "seam and poles face away from the camera), Spot's 1024 x 1024 sRGB texture repeated "
        f"{SPHERE_TEXTURE_REPEATS[0]} x {SPHERE_TEXTURE_REPEATS[1]} times (u x v), one point "
        "light; spot = textured Spot under two point lights (SCENES[\"spot\"]).", "",
        "The tex_ cases (bench/texture_cases.py): the 20k sphere at 1920x1080 with a 1024 x 1024 "
        "colour checker (cells of 32 texels) repeated 8 x 8 times, stored as 8-bit sRGB RGB, "
        "each case changing one thing: the storage (8-bit sRGB, 8-bit linear, 16-bit linear, "
        "float32; RGB and RGBA), the size (1000 x 600), the repeats (1, 4), the angle (a ground "
        "plane at 80 degrees), the mesh (330k) or the frame (700x700). Both sides read the same "
        "stored values: ours decodes them to float32 linear texels, llvmpipe gets them in the "
        "matching GL internal format (the texture column).", "",
    ]
    if peers.gl_renderer is not None:
        uploads = sorted({kind for r in results for _, kind in r.get("upload", [])})
        lines += [f"Peer: {peers.gl_renderer}, {peers.threads} llvmpipe rasterizer threads in "
                  f"effect; texture upload: {', '.join(uploads) or 'none'}.", ""]
    if not peers.ok:
        lines += [f"llvmpipe not measured: {peers.reason}", ""]

    lines += ["## Time per frame and error", "",
              "| case | size | triangles | texture | ours ms | llvmpipe ms | ours / llvmpipe "
              f"(target <= {RATIO_TARGET}) | ours RMSE | ours p99 | llvmpipe RMSE | llvmpipe p99 |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        ratio = ratio_of(r)
        if ratio is None:
            peer_time, peer_ratio, peer_rmse, peer_p99 = "-", "n/a (no llvmpipe)", "-", "-"
        else:
            peer_time = median_min(r["runs"]["llvmpipe"][0])
            peer_ratio = f"{ratio:.2f} {verdict(ratio <= RATIO_TARGET)}"
            peer_rmse, peer_p99 = (f"{e:.2e}" for e in r["llvmpipe_err"])
        ours_rmse, ours_p99 = (f"{e:.2e}" for e in r["ours_err"])
        cols = [r["case"], f"{r['width']}x{r['height']}", f"{r['triangles']:,}", r["texture"],
                median_min(r["runs"]["ours"][0]), peer_time, peer_ratio, ours_rmse, ours_p99,
                peer_rmse, peer_p99]
        lines.append("| " + " | ".join(cols) + " |")

    lines += ["", "## Parallel efficiency (ours)", "",
              "Speed-up = 1-thread median / 2-thread median; beside it the ratio of the minima, "
              "the frames least disturbed by the machine's other load (which slows a 2-thread "
              "frame, needing both cores, more than a 1-thread one).", "",
              f"| case | 1 thread ms | {THREADS} threads ms | speed-up (target >= {SPEEDUP_TARGET} "
              "at 1080p) | by the minima |",
              "|---|---|---|---|---|"]
    for r in results:
        speedup = speedup_of(r)
        ok = speedup >= SPEEDUP_TARGET if speedup_applies(r) else None
        lines.append(f"| {r['case']} | {median_min(r['runs']['ours_1t'][0])} | "
                     f"{median_min(r['runs']['ours'][0])} | {speedup:.2f}x {verdict(ok)} | "
                     f"{speedup_of_minima(r):.2f}x |")

    lines += ["", "## Where a frame's time goes (ours, ms per stage of the fastest frame)", "",
              "frame.stats of the fastest timed frame; other = the frame's wall time outside the "
              "stages (argument checks, setting the thread count, building the Frame).", ""]
    lines += stage_table(results)

    lines += ["", f"## Peak memory of a render process ({MEMORY_SCENE}, "
              f"{MEMORY_SIZE[0]}x{MEMORY_SIZE[1]}, {THREADS} threads)", ""]
    if memory is None:
        lines.append("Not measured (--skip-memory).")
    else:
        lines += ["Peak RSS of a `python -c` child that imports the renderer, builds the scene and "
                  "renders the frames (the next frame rendered while the last is held, as an "
                  "application's loop does), and of the CLI, Numba cache warm: "
                  "getrusage(RUSAGE_CHILDREN).ru_maxrss after it exits, read in a small wrapper "
                  "process (started from the benchmark process itself, the child would report the "
                  "benchmark's own peak: MEMORY_WRAPPER's comment), and the child's own VmHWM as a "
                  f"check. Each child {MEMORY_REPEATS} times (smallest-largest; the verdict is on "
                  "the largest): where glibc's heap happens to put the buffers moves the peak by "
                  "about 12 MB. MB = 10^6 bytes.",
                  "", f"| run | ru_maxrss MB | VmHWM MB | target < {MEMORY_TARGET_MB} MB |",
                  "|---|---|---|---|"]
        for label, rss, hwm, applies in memory:
            hwm_text = "-" if None in hwm else span(hwm)
            lines.append(f"| {label} | {span(rss)} | {hwm_text} | "
                         f"{verdict(max(rss) < MEMORY_TARGET_MB) if applies else '(for scale)'} |")

    lines += ["", "## Targets", ""]
    lines += [f"- {line}" for line in target_summary(results, memory)]
    path.parent.mkdir(parents=True, exist_ok=True)
    text = "\n".join(lines) + "\n"
    path.write_text(text)
    return text


def target_summary(results, memory) -> list:
    """One line per target: the figure, the target and PASS / FAIL / n/a."""
    out = []
    for r in results:
        ratio = ratio_of(r)
        figure = "no llvmpipe" if ratio is None else f"{ratio:.2f}"
        out.append(f"{r['case']}: ours / llvmpipe {figure} (target <= {RATIO_TARGET}): "
                   f"{verdict(None if ratio is None else ratio <= RATIO_TARGET)}")
    for r in results:
        if speedup_applies(r):
            speedup = speedup_of(r)
            out.append(f"{r['case']}: 2-thread speed-up {speedup:.2f}x (target >= "
                       f"{SPEEDUP_TARGET}): {verdict(speedup >= SPEEDUP_TARGET)}")
    for label, rss, _, applies in memory or []:
        if applies:
            out.append(f"peak RSS, {label}: {span(rss)} MB (target < {MEMORY_TARGET_MB}): "
                       f"{verdict(max(rss) < MEMORY_TARGET_MB)}")
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=15, help="timed frames per side (default 15)")
    parser.add_argument("--scenes", nargs="+", choices=ALL_CASES, default=ALL_CASES,
                        metavar="CASE", help=f"a subset of {', '.join(ALL_CASES)}")
    parser.add_argument("--skip-memory", action="store_true", help="skip the peak-memory children")
    parser.add_argument("--out", default=str(HERE / "results" / "vs_llvmpipe.md"))
    args = parser.parse_args(argv)

    loads = [load_average()]
    peers = Peers()
    if not peers.ok:
        print(f"llvmpipe not available, reporting ours only: {peers.reason}")
    results = []
    try:
        for case in args.scenes:
            results.append(measure_case(case, args.frames, peers))
    finally:
        peers.release()
    memory = None
    if not args.skip_memory:
        print("peak memory:", flush=True)
        memory = measure_memory()
    loads.append(load_average())
    text = write_results(args, results, peers, memory, pathlib.Path(args.out), loads)
    print()
    print(text)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
