"""A roofline of the 1080p frame: each per-pixel stage's bytes and arithmetic, counted from the
kernels' code, against this machine's bandwidth and peak measured in Numba; the limit that
follows, the measured time and the gap between them. Writes bench/results/roofline.md and
roofline.json, and the README's subsection "Against this machine's limits" (between the
roofline markers).

    python bench/roofline.py [--frames N] [--threads T] [--wait S]
    python bench/roofline.py --readme-only    # the README block again, from roofline.json

Machine limits (Numba, best of several runs, per core and for T threads): STREAM-like copy and
triad over 512 MB arrays (memory), a copy within the L1 cache (cache), and chains of
multiply-adds that LLVM compiles to vfmadd on ymm registers (peak; float32 and float64).

Frames: 1920x1080, Phong, trilinear, T threads, colour only, on two scenes: the 20k icosphere
of bench/scenes.py with a 1024 x 1024 checker repeated 8 x 8 times (minified: most pixels read
two mip levels) and one point light, and textured Spot under two point lights.

Counting: COSTS below lists, per stage, what one item (a shaded pixel, a triangle-tile pair, a
mip level read ...) loads, stores and computes, read off the kernels' code; the frame's census
(how many items of each kind it has) comes from the frame's own data, with the project's
kernels. Stage limit = max(memory bytes / memory bandwidth, cache bytes / cache bandwidth,
flops / float64 FMA peak).

Measured time per stage: the tile kernel fuses the stages, so this script runs the frame's own
tile-stage data (the arguments the renderer hands its tile kernel, captured from a real frame)
through drivers that stop after a stage (raster; + gather; + lighting; + combine, which is the
whole tile stage), and the texture lookups alone over the frame's pixels; stage times are the
differences (the method per stage is in the .md). Every timed piece runs once per round,
rounds interleaved, medians over the rounds.
"""
from __future__ import annotations

import argparse
import contextlib
import datetime
import functools
import hashlib
import json
import math
import os
import pathlib
import platform
import re
import resource
import statistics
import sys
import time
from typing import NamedTuple

import numba
import numpy as np
from numba import prange

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import renderer as rd  # noqa: E402
import scenes  # noqa: E402
from scenes import checkerboard, spot_scene  # noqa: E402

WIDTH, HEIGHT = 1920, 1080
THREADS = 2
RENDER = {"shading": "phong", "texture_filter": "trilinear", "aovs": ()}
CHECKER_SIZE = 1024
CHECKER_SQUARES = 32  # cells per side of one copy of the checker
CHECKER_REPEATS = (8, 8)  # copies of the checker along u and v
STREAM_BYTES = 512 << 20  # per array: far beyond the 32 MB L3
STREAM_RUNS = 6
CACHE_COPY_BYTES = 16 << 10  # both arrays of the cache copy: within a core's 32 KB L1
FMA_WIDTH = 512  # elements per thread of the FMA loop (4 KB of float64: L1)
FMA_CHAIN = 8  # dependent multiply-adds per element and pass
FLOP_PEAK_RUNS = 5
PIXEL_CHUNK = 4096  # pixels per work unit of the texture loops
RESULTS = HERE / "results"
README = ROOT / "README.md"
README_START = "<!-- roofline: written by bench/roofline.py from bench/results/roofline.json -->"
README_END = "<!-- roofline: end -->"
# A key of this file's text, captured by every kernel built here: the project's kernel cache
# keys a kernel on its bytecode and closure, not on the constants of its file.
BENCH_KEY = int(hashlib.sha256(pathlib.Path(__file__).read_bytes()).hexdigest()[:12], 16)


# ----------------------------------------------------------------------------------------------
# Scenes


def checker_sphere_scene():
    """bench/scenes.py's 20k textured icosphere (lat-long UVs, seam cut, one point light) with a
    CHECKER_SIZE^2 linear checker repeated CHECKER_REPEATS times instead of Spot's texture."""
    texture = rd.Texture(checkerboard(CHECKER_SIZE, CHECKER_SQUARES), colorspace="linear")
    return scenes.checker_sphere_scene(5, texture, CHECKER_REPEATS)


def untextured(scene):
    """The same scene without UVs or textures: its materials' colours, ambient, lights."""
    out = rd.Scene(ambient=scene.ambient, background=scene.background)
    for mesh, pose in scene.meshes:
        m = mesh.material
        out.add(rd.Mesh(mesh.vertices, mesh.faces, normals=mesh.normals,
                        material=rd.Material(ambient=m.ambient, diffuse=m.diffuse,
                                             specular=m.specular, shininess=m.shininess)),
                pose=pose)
    for light in scene.lights:
        out.add(light)
    return out


SCENES = {
    "sphere": ("20k sphere, 1024² checker x 8", checker_sphere_scene),
    "spot": ("Spot, textured", lambda: spot_scene(True)),
}


# ----------------------------------------------------------------------------------------------
# Machine limits


@numba.njit(parallel=True, cache=True)
def stream_copy(a, b):
    """b[:] = a[:] (float64 (n,) each), split over the threads."""
    for i in prange(a.shape[0]):
        b[i] = a[i]


@numba.njit(parallel=True, cache=True)
def stream_triad(a, b, c, s):
    """a = b + s c (float64 (n,) each), split over the threads."""
    for i in prange(a.shape[0]):
        a[i] = b[i] + s * c[i]


@numba.njit(parallel=True, cache=True)
def cache_copy(a, b, reps):
    """Copy row t of a into row t of b and back, reps times in all, one row per thread (float64
    (threads, n), small enough to stay in L1)."""
    n = a.shape[1]
    for t in prange(a.shape[0]):
        x = a[t]
        y = b[t]
        for r in range(reps):
            if r & 1:
                for i in range(n):
                    x[i] = y[i]
            else:
                for i in range(n):
                    y[i] = x[i]


# contract: lets LLVM fuse v * m + c into one vfmadd (the renderer's kernels do not use it).
@numba.njit(parallel=True, cache=True, fastmath={"contract"})
def fma_chains(x, passes, m, c):
    """passes x (FMA_CHAIN dependent v = v m + c) on every element of x ((threads, FMA_WIDTH),
    float32 or float64), one row per thread: the elements are independent, so the vectorised
    loop keeps several chains of vfmadd in flight. Returns x[0, 0]."""
    n = x.shape[1]
    for t in prange(x.shape[0]):
        row = x[t]
        for _ in range(passes):
            for i in range(n):
                v = row[i]
                for _k in range(FMA_CHAIN):
                    v = v * m + c
                row[i] = v
    return x[0, 0]


def best_seconds(run, repeats):
    """The shortest of `repeats` wall times of run()."""
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best


def fma_registers(dtype) -> dict:
    """{"packed ymm": n, "scalar xmm": m, ...}: the vfmadd instructions of fma_chains compiled
    for `dtype`, by packed (..pd / ..ps, the vectorised loop) or scalar (..sd / ..ss, its
    remainder) and register width (empty without vfmadd)."""
    for sig in fma_chains.signatures:
        if sig[0].dtype == numba.from_dtype(np.dtype(dtype)):
            asm = fma_chains.inspect_asm(sig)
            found = re.findall(r"vfmadd\w*?([ps])[sd]\s+%?([xyz]mm)", asm)
            kinds = [("packed " if p == "p" else "scalar ") + reg for p, reg in found]
            return {kind: kinds.count(kind) for kind in sorted(set(kinds))}
    return {}


def measure_machine(threads: int) -> dict:
    """{figure: {"1": per core, "T": T threads}} in GB/s and GFLOP/s, best of several runs:
    stream_copy (16 B per element: one read, one write, as STREAM counts it), stream_triad
    (24 B), cache_copy (16 B) and fma_chains (2 flops per multiply-add) in float64 and float32;
    and the registers of the FMA loops."""
    n = STREAM_BYTES // 8
    a = np.ones(n)
    b = np.zeros(n)
    c = np.full(n, 0.5)
    out = {"copy": {}, "triad": {}, "cache_copy": {}, "fma_f64": {}, "fma_f32": {}}
    previous = numba.get_num_threads()
    try:
        for t in sorted({1, threads}):
            numba.set_num_threads(t)
            key = str(t)
            stream_copy(a, b)  # compile (or load) and touch every page
            stream_triad(a, b, c, 3.0)
            out["copy"][key] = 16 * n / best_seconds(lambda: stream_copy(a, b), STREAM_RUNS) / 1e9
            out["triad"][key] = 24 * n / best_seconds(lambda: stream_triad(a, b, c, 3.0),
                                                      STREAM_RUNS) / 1e9
            m = CACHE_COPY_BYTES // 16
            x = np.ones((t, m))
            y = np.zeros((t, m))
            reps = (1 << 32) // (16 * m)
            cache_copy(x, y, 2)
            out["cache_copy"][key] = 16 * m * reps * t / best_seconds(
                lambda: cache_copy(x, y, reps), FLOP_PEAK_RUNS) / 1e9
            for name, dtype, passes in (("fma_f64", np.float64, 200000), ("fma_f32", np.float32, 400000)):
                v = np.ones((t, FMA_WIDTH), dtype)
                m_, c_ = dtype(0.999999), dtype(1e-7)
                fma_chains(v, 1, m_, c_)
                seconds = best_seconds(lambda: fma_chains(v, passes, m_, c_), FLOP_PEAK_RUNS)
                out[name][key] = 2 * FMA_CHAIN * FMA_WIDTH * passes * t / seconds / 1e9
    finally:
        numba.set_num_threads(previous)
    del a, b, c
    out["registers"] = {"fma_f64": fma_registers(np.float64), "fma_f32": fma_registers(np.float32)}
    return out


def best_machine(runs: list) -> dict:
    """The best of each figure over several measure_machine results (the machine's limits are
    what it can reach; a slower run was disturbed), keeping the first run's registers."""
    best = {}
    for name in ("copy", "triad", "cache_copy", "fma_f64", "fma_f32"):
        best[name] = {k: max(r[name][k] for r in runs) for k in runs[0][name]}
    best["registers"] = runs[0]["registers"]
    return best


def limits_of(machine: dict, threads: int) -> dict:
    """The rates a stage's limit uses, for `threads` threads: memory bandwidth (the better of
    copy and triad, B/s), cache bandwidth (B/s) and the float64 FMA peak (flop/s)."""
    key = str(threads)
    return {"memory": max(machine["copy"][key], machine["triad"][key]) * 1e9,
            "cache": machine["cache_copy"][key] * 1e9,
            "flops": machine["fma_f64"][key] * 1e9}


# ----------------------------------------------------------------------------------------------
# Counting


class Work(NamedTuple):
    """Bytes to and from main memory, bytes to and from the caches, and floating-point
    operations (+ - x / sqrt, log2 and 2^x each one; a multiply-add two)."""
    memory: float = 0.0
    cache: float = 0.0
    flops: float = 0.0

    def plus(self, other: "Work") -> "Work":
        return Work(self.memory + other.memory, self.cache + other.cache, self.flops + other.flops)

    def times(self, k: float) -> "Work":
        return Work(self.memory * k, self.cache * k, self.flops * k)


class Cost(NamedTuple):
    """What one item of kind `per` (a census key) costs in `stage`, and how it was counted."""
    stage: str
    per: str
    work: Work
    what: str


STAGES = ("raster", "attribute set-up", "LOD", "texel fetch", "lighting", "resolve")

# Read off the kernels for the frames measured here: Phong, one trilinear texture, point
# lights with specular, colour only, one sample per pixel, depth test with hierarchical z.
# Not counted as flops: comparisons, min / max, floor and int <-> float conversions, integer
# index arithmetic. Bytes are those the code loads or stores; "memory" for the data a frame
# touches once (the triangles' data on first use, the texels it reads at least once, the
# colour frame: 25 MB at 1080p), "cache" for re-reads and the per-worker scratch (the span's
# z-buffer and ids, 256 KB per worker; the shading rows F, 60 KB) that stay in L1 / L2.
COSTS = (
    Cost("raster", "pairs", Work(memory=92, flops=25),
         "per (sub-triangle, tile) pair (raster_tile's loop over the bin): bins[q] 4 B, bbox "
         "16 B, corners 24 B, plane rows 1/w and d/w 48 B; 1/w divided by d/w (3), both "
         "planes moved to the sample (2 x 5), three edge crossings (_crossing: a division, a "
         "negation, two products: 3 x 4)"),
    Cost("raster", "rows", Work(flops=6),
         "per row of a pair's rectangle: the three crossings' estimates f + g y (3 x 2); the "
         "span search itself is integer"),
    Cost("raster", "visited", Work(cache=4, flops=3),
         "per covered sample visited (overdraw included): 1/d = pa (x + 0.5) + row (3), the "
         "depth test's zbuf read (4 B)"),
    Cost("raster", "passes", Work(cache=8),
         "per sample passing the depth test: zbuf and sid stores (4 + 4 B)"),
    Cost("raster", "pixels", Work(cache=4),
         "per frame pixel: the span's sid read once, to find what to reset (the gather's scan)"),
    Cost("raster", "covered", Work(cache=8),
         "per visible pixel: zbuf and sid reset for the next span (4 + 4 B)"),
    Cost("attribute set-up", "triangles", Work(memory=252),
         "per visible sub-triangle, once: its data (as per run) from memory"),
    Cost("attribute set-up", "runs", Work(cache=308, flops=12),
         "per run of one sub-triangle in a 256-pixel chunk of a row (gather_row): sub_src 4 B, "
         "4 planes 96 B, faces 12 B, face_material 4 B, kd and shininess 16 B, texture index "
         "4 B, its filter, first level, level count and wrap modes 40 B, lod bias / min / "
         "max 24 B, 3 UVs 24 B, face normal 12 B, 3 normals 36 B, 3 positions "
         "36 B; the planes' row offsets (4 x 2) and the UV differences (4)"),
    Cost("attribute set-up", "covered", Work(cache=112, flops=92),
         "per shaded pixel: x + 0.5 (1); w = 1 / plane_0 (3); b1, b2 (2 x 3), b0 (2); "
         "d b1/dx, d b2/dx, d b1/dy, d b2/dy (4 x 3); u, v (2 x 5) and their four "
         "derivatives (4 x 3); kd x texel (3); the normal interpolated (15), its length (5), "
         "sqrt, reciprocal, scaling (5); the position (15); the depth w plane_3 (3); stores "
         "11 rows of F (88 B) and xs, mats, tris (24 B)"),
    Cost("LOD", "textured", Work(cache=16, flops=12),
         "per textured pixel (the gather's footprint_in_texels, then footprint_levels' "
         "levels from pmax's exponent): base size 16 B; derivatives in texels (4), the "
         "footprint's two lengths (2 x 4); the exponent and mantissa (frexp) not counted"),
    Cost("texel fetch", "textured", Work(flops=2),
         "per textured pixel (footprint_levels): the blend weight 2 m - 1 (2)"),
    Cost("texel fetch", "levels", Work(cache=72, flops=35),
         "per mip level read (bilinear_level): its (offset, w, h) 24 B and 4 texels x 12 B "
         "(float32 RGB); u, v reduced and scaled to texels (2 x 3), fractions (2), 1 - fx, "
         "1 - fy (2), 4 weights (4), 3 channels x (4 products + 3 sums) (21)"),
    Cost("texel fetch", "blended", Work(flops=9),
         "per pixel reading two levels: r0 + f (r1 - r0) for 3 channels (9)"),
    Cost("texel fetch", "texels", Work(memory=12),
         "per distinct texel the frame reads: 12 B from memory once"),
    Cost("lighting", "covered", Work(cache=96, flops=16),
         "per shaded pixel (light_sums_span): 6 sums cleared (48 B); the view vector e - e_w p "
         "(6), its length (5), sqrt and reciprocal (2), scaled (3), p read 24 B, v stored 24 B"),
    Cost("lighting", "light_pixels", Work(cache=328, flops=101),
         "per shaded pixel and point light: l = L - p (3), r² (5), sqrt, reciprocal (2), l "
         "scaled (3), 1/r² (1), n.l (5), att max(n.l, 0) (1), D += I diff (6); h = l + v (3), "
         "|h|² (5), sqrt, reciprocal (2), n.h (5), scaled (1); pow_unit's x^p (log2 by a "
         "degree-15 odd series, 2^x by a degree-12 Taylor polynomial: 52); S += I att x^p (7); "
         "bytes: p, n, D read and D written 96 B, v read, cos and att stored 40 B, pow_unit's "
         "four passes 128 B, att, x^p, S read and S written 64 B"),
    Cost("resolve", "covered", Work(memory=12, cache=124, flops=15),
         "per shaded pixel (combine): xs, mats 16 B, ka, ks 24 B, ambient 12 B, F rows kd, D, "
         "S 72 B; ka Ia + kd D + ks S per channel (3 x 5); the colour stored (3 x float32, "
         "memory)"),
    Cost("resolve", "background", Work(memory=12),
         "per background pixel: the background colour stored (12 B, in the gather's fill)"),
)


def stage_work(census: dict, costs=COSTS) -> dict:
    """{stage: Work per frame}: each cost times its census count (census: {per: count})."""
    work = {stage: Work() for stage in STAGES}
    for cost in costs:
        work[cost.stage] = work[cost.stage].plus(cost.work.times(census[cost.per]))
    return work


def limit_seconds(work: Work, rates: dict) -> float:
    """The least time `work` needs at `rates` (limits_of): max(memory bytes / memory bandwidth,
    cache bytes / cache bandwidth, flops / peak). Each resource alone sets a floor; they can
    overlap, so the largest floor is the limit."""
    return max(work.memory / rates["memory"], work.cache / rates["cache"],
               work.flops / rates["flops"])


def binding(work: Work, rates: dict) -> str:
    """Which of memory, cache or flops sets limit_seconds."""
    times = {"memory": work.memory / rates["memory"], "cache": work.cache / rates["cache"],
             "flops": work.flops / rates["flops"]}
    return max(times, key=times.get)


def gap(measured_s: float, limit_s: float) -> float:
    """measured / limit: how many times the limit a stage takes."""
    return measured_s / limit_s if limit_s > 0 else math.inf


def frame_work(work: dict) -> Work:
    """The whole frame's work: the stages' sum."""
    total = Work()
    for stage in STAGES:
        total = total.plus(work[stage])
    return total


# ----------------------------------------------------------------------------------------------
# The frame's tile-stage arguments, captured from a real frame


@contextlib.contextmanager
def captured_tile_call():
    """Within the block, rd.render records the features of its tile kernel and the arguments it
    runs it with (after worker and counter) into the yielded dict ("features", "args"). The
    arguments are the frame's own: its bins, geometry, textures and lights."""
    from renderer import kernel_calls
    from renderer.kernels import variants

    seen = {}
    run, tile_kernel = kernel_calls.CompileLog.run, variants.tile_kernel

    def recording_run(self, kernel, label, n_workers, *args):
        if label == "raster and shade":
            seen["args"] = args
        return run(self, kernel, label, n_workers, *args)

    def recording_tile_kernel(features):
        seen["features"] = features
        return tile_kernel(features)

    kernel_calls.CompileLog.run = recording_run
    variants.tile_kernel = recording_tile_kernel
    try:
        yield seen
    finally:
        kernel_calls.CompileLog.run = run
        variants.tile_kernel = tile_kernel


def capture_frame(scene, camera, threads):
    """(features, tile arguments) of one frame of `scene`: the scratch arrays among them (bins,
    camera-relative positions), which the next frame overwrites, copied; the colour target a
    buffer of our own."""
    from renderer.kernels.layout import Bins, Target

    with captured_tile_call() as seen:
        rd.render(scene, camera, WIDTH, HEIGHT, threads=threads, **RENDER)
    features = seen["features"]
    # The arguments up to the target (a later version of the tile kernel may take more).
    specular, bins, grid, geometry, materials, textures, environment, lights, target = seen["args"][:9]
    bins = Bins(*(np.array(a) if a.flags.writeable else a for a in bins))
    geometry = geometry._replace(rel_pos=np.array(geometry.rel_pos))
    target = Target(np.empty_like(target.color), target.depth, target.normal, target.triangle_id,
                    target.alpha, np.zeros_like(target.hidden))
    return features, (specular, bins, grid, geometry, materials, textures, environment, lights,
                      target)


# ----------------------------------------------------------------------------------------------
# Stage drivers: the tile kernel's loop, stopped after a stage

RASTER_ONLY, TO_GATHER, TO_LIGHT, FULL, EMPTY, CAPTURE = range(6)
DRIVER_NAMES = {RASTER_ONLY: "raster", TO_GATHER: "raster + gather",
                TO_LIGHT: "raster + gather + lighting", FULL: "raster + gather + lighting + combine",
                EMPTY: "gather of an empty frame"}


def check_features(features):
    """The drivers follow the tile kernel's path for opaque, one-sample, Phong frames."""
    from renderer.kernels.layout import SHADE_PHONG

    if (features.msaa or features.alpha_blend or features.alpha_mask or features.toksvig
            or features.shading != SHADE_PHONG):
        raise ValueError(f"the stage drivers cover opaque one-sample Phong frames, not {features}")


@functools.lru_cache(maxsize=None)
def make_stage_driver(features, mode: int):
    """A worker kernel with render_tiles' arguments (and `seen`, (H, W) int32) that runs the
    tile kernel's stages for `features` (renderer/kernels/tiles.py, opaque one-sample path) up
    to `mode`: RASTER_ONLY rasterises each span and resets its buffers behind it as the gather
    would; TO_GATHER adds the gather, TO_LIGHT the light sums, FULL the combine (the whole tile
    stage); EMPTY runs the gather on spans nothing was rasterised into (a background fill of
    every pixel); CAPTURE is RASTER_ONLY writing each visible pixel's sub-triangle into seen."""
    from renderer.kernels.gather import gather_features, make_gather_row
    from renderer.kernels.jit import borrowed, kernel
    from renderer.kernels.raster import make_raster_tile
    from renderer.kernels.shade import light_sums_span
    from renderer.kernels.tiles import SHADE_CHUNK, SPAN_TILES, _make_combine
    from renderer.kernels.work_queue import next_unit

    check_features(features)
    # The arguments the tile kernel gives the factory, so that both share one raster_tile.
    raster_tile = make_raster_tile(features.depth_test, features.hierarchical_z, False, 0, False)
    gather_row = make_gather_row(gather_features(features))
    combine = _make_combine(features.additive, features.occlusion)
    RASTER = mode != EMPTY
    GATHER = mode in (TO_GATHER, TO_LIGHT, FULL, EMPTY)
    LIGHT = mode in (TO_LIGHT, FULL)
    COMBINE = mode == FULL
    KEEP = mode == CAPTURE
    KEY = BENCH_KEY

    @kernel(nogil=True)
    def stage_driver(worker, work_counter, specular, bins, grid, geometry, materials, textures,
                     environment, lights, target, buffers, seen):
        """render_tiles up to a stage (make_stage_driver), with the workers' buffers of
        driver_buffers (row `worker` this worker's); seen (H, W) int32, written in CAPTURE
        mode only."""
        key = KEY  # noqa: F841 (part of the cache key)
        bins = borrowed(bins); grid = borrowed(grid); geometry = borrowed(geometry)
        materials = borrowed(materials); textures = borrowed(textures)
        environment = borrowed(environment); lights = borrowed(lights); target = borrowed(target)
        width = grid.width; height = grid.height; tile_size = grid.tile_size
        tiles_x = grid.tiles_x; sample_offsets = grid.sample_offsets
        tile_start = bins.tile_start; footprint = grid.footprint
        color = target.color; hidden = target.hidden; table = materials.table
        tiles_y = (height + tile_size - 1) // tile_size
        spans_x = (tiles_x + SPAN_TILES - 1) // SPAN_TILES
        n_units = tiles_y * spans_x
        stride = SPAN_TILES * tile_size
        plane = stride * tile_size
        zbuf = buffers[0][worker]; sid = buffers[1][worker]; F = buffers[2][worker]
        xs = buffers[3][worker]; mats = buffers[4][worker]; tris = buffers[5][worker]
        scratch_i = buffers[6][worker]; pass_dx = buffers[7][worker]; pass_dy = buffers[8][worker]
        hiz_far = buffers[9][worker]; hiz_spanned = buffers[10][worker]
        while True:
            unit = next_unit(work_counter)
            if unit >= n_units:
                break
            ty = unit // spans_x
            tx_first = (unit - ty * spans_x) * SPAN_TILES
            tx_last = min(tx_first + SPAN_TILES, tiles_x)
            ox = tx_first * tile_size
            y0 = ty * tile_size
            y1 = min(y0 + tile_size, height)
            ox1 = min(tx_last * tile_size, width)
            if RASTER:
                for tx in range(tx_first, tx_last):
                    tile = ty * tiles_x + tx
                    x0 = tx * tile_size
                    hidden[worker] += raster_tile(
                        x0, y0, min(x0 + tile_size, width), y1, ox, stride, bins,
                        tile_start[tile], tile_start[tile + 1], zbuf, sid, plane,
                        sample_offsets, hiz_far, hiz_spanned, footprint, geometry, materials,
                        textures)
            for y in range(y0, y1):
                row_base = (y - y0) * stride - ox
                if not GATHER:  # what the gather clears behind it, for the next span
                    for x in range(ox, ox1):
                        at = row_base + x
                        if sid[at] >= 0:
                            if KEEP:
                                seen[y, x] = sid[at]
                            sid[at] = -1
                            zbuf[at] = 0.0
                    continue
                for xc in range(ox, ox1, SHADE_CHUNK):
                    xe = min(xc + SHADE_CHUNK, ox1)
                    n = gather_row(y, xc, xe, zbuf, sid, row_base, True, pass_dx[0],
                                   pass_dy[0], bins, grid, geometry, materials, textures,
                                   environment, lights, target, F, xs, mats, tris)
                    if LIGHT:
                        light_sums_span(n, F, lights.vec, lights.rgb, lights.kind, lights.eye,
                                        scratch_i, specular)
                    if COMBINE:
                        combine(n, y, F, xs, mats, table, lights.ambient, color)

    return stage_driver


def driver_buffers(n_workers, grid, depth_dtype):
    """The drivers' per-worker buffers, one row per worker, as the tile kernel's own: the span's
    z-buffer (depth_dtype, cleared to 0) and sub-triangle ids (int32, -1), the shading rows F
    (N_FIELDS, SHADE_CHUNK) float64, xs, mats, tris and scratch_i (SHADE_CHUNK,) int64, the
    MSAA centroid offsets pass_dx, pass_dy (1, SHADE_CHUNK) float64 (zeros: one sample), and
    hierarchical z's bound (1,) float64 and count (1,) int64. The drivers leave the span
    buffers cleared, as they found them."""
    from renderer.kernels.shade import N_FIELDS
    from renderer.kernels.tiles import SHADE_CHUNK, SPAN_TILES

    plane = SPAN_TILES * grid.tile_size * grid.tile_size
    return (np.zeros((n_workers, plane), depth_dtype), np.full((n_workers, plane), -1, np.int32),
            np.zeros((n_workers, N_FIELDS, SHADE_CHUNK)),
            *(np.zeros((n_workers, SHADE_CHUNK), np.int64) for _ in range(4)),
            np.zeros((n_workers, 1, SHADE_CHUNK)), np.zeros((n_workers, 1, SHADE_CHUNK)),
            np.zeros((n_workers, 1)), np.zeros((n_workers, 1), np.int64))


def run_driver(features, mode, args, buffers, threads, seen=None):
    """Wall seconds of one run of make_stage_driver(features, mode) over the frame's args with
    driver_buffers `buffers`."""
    from renderer.tile_threads import run_workers

    driver = make_stage_driver(features, mode)
    if seen is None:
        seen = np.zeros((1, 1), np.int32)
    start = time.perf_counter()
    run_workers(driver, threads, *args, buffers, seen)
    return time.perf_counter() - start


# ----------------------------------------------------------------------------------------------
# The frame's census: how many items of each kind its stages handle

# Rows of the per-pixel inputs of the texture loops (pixel_inputs).
IN_U, IN_V, IN_DUDX, IN_DVDX, IN_DUDY, IN_DVDY, IN_LAM, IN_TEX = range(8)


@functools.lru_cache(maxsize=None)
def make_pixel_inputs(features):
    """pixel_inputs for `features`' texture filters (see its docstring)."""
    from renderer.kernels.jit import kernel
    from renderer.kernels.layout import TI_FIRST, TI_LEVELS, TI_WRAP_S, TI_WRAP_T
    from renderer.kernels.texture_sample import _reduce, _wrap_near, clamp_lod, uv_and_derivatives
    from renderer.kernels.tiles import SPAN_TILES

    KEY = BENCH_KEY

    @kernel
    def pixel_inputs(seen, tile_size, tiles_x, bins, geometry, materials, textures, out, marks):
        """For each visible pixel of seen ((H, W) int32 sub-triangle ids, -1 empty), in the
        order the tile kernel shades them (span by span, row by row), its UV, their screen
        derivatives, its clamped trilinear level of detail and its texture: out (8, >= n)
        float64 rows IN_*, computed with the gather's formulas (gather_row) and the sampler's
        (sample_texture, trilinear). marks ((texels,) uint8, zeros) gets a 1 for each texel the
        bilinear taps of those levels read. Returns (n, mip levels read, pixels reading two
        levels)."""
        key = KEY  # noqa: F841 (part of the cache key)
        planes = bins.planes; sub_src = bins.sub_src; faces = geometry.faces; uvs = geometry.uvs
        face_material = geometry.face_material; material_texture = materials.texture
        levels = textures.levels; info = textures.info; tex_lod = textures.lod
        height, width = seen.shape
        tiles_y = (height + tile_size - 1) // tile_size
        spans_x = (tiles_x + SPAN_TILES - 1) // SPAN_TILES
        n = 0
        n_levels_read = 0
        n_blended = 0
        for unit in range(tiles_y * spans_x):
            ty = unit // spans_x
            ox = (unit - ty * spans_x) * SPAN_TILES * tile_size
            ox1 = min(ox + SPAN_TILES * tile_size, width)
            for y in range(ty * tile_size, min(ty * tile_size + tile_size, height)):
                py = y + 0.5
                for x in range(ox, ox1):
                    s = seen[y, x]
                    if s < 0:
                        continue
                    t = sub_src[s]
                    tex = material_texture[face_material[t]]
                    out[IN_TEX, n] = tex
                    if tex < 0:
                        n += 1
                        continue
                    px = x + 0.5
                    pa0 = planes[s, 0, 0]; q0 = planes[s, 0, 2] + planes[s, 0, 1] * py
                    pa1 = planes[s, 1, 0]; q1 = planes[s, 1, 2] + planes[s, 1, 1] * py
                    pa2 = planes[s, 2, 0]; q2 = planes[s, 2, 2] + planes[s, 2, 1] * py
                    w = 1.0 / (pa0 * px + q0)
                    b1 = (pa1 * px + q1) * w
                    b2 = (pa2 * px + q2) * w
                    b0 = 1.0 - b1 - b2
                    d1x = (pa1 - b1 * pa0) * w; d2x = (pa2 - b2 * pa0) * w
                    d1y = (planes[s, 1, 1] - b1 * planes[s, 0, 1]) * w
                    d2y = (planes[s, 2, 1] - b2 * planes[s, 0, 1]) * w
                    i0 = faces[t, 0]; i1 = faces[t, 1]; i2 = faces[t, 2]
                    u, v, dudx, dvdx, dudy, dvdy = uv_and_derivatives(
                        b0, b1, b2, np.float64(uvs[i0, 0]), np.float64(uvs[i1, 0]),
                        np.float64(uvs[i2, 0]), np.float64(uvs[i0, 1]), np.float64(uvs[i1, 1]),
                        np.float64(uvs[i2, 1]), d1x, d2x, d1y, d2y)
                    first = info[tex, TI_FIRST]; count = info[tex, TI_LEVELS]
                    ws = info[tex, TI_WRAP_S]; wt = info[tex, TI_WRAP_T]
                    ux = dudx * levels[first, 1]; vx = dvdx * levels[first, 2]
                    uy = dudy * levels[first, 1]; vy = dvdy * levels[first, 2]
                    pmax = max(math.sqrt(ux * ux + vx * vx), math.sqrt(uy * uy + vy * vy))
                    lam = clamp_lod(tex_lod, tex, math.log2(pmax) if pmax > 0.0 else -math.inf)
                    lam = min(lam, count - 1.0)
                    out[IN_U, n] = u; out[IN_V, n] = v
                    out[IN_DUDX, n] = dudx; out[IN_DVDX, n] = dvdx
                    out[IN_DUDY, n] = dudy; out[IN_DVDY, n] = dvdy
                    out[IN_LAM, n] = lam
                    # trilinear's choice of levels, and the taps of bilinear_level on each.
                    top = count - 1
                    level = first
                    reads = 1
                    if lam >= top:
                        level = first + top
                    elif lam > 0.0:
                        d = int(math.floor(lam))
                        level = first + d
                        if 2.0 ** (lam - d) - 1.0 != 0.0:
                            reads = 2
                    n_levels_read += reads
                    if reads == 2:
                        n_blended += 1
                    for lv in range(level, level + reads):
                        offset = levels[lv, 0]; lw = levels[lv, 1]; lh = levels[lv, 2]
                        ix = int(math.floor(_reduce(u, ws) * lw - 0.5))
                        iy = int(math.floor(_reduce(v, wt) * lh - 0.5))
                        for jy in (iy, iy + 1):
                            row = offset + _wrap_near(jy, lh, wt) * lw
                            for jx in (ix, ix + 1):
                                marks[row + _wrap_near(jx, lw, ws)] = 1
                    n += 1
        return n, n_levels_read, n_blended

    return pixel_inputs


@functools.lru_cache(maxsize=None)
def make_raster_census(features):
    """raster_census for `features`' raster variant (see its docstring)."""
    from renderer.kernels.jit import kernel
    from renderer.kernels.raster import make_raster_tile

    # The arguments the tile kernel gives the factory, so that both share one raster_tile.
    raster_tile = make_raster_tile(features.depth_test, features.hierarchical_z, False, 0, False)
    KEY = BENCH_KEY

    @kernel
    def raster_census(bins, grid, geometry, materials, textures):
        """(pairs, rows, visited samples, depth-test passes) of the frame's raster, counted
        with the project's raster_tile itself: tile by tile, each binned sub-triangle drawn
        alone into an empty tile buffer (its coverage in the tile: the samples it visits) and
        into the tile's buffer in the frame's order (the samples where it wins the depth test
        at that moment). Drawn one at a time, no triangle is skipped by hierarchical z."""
        key = KEY  # noqa: F841 (part of the cache key)
        bbox = bins.bbox; binned = bins.bins; tile_start = bins.tile_start
        width = grid.width; height = grid.height; size = grid.tile_size; tiles_x = grid.tiles_x
        tiles_y = (height + size - 1) // size
        plane = size * size
        alone_z = np.zeros(plane, geometry.rel_pos.dtype)
        alone_id = np.full(plane, -1, np.int32)
        frame_z = np.zeros(plane, geometry.rel_pos.dtype)
        frame_id = np.full(plane, -1, np.int32)
        far = np.zeros(1)
        spanned = np.zeros(1, np.int64)
        pairs = 0; rows = 0; visited = 0; passes = 0
        for tile in range(tiles_y * tiles_x):
            ty = tile // tiles_x
            tx0 = (tile - ty * tiles_x) * size
            ty0 = ty * size
            tx1 = min(tx0 + size, width)
            ty1 = min(ty0 + size, height)
            for q in range(tile_start[tile], tile_start[tile + 1]):
                s = binned[q]
                x0 = max(bbox[s, 0], tx0); x1 = min(bbox[s, 1], tx1 - 1)
                y0 = max(bbox[s, 2], ty0); y1 = min(bbox[s, 3], ty1 - 1)
                if x0 > x1 or y0 > y1:
                    continue
                pairs += 1
                rows += y1 - y0 + 1
                for z, ids in ((alone_z, alone_id), (frame_z, frame_id)):
                    raster_tile(tx0, ty0, tx1, ty1, tx0, size, bins, q, q + 1, z, ids, plane,
                                grid.sample_offsets, far, spanned, grid.footprint, geometry,
                                materials, textures)
                for y in range(y0, y1 + 1):
                    for x in range(x0, x1 + 1):
                        at = (y - ty0) * size + x - tx0
                        if alone_id[at] == s:
                            visited += 1
                            alone_id[at] = -1
                            alone_z[at] = 0.0
                        if frame_id[at] == s:
                            passes += 1
            frame_z[:] = 0.0
            frame_id[:] = -1
        return pairs, rows, visited, passes

    return raster_census


def runs_of(seen: np.ndarray, chunk: int) -> int:
    """Runs of one sub-triangle within the chunk-wide pieces of each row (how gather_row walks
    a row: seen (H, W) int32, -1 empty)."""
    covered = seen >= 0
    start = covered.copy()
    start[:, 1:] &= (seen[:, 1:] != seen[:, :-1]) | (np.arange(1, seen.shape[1]) % chunk == 0)
    return int(start.sum())


def frame_census(features, args, buffers, threads):
    """(census {per: count} for stage_work, seen (H, W) int32, per-pixel inputs (8, n) of the
    texture loops) of the frame whose tile arguments are args (buffers: driver_buffers)."""
    from renderer.kernels.layout import LIGHT_POINT
    from renderer.kernels.tiles import SHADE_CHUNK

    specular, bins, grid, geometry, materials, textures, environment, lights, target = args
    seen = np.full((HEIGHT, WIDTH), -1, np.int32)
    run_driver(features, CAPTURE, args, buffers, threads, seen)
    covered = int((seen >= 0).sum())
    inputs = np.zeros((8, covered))
    marks = np.zeros(len(textures.texels), np.uint8)
    n, levels_read, blended = make_pixel_inputs(features)(
        seen, grid.tile_size, grid.tiles_x, bins, geometry, materials, textures, inputs, marks)
    assert n == covered
    pairs, rows, visited, passes = make_raster_census(features)(bins, grid, geometry, materials,
                                                                textures)
    n_lights = len(lights.kind)
    if not (np.asarray(lights.kind) == LIGHT_POINT).all():
        raise ValueError("COSTS counts point lights only")
    textured = int((inputs[IN_TEX] >= 0).sum())
    lam = inputs[IN_LAM][inputs[IN_TEX] >= 0]
    census = {
        "pixels": WIDTH * HEIGHT, "covered": covered, "background": WIDTH * HEIGHT - covered,
        "pairs": pairs, "rows": rows, "visited": visited, "passes": passes,
        "triangles": int(np.unique(seen[seen >= 0]).size), "runs": runs_of(seen, SHADE_CHUNK),
        "textured": textured, "levels": levels_read, "blended": blended,
        "texels": int(marks.sum()), "lights": n_lights, "light_pixels": covered * n_lights,
        "binned": int(bins.tile_start[-1]),
        "lod_median": float(np.median(lam)) if len(lam) else 0.0,
        "lod_p10": float(np.percentile(lam, 10)) if len(lam) else 0.0,
        "lod_p90": float(np.percentile(lam, 90)) if len(lam) else 0.0,
    }
    return census, seen, inputs


# ----------------------------------------------------------------------------------------------
# The texture lookups alone

NULL_LOOP, FETCH_LOOP, SAMPLE_LOOP = range(3)


@functools.lru_cache(maxsize=None)
def make_texture_loop(features, mode: int):
    """A worker kernel that walks the frame's textured pixels (pixel_inputs' rows, chunks of
    PIXEL_CHUNK taken from the shared counter) and, per pixel, reads all eight inputs and
    stores one result: NULL_LOOP nothing more (the loop's own cost), FETCH_LOOP trilinear at
    the pixel's level of detail (the texel fetch), SAMPLE_LOOP the gather's lookup from the UV
    derivatives (level of detail and texel fetch: gather_row's own trilinear path when every
    texture is trilinear, else the frame's sample_texture)."""
    from renderer.kernels.jit import borrowed, kernel
    from renderer.kernels.layout import TI_FIRST, TI_LEVELS, TI_WRAP_S, TI_WRAP_T
    from renderer.kernels.texture_sample import (FILTER_TRILINEAR, footprint_in_texels,
                                                 footprint_levels, make_sample_texture, trilinear,
                                                 trilinear_blend)
    from renderer.kernels.work_queue import next_unit

    sample = make_sample_texture(features.filters)
    DIRECT = features.filters == 1 << FILTER_TRILINEAR  # as gather_row's DIRECT_TRILINEAR
    MODE = mode
    KEY = BENCH_KEY

    @kernel(nogil=True)
    def texture_loop(worker, work_counter, inputs, n, textures, out):
        """out[i] = the lookup of pixel i of inputs ((8, >= n) float64) plus its other inputs."""
        key = KEY  # noqa: F841 (part of the cache key)
        textures = borrowed(textures)
        texels = textures.texels; levels = textures.levels; info = textures.info
        tex_lod = textures.lod; max_aniso = textures.max_aniso
        n_units = (n + PIXEL_CHUNK - 1) // PIXEL_CHUNK
        while True:
            unit = next_unit(work_counter)
            if unit >= n_units:
                break
            for i in range(unit * PIXEL_CHUNK, min(n, unit * PIXEL_CHUNK + PIXEL_CHUNK)):
                tex = int(inputs[IN_TEX, i])
                u = inputs[IN_U, i]; v = inputs[IN_V, i]; lam = inputs[IN_LAM, i]
                dudx = inputs[IN_DUDX, i]; dvdx = inputs[IN_DVDX, i]
                dudy = inputs[IN_DUDY, i]; dvdy = inputs[IN_DVDY, i]
                if tex < 0:
                    out[i] = 0.0
                elif MODE == NULL_LOOP:
                    out[i] = u + v + lam + dudx + dvdx + dudy + dvdy
                elif MODE == FETCH_LOOP:
                    r, g, b = trilinear(texels, levels, info[tex, TI_FIRST], info[tex, TI_LEVELS],
                                        info[tex, TI_WRAP_S], info[tex, TI_WRAP_T], u, v, lam)
                    out[i] = r + g + b + dudx + dvdx + dudy + dvdy
                elif DIRECT:  # as gather_row's DIRECT_TRILINEAR
                    first = info[tex, TI_FIRST]
                    _, _, _, _, px, py = footprint_in_texels(levels, first, dudx, dvdx, dudy, dvdy)
                    level, f = footprint_levels(tex_lod, tex, first, info[tex, TI_LEVELS],
                                                max(px, py))
                    r, g, b = trilinear_blend(texels, levels, level, f, info[tex, TI_WRAP_S],
                                              info[tex, TI_WRAP_T], u, v)
                    out[i] = r + g + b + lam
                else:
                    r, g, b, _ = sample(texels, levels, info, tex_lod, tex, u, v, dudx, dvdx,
                                        dudy, dvdy, max_aniso)
                    out[i] = r + g + b + lam

    return texture_loop


def run_texture_loop(features, mode, inputs, textures, threads, out):
    """Wall seconds of one run of make_texture_loop(features, mode)."""
    from renderer.tile_threads import run_workers

    loop = make_texture_loop(features, mode)
    start = time.perf_counter()
    run_workers(loop, threads, inputs, inputs.shape[1], textures, out)
    return time.perf_counter() - start


# ----------------------------------------------------------------------------------------------
# Timing

PIECES = ("frame", "raster", "gather", "light", "full", "empty", "null", "fetch", "sample",
          "gather_untextured")


def time_rounds(prepared: dict, rounds: int, threads: int) -> dict:
    """{scene: {piece: [seconds per round]}} plus the real frames' stats: every piece of every
    scene once per round (the real frame, the five drivers, the three texture loops), the
    order rotated from round to round, so that the machine's slow phases hit all alike."""
    times = {name: {piece: [] for piece in PIECES} for name in prepared}
    stats = {name: [] for name in prepared}
    jobs = []
    for name, p in prepared.items():
        def frame(p=p, name=name):
            start = time.perf_counter()
            f = rd.render(p["scene"], p["camera"], WIDTH, HEIGHT, threads=threads, **RENDER)
            seconds = time.perf_counter() - start
            stats[name].append(dict(f.stats, total=seconds))
            return seconds
        jobs.append((name, "frame", frame))
        for piece, mode in (("raster", RASTER_ONLY), ("gather", TO_GATHER), ("light", TO_LIGHT),
                            ("full", FULL), ("empty", EMPTY)):
            jobs.append((name, piece, lambda p=p, mode=mode: run_driver(
                p["features"], mode, p["args"], p["buffers"], threads)))
        jobs.append((name, "gather_untextured", lambda p=p: run_driver(
            p["plain_features"], TO_GATHER, p["plain_args"], p["buffers"], threads)))
        for piece, mode in (("null", NULL_LOOP), ("fetch", FETCH_LOOP), ("sample", SAMPLE_LOOP)):
            jobs.append((name, piece, lambda p=p, mode=mode: run_texture_loop(
                p["features"], mode, p["inputs"], p["args"][5], threads, p["out"])))
    for _ in range(2):  # warm-up: compile or load every piece, touch its memory
        for _, _, job in jobs:
            job()
    for stat in stats.values():
        stat.clear()
    for r in range(rounds):
        shift = (r * 5) % len(jobs)
        for name, piece, job in jobs[shift:] + jobs[:shift]:
            times[name][piece].append(job())
        print(f"  round {r + 1}/{rounds}", flush=True)
    return {"times": times, "stats": stats}


def stage_times(times: dict, census: dict) -> dict:
    """{stage: [seconds per round]} from one scene's pieces (time_rounds), each round's pieces
    combined alone, so that a round's common slowness cancels in its differences:
    raster = raster driver; gather = (raster + gather) - raster; lighting = (+ lighting) -
    (+ gather); combine = full - (+ lighting); background fill = empty-frame gather x the
    frame's background share; texel fetch = fetch loop - null loop; LOD = sample loop - fetch
    loop; attribute set-up = gather - LOD - texel fetch - background fill; resolve = combine +
    background fill."""
    share = census["background"] / census["pixels"]
    out = {stage: [] for stage in STAGES}
    extra = {"tile stage (drivers)": [], "combine": [], "background fill": [], "gather": [],
             "texturing in situ": [], "texturing alone": []}
    for k in range(len(times["frame"])):
        t = {piece: times[piece][k] for piece in PIECES}
        gather = t["gather"] - t["raster"]
        fill = t["empty"] * share
        fetch = t["fetch"] - t["null"]
        lod = t["sample"] - t["fetch"]
        combine = t["full"] - t["light"]
        out["raster"].append(t["raster"])
        out["attribute set-up"].append(gather - lod - fetch - fill)
        out["LOD"].append(lod)
        out["texel fetch"].append(fetch)
        out["lighting"].append(t["light"] - t["gather"])
        out["resolve"].append(combine + fill)
        extra["tile stage (drivers)"].append(t["full"])
        extra["combine"].append(combine)
        extra["background fill"].append(fill)
        extra["gather"].append(gather)
        extra["texturing in situ"].append(t["gather"] - t["gather_untextured"])
        extra["texturing alone"].append(lod + fetch)
    out.update(extra)
    return out


def median_iqr(values) -> tuple:
    """(median, half the interquartile range) of a list of seconds."""
    q1, med, q3 = np.percentile(values, [25, 50, 75])
    return float(med), float((q3 - q1) / 2)


# ----------------------------------------------------------------------------------------------
# The machine and its load


def cpu_model() -> str:
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def cpu_flags() -> set:
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


def caches() -> str:
    """The CPU's caches as Linux lists them for cpu0, e.g. 'L1d 32K, L2 512K, L3 32768K'."""
    out = []
    base = pathlib.Path("/sys/devices/system/cpu/cpu0/cache")
    for index in sorted(base.glob("index*")):
        try:
            kind = (index / "type").read_text().strip()
            if kind == "Instruction":
                continue
            level = (index / "level").read_text().strip()
            size = (index / "size").read_text().strip()
            out.append(f"L{level}{'d' if kind == 'Data' else ''} {size}")
        except OSError:
            continue
    return ", ".join(out) or "unknown"


def load_average() -> float:
    try:
        return float(pathlib.Path("/proc/loadavg").read_text().split()[0])
    except OSError:
        return math.nan


def cpu_times():
    """(busy, steal, total) jiffies of the whole machine (/proc/stat) and this process's CPU
    seconds (all its threads)."""
    fields = [int(v) for v in pathlib.Path("/proc/stat").read_text().split("\n")[0].split()[1:]]
    idle = fields[3] + fields[4]
    steal = fields[7] if len(fields) > 7 else 0
    total = sum(fields[:8])
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return total - idle - steal, steal, total, usage.ru_utime + usage.ru_stime


def other_load(before, after) -> dict:
    """What other processes (and the hypervisor's steal) took of the machine's cores between two
    cpu_times(): shares of all cores' time."""
    tick = os.sysconf("SC_CLK_TCK")
    busy = after[0] - before[0]
    steal = after[1] - before[1]
    total = after[2] - before[2]
    ours = (after[3] - before[3]) * tick
    return {"others": max(0.0, (busy - ours) / total) if total else 0.0,
            "steal": steal / total if total else 0.0}


def wait_for_quiet(limit_s: float, threshold: float = 1.0) -> list:
    """Wait (up to limit_s) until the 1-minute load average is below threshold; returns the
    load averages seen, first and last."""
    seen = [load_average()]
    deadline = time.monotonic() + limit_s
    while seen[-1] >= threshold and time.monotonic() < deadline:
        print(f"load average {seen[-1]:.2f}: waiting for a quieter machine ...", flush=True)
        time.sleep(20)
        seen.append(load_average())
    return [seen[0], seen[-1]]


# ----------------------------------------------------------------------------------------------
# Report


def registers(counts: dict) -> str:
    """'32 packed on ymm, 120 scalar on xmm' from fma_registers' counts."""
    if not counts:
        return "no vfmadd"
    return ", ".join(f"{n} {kind.split()[0]} on {kind.split()[1]}"
                     for kind, n in sorted(counts.items(), key=lambda kv: kv[0]))


def fmt_ms(seconds: float) -> str:
    ms = seconds * 1e3
    return f"{ms:.2f}" if ms < 10 else f"{ms:.1f}"


def fmt_gap(value: float) -> str:
    return f"{value:.1f}x" if value < 100 else f"{value:.0f}x"


def analyse(prepared: dict, timed: dict, rates: dict) -> dict:
    """Per scene: census, per-stage work, limits, measured times and gaps (JSON-ready)."""
    out = {}
    for name, p in prepared.items():
        census = p["census"]
        work = stage_work(census)
        per_stage = stage_times(timed["times"][name], census)
        stats = timed["stats"][name]
        stages = {}
        for stage in STAGES:
            limit = limit_seconds(work[stage], rates)
            med, spread = median_iqr(per_stage[stage])
            stages[stage] = {"work": work[stage]._asdict(), "limit_s": limit,
                             "binding": binding(work[stage], rates), "measured_s": med,
                             "spread_s": spread, "gap": gap(med, limit)}
        total = frame_work(work)
        tile_limit = limit_seconds(total, rates)
        frame_s = statistics.median(s["total"] for s in stats)
        tile_s = statistics.median(s["raster_shade"] for s in stats)
        driver_s = median_iqr(per_stage["tile stage (drivers)"])[0]
        out[name] = {
            "label": SCENES[name][0], "census": census, "features": p["features"].describe(),
            "stages": stages,
            "parts": {key: median_iqr(per_stage[key])[0]
                      for key in ("gather", "combine", "background fill", "texturing in situ",
                                  "texturing alone")},
            "frame": {"work": total._asdict(), "limit_s": tile_limit,
                      "binding": binding(total, rates),
                      "measured_s": frame_s, "gap": gap(frame_s, tile_limit),
                      "tile_stage_s": tile_s, "tile_gap": gap(tile_s, tile_limit),
                      "drivers_s": driver_s,
                      "stage_sum_s": sum(stages[s]["measured_s"] for s in STAGES),
                      "per_triangle_s": {k: statistics.median(s[k] for s in stats)
                                         for k in ("flatten", "vertex", "clip", "setup", "bin")}},
            "pieces_s": {piece: statistics.median(timed["times"][name][piece])
                         for piece in PIECES},
        }
    return out


COUNTING_NOTES = [
    "Counted from the kernels' code for these frames (Phong, one trilinear texture, point "
    "lights with specular, colour only, one sample per pixel). Flops: + - x / and sqrt, log2 "
    "and 2^x one each; comparisons, min / max, floor, int <-> float conversions and integer "
    "index arithmetic are not counted. The kernels compute in float64 (the texels, vertex "
    "attributes and colour are float32 in memory).",
    "Bytes are what the code loads and stores. *Memory* bytes: data a frame touches once (a "
    "triangle's data on first use, each texel it reads at least once, the 25 MB colour frame); "
    "*cache* bytes: re-reads and the per-worker scratch, which stays in L1 / L2 (the span's "
    "z-buffer and ids, 256 KB a worker; the shading rows F, 30 KB). Stores are counted once "
    "(no write-allocate reads), as STREAM counts them.",
    "Limit of a stage = max(memory bytes / memory bandwidth, cache bytes / L1 bandwidth, flops "
    "/ float64 FMA peak), all for the threads the frame uses: each resource alone sets a floor "
    "and they can overlap, so the largest floor is the limit. The frame's limit is that of the "
    "stages' summed work.",
]

METHOD_NOTES = [
    "The renderer fuses the per-pixel stages in one tile kernel. The script captures the "
    "arguments a real frame hands its tile kernel (its bins, geometry, textures, lights) and "
    "runs them through drivers that are the tile kernel's own loop (opaque, one-sample path of "
    "`render_tiles`) calling the project's kernels (`raster_tile`, `gather_row`, "
    "`light_sums_span`, `combine`), stopped after a stage. Per round every piece runs once, "
    "both scenes, the order rotated each round; a stage's time is the median over rounds of "
    "that round's difference, ± half the interquartile range.",
    "**raster**: the raster-only driver: `raster_tile` over every tile of each span, then the "
    "span's sid scanned and its covered pixels reset, as the gather does behind it.",
    "**attribute set-up**: (raster + gather driver) - (raster driver) - LOD - texel fetch - "
    "background fill: what `gather_row` spends besides the texture lookup and the background: "
    "the runs' triangle data, barycentrics, derivatives, UV, normal, position, the scratch "
    "stores, and the calls.",
    "**LOD** and **texel fetch**: the texture lookups alone, over the frame's visible pixels in "
    "the tile kernel's order, with each pixel's UV and derivatives computed from the frame's "
    "raster output by the gather's formulas: a loop doing the gather's lookup (level of "
    "detail + trilinear: `footprint_in_texels`, `footprint_levels` (from pmax's exponent, or "
    "through log2 for a texture with a lod bias or binding lod clamps), `trilinear_blend`), one calling "
    "`trilinear` at the pixel's level of detail (texel fetch), one reading the same inputs "
    "and doing neither (the loop's own cost). Texel fetch = trilinear loop - empty loop; "
    "LOD = lookup loop - trilinear loop.",
    "**lighting**: (+ `light_sums_span` driver) - (raster + gather driver).",
    "**resolve**: (full driver, + `combine`) - (+ lighting driver), plus the background fill: "
    "the gather driver on a frame with nothing rasterised (it fills every pixel with the "
    "background) times the frame's share of background pixels.",
    "A check of the lookups alone against the fused kernel: the gather driver on the same "
    "scene without its texture (no UVs, no derivatives, no lookups); the textured gather's "
    "extra time holds LOD + texel fetch and the UV work of the attribute set-up.",
    "The full driver is the whole tile stage; beside it, the real frames' own tile-stage time "
    "(`frame.stats['raster_shade']`) and frame time, measured in the same rounds. The "
    "per-triangle stages (vertex, clip, setup, bin: `frame.stats`) are outside the six stages "
    "and have no limit here: the frame's gap counts them as time above its limit.",
]


def write_report(results: dict, path_md: pathlib.Path):
    """bench/results/roofline.md from the results dict (also saved as JSON beside it)."""
    meta = results["meta"]
    machine = results["machine"]
    rates = results["rates"]
    t = str(meta["threads"])
    lines = ["# Roofline of a 1080p frame", "",
             f"Command: `{meta['command']}`. Date: {meta['date']}. Machine: {meta['cpu']}, "
             f"{meta['cores']} cores ({meta['caches']}; vector extensions: {meta['vector']}), "
             f"{meta['memory_gib']:.0f} GiB; Python {meta['python']}, Numba {meta['numba']}, "
             f"NumPy {meta['numpy']}. {meta['threads']} threads.", ""]
    lines += [f"Load: 1-minute load average {meta['load_before'][0]:.2f} when the script started"
              + (f", {meta['load_before'][1]:.2f} when it began measuring"
                 if meta["load_before"][1] != meta["load_before"][0] else "")
              + f"; during the frames other processes used {100 * meta['others']['frames']:.0f} % "
              f"of the machine's core time (hypervisor steal {100 * meta['steal']['frames']:.0f} %), "
              f"during the machine limits {100 * meta['others']['machine']:.0f} %. "
              + ("**Disturbed**: others shared the cores, so the times are slower and noisier "
                 "than on a quiet machine." if meta["disturbed"] else
                 "Quiet enough: under 10 % taken by others."), ""]

    lines += ["## This machine's limits (Numba)", "",
              "Best of several runs, measured before and after the frames (the better kept). "
              "Bandwidths count each element once per read and once per write, as STREAM does "
              f"(copy 16 B, triad 24 B per float64), over {STREAM_BYTES >> 20} MB arrays; the "
              f"L1 copy goes back and forth between two {CACHE_COPY_BYTES >> 11} KB arrays per "
              f"thread. Peak: {FMA_CHAIN}-long chains of v = v m + c on {FMA_WIDTH} independent "
              "elements per thread, compiled with `fastmath={'contract'}` so that LLVM emits "
              f"vfmadd (`inspect_asm`, float64: {registers(machine['registers']['fma_f64'])}; "
              f"float32: {registers(machine['registers']['fma_f32'])}; the packed ones are the "
              "vectorised loop, the scalar ones its remainder; "
              f"{'this CPU has no AVX-512, so ymm (256 bits) is the widest' if 'avx512f' not in meta['vector'] else 'AVX-512 present'}"
              "); 2 flops per multiply-add.", "",
              f"| figure | 1 core | {t} threads |", "|---|---|---|"]
    for key, label, unit in (("copy", "memory, STREAM copy", "GB/s"),
                             ("triad", "memory, STREAM triad", "GB/s"),
                             ("cache_copy", "L1 cache, copy", "GB/s"),
                             ("fma_f64", "peak, float64 FMA", "GFLOP/s"),
                             ("fma_f32", "peak, float32 FMA", "GFLOP/s")):
        lines.append(f"| {label} | {machine[key]['1']:.1f} {unit} | {machine[key][t]:.1f} {unit} |")
    lines += ["", f"The limits below use the {t}-thread figures: memory "
              f"{rates['memory'] / 1e9:.1f} GB/s (the better of copy and triad), cache "
              f"{rates['cache'] / 1e9:.0f} GB/s, float64 peak {rates['flops'] / 1e9:.1f} GFLOP/s "
              "(the kernels' arithmetic is float64). The renderer's kernels are compiled "
              "without `contract`, so their multiply-adds are separate instructions, and the "
              "per-pixel code is mostly scalar: it can reach a fraction of this peak at best.", ""]

    lines += ["## Counting", ""] + [f"- {n}" for n in COUNTING_NOTES] + [""]
    lines += ["| stage | per | memory B | cache B | flops | what is counted |",
              "|---|---|---|---|---|---|"]
    for cost in COSTS:
        w = cost.work
        lines.append(f"| {cost.stage} | {cost.per} | {w.memory:g} | {w.cache:g} | {w.flops:g} | "
                     f"{cost.what} |")
    lines += ["", "Census keys: pairs = (sub-triangle, tile) pairs whose rectangle is not empty; "
              "rows = their rectangles' rows; visited = samples inside a triangle, overdraw "
              "included; passes = depth-test passes in the frame's order; covered = visible "
              "pixels; triangles = distinct visible sub-triangles; runs = runs of one "
              "sub-triangle in the gather's 256-pixel chunks; textured = covered pixels with a "
              "texture; levels = mip levels read (1 or 2 per textured pixel); blended = pixels "
              "reading two; texels = distinct texels read; light_pixels = covered x point "
              "lights. Counted on the frame's own data with the project's kernels "
              "(`raster_tile` one triangle at a time for visited and passes, so without "
              "hierarchical z's skips: the frame skipped the pairs given below).", ""]

    lines += ["## Method: the time of each stage", ""] + [f"- {n}" for n in METHOD_NOTES] + [""]

    for name, r in results["scenes"].items():
        c = r["census"]
        f = r["frame"]
        lines += [f"## {r['label']}", "",
                  f"Variant {r['features']}. {c['covered']:,} of {c['pixels']:,} pixels covered "
                  f"({100 * c['covered'] / c['pixels']:.0f} %); {c['binned']:,} pairs binned, "
                  f"{c['pairs']:,} with pixels in their tile, {c['rows']:,} rows, "
                  f"{c['visited']:,} samples visited ({c['visited'] / c['covered']:.2f} per "
                  f"visible pixel), {c['passes']:,} depth-test passes; {c['triangles']:,} "
                  f"sub-triangles visible in {c['runs']:,} runs "
                  f"({c['covered'] / c['runs']:.1f} pixels a run); level of detail median "
                  f"{c['lod_median']:.2f} (10-90 %: {c['lod_p10']:.2f}-{c['lod_p90']:.2f}), "
                  f"{100 * c['blended'] / max(c['textured'], 1):.0f} % of textured pixels read "
                  f"two levels, {c['texels']:,} distinct texels; {c['lights']} point "
                  f"light{'s' if c['lights'] > 1 else ''}; hierarchical z skipped "
                  f"{r['hidden_by_hiz']:,} pairs.", "",
                  "Per shaded pixel: the frame's totals over its covered pixels (resolve's "
                  "memory bytes hold the background's writes too).", "",
                  "| stage | per shaded pixel: memory B | cache B | flops | per frame: memory MB "
                  "| cache MB | MFLOP | limit ms (set by) | measured ms | gap |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for stage in STAGES:
            s = r["stages"][stage]
            w = Work(**s["work"])
            per = w.times(1.0 / c["covered"])
            lines.append(f"| {stage} | {per.memory:.1f} | {per.cache:.0f} | {per.flops:.0f} | "
                         f"{w.memory / 1e6:.2f} | {w.cache / 1e6:.1f} | {w.flops / 1e6:.1f} | "
                         f"{fmt_ms(s['limit_s'])} ({s['binding']}) | {fmt_ms(s['measured_s'])} "
                         f"± {fmt_ms(s['spread_s'])} | {fmt_gap(s['gap'])} |")
        w = Work(**f["work"])
        per = w.times(1.0 / c["covered"])
        lines.append(f"| **six stages** | {per.memory:.1f} | {per.cache:.0f} | {per.flops:.0f} | "
                     f"{w.memory / 1e6:.2f} | {w.cache / 1e6:.1f} | {w.flops / 1e6:.1f} | "
                     f"{fmt_ms(f['limit_s'])} ({f['binding']}) | {fmt_ms(f['stage_sum_s'])} | "
                     f"{fmt_gap(gap(f['stage_sum_s'], f['limit_s']))} |")
        lines.append(f"| **tile stage** (frame.stats) | | | | | | | {fmt_ms(f['limit_s'])} | "
                     f"{fmt_ms(f['tile_stage_s'])} | {fmt_gap(f['tile_gap'])} |")
        lines.append(f"| **whole frame** (rd.render) | | | | | | | {fmt_ms(f['limit_s'])} | "
                     f"{fmt_ms(f['measured_s'])} | {fmt_gap(f['gap'])} |")
        tri = f["per_triangle_s"]
        parts = r["parts"]
        pieces = r["pieces_s"]
        lines += ["", f"Checks: the full driver took {fmt_ms(f['drivers_s'])} ms, the real "
                  f"frames' tile stage {fmt_ms(f['tile_stage_s'])} ms. The gather "
                  f"{fmt_ms(parts['gather'])} ms (of which background fill "
                  f"{fmt_ms(parts['background fill'])} ms), combine {fmt_ms(parts['combine'])} "
                  f"ms. Texture loops alone: empty {fmt_ms(pieces['null'])} ms, trilinear "
                  f"{fmt_ms(pieces['fetch'])} ms, the gather's lookup {fmt_ms(pieces['sample'])} ms. "
                  "In the gather, the same scene without its texture (no UVs, derivatives or "
                  f"lookups) gathers {fmt_ms(parts['texturing in situ'])} ms faster, where LOD "
                  f"+ texel fetch alone take {fmt_ms(parts['texturing alone'])} ms. "
                  "Per-triangle stages of the real frames (not in the six): "
                  + ", ".join(f"{k} {fmt_ms(v)} ms" for k, v in tri.items()) + ".", ""]
    lines += ["## Reading the gaps", ""] + results["reading"] + [""]
    path_md.parent.mkdir(parents=True, exist_ok=True)
    path_md.write_text("\n".join(lines) + "\n")


def reading(results: dict) -> list:
    """Sentences on where the frame time goes, every figure from results."""
    threads = results["meta"]["threads"]
    peak = results["rates"]["flops"]
    out = []
    for name, r in results["scenes"].items():
        stages = r["stages"]
        c = r["census"]
        total = sum(stages[s]["measured_s"] for s in STAGES)
        by_time = sorted(STAGES, key=lambda s: -stages[s]["measured_s"])
        top = ", ".join(f"{s} {fmt_ms(stages[s]['measured_s'])} ms "
                        f"({100 * stages[s]['measured_s'] / total:.0f} %, gap "
                        f"{fmt_gap(stages[s]['gap'])})" for s in by_time[:3])
        by_gap = sorted(STAGES, key=lambda s: -stages[s]["gap"])

        def ns(stage, per):  # a thread's time per item, ns
            return stages[stage]["measured_s"] * threads / max(c[per], 1) * 1e9

        flops = sum(stages[s]["work"]["flops"] for s in STAGES)
        out.append(
            f"- {r['label']}: the six stages take {fmt_ms(total)} ms; the most: {top}. Largest "
            f"gap {by_gap[0]} ({fmt_gap(stages[by_gap[0]]['gap'])}), smallest {by_gap[-1]} "
            f"({fmt_gap(stages[by_gap[-1]]['gap'])}). Together they run at "
            f"{flops / total / 1e9:.1f} GFLOP/s, {100 * flops / total / peak:.1f} % of the "
            f"float64 peak. A thread's time per item: raster {ns('raster', 'rows'):.0f} ns per "
            f"row of a triangle in a tile ({ns('raster', 'visited'):.1f} ns per visited "
            f"sample), attribute set-up {ns('attribute set-up', 'covered'):.0f} ns per shaded "
            f"pixel, LOD {ns('LOD', 'textured'):.0f} ns per textured pixel, texel fetch "
            f"{ns('texel fetch', 'levels'):.0f} ns per mip level read, lighting "
            f"{ns('lighting', 'light_pixels'):.0f} ns per pixel and light, resolve "
            f"{ns('resolve', 'pixels'):.1f} ns per frame pixel.")
    return out


def readme_block(results: dict) -> str:
    """The README's subsection body (between the markers), every figure from results."""
    meta = results["meta"]
    rates = results["rates"]
    scenes = results["scenes"]
    names = list(scenes)
    header = "| stage | " + " | ".join(f"{scenes[n]['label']}: measured / limit | gap"
                                        for n in names) + " |"
    lines = [README_START, "",
             f"`python bench/roofline.py` ([`bench/results/roofline.md`](bench/results/roofline.md)) "
             f"sets each per-pixel stage of a 1080p frame ({meta['threads']} threads, Phong, "
             "trilinear, colour only) against this machine's limits, measured in Numba: memory "
             f"{rates['memory'] / 1e9:.1f} GB/s (STREAM), L1 {rates['cache'] / 1e9:.0f} GB/s, "
             f"float64 FMA peak {rates['flops'] / 1e9:.0f} GFLOP/s. A stage's limit is the time "
             "its bytes and flops, counted from the kernels' code, need at those rates; the gap "
             "is its measured time over that limit (stages timed by running the frame's own "
             "data through the tile kernel's loop stopped after each stage; the .md gives the "
             f"counts and the method; {meta['date']}"
             + (", a disturbed run" if meta["disturbed"] else "") + "):", "",
             header, "|---|" + "---|" * (2 * len(names))]
    for stage in STAGES:
        cells = [f"{fmt_ms(scenes[n]['stages'][stage]['measured_s'])} / "
                 f"{fmt_ms(scenes[n]['stages'][stage]['limit_s'])} ms" for n in names]
        gaps = [fmt_gap(scenes[n]["stages"][stage]["gap"]) for n in names]
        lines.append(f"| {stage} | " + " | ".join(f"{c} | {g}" for c, g in zip(cells, gaps)) + " |")
    cells = [f"{fmt_ms(scenes[n]['frame']['measured_s'])} / {fmt_ms(scenes[n]['frame']['limit_s'])} ms"
             for n in names]
    gaps = [f"**{fmt_gap(scenes[n]['frame']['gap'])}**" for n in names]
    lines.append("| whole frame | " + " | ".join(f"{c} | {g}" for c, g in zip(cells, gaps)) + " |")
    lines += ["", README_END]
    return "\n".join(lines)


def update_readme(results: dict, path: pathlib.Path = README) -> bool:
    """Replace the README's roofline block (between README_START and README_END) with
    readme_block(results); False (README left as it is) when the markers are missing."""
    text = path.read_text()
    start = text.find(README_START)
    end = text.find(README_END)
    if start < 0 or end < start:
        return False
    path.write_text(text[:start] + readme_block(results) + text[end + len(README_END):])
    return True


# ----------------------------------------------------------------------------------------------


def prepare(threads: int) -> dict:
    """Per scene: the scene, its captured tile arguments, census and texture-loop inputs."""
    prepared = {}
    for name, (label, factory) in SCENES.items():
        scene, camera = factory()
        rd.render(scene, camera, WIDTH, HEIGHT, threads=threads, **RENDER)  # compile, pyramid
        features, args = capture_frame(scene, camera, threads)
        buffers = driver_buffers(threads, args[2], args[3].rel_pos.dtype)
        census, seen, inputs = frame_census(features, args, buffers, threads)
        print(f"{label}: {census['covered']:,} pixels covered, {census['visited']:,} samples "
              f"visited, {census['runs']:,} runs, {census['blended']:,} pixels on two levels",
              flush=True)
        plain = untextured(scene)
        rd.render(plain, camera, WIDTH, HEIGHT, threads=threads, **RENDER)
        plain_features, plain_args = capture_frame(plain, camera, threads)
        prepared[name] = {"scene": scene, "camera": camera, "features": features, "args": args,
                          "buffers": buffers, "plain_features": plain_features,
                          "plain_args": plain_args,
                          "census": census, "inputs": inputs, "out": np.zeros(inputs.shape[1])}
    return prepared


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=15, help="timed rounds (default 15)")
    parser.add_argument("--threads", type=int, default=THREADS)
    parser.add_argument("--wait", type=float, default=600.0,
                        help="seconds to wait at most for a load average below 1 (default 600)")
    parser.add_argument("--readme-only", action="store_true",
                        help="only rewrite the README block from bench/results/roofline.json")
    parser.add_argument("--no-readme", action="store_true", help="leave README.md as it is")
    args = parser.parse_args(argv)
    json_path = RESULTS / "roofline.json"
    if args.readme_only:
        results = json.loads(json_path.read_text())
        print(readme_block(results))
        print("README updated" if update_readme(results) else "README markers not found")
        return 0

    command = "python bench/roofline.py" + (f" --frames {args.frames}" if args.frames != 15 else "") \
        + (f" --threads {args.threads}" if args.threads != THREADS else "")
    loads = wait_for_quiet(args.wait)
    began = cpu_times()
    machine_runs = [measure_machine(args.threads)]
    after_machine = cpu_times()
    print("machine:", {k: v for k, v in machine_runs[0].items()}, flush=True)
    prepared = prepare(args.threads)
    before_frames = cpu_times()
    timed = time_rounds(prepared, args.frames, args.threads)
    after_frames = cpu_times()
    machine_runs.append(measure_machine(args.threads))
    machine = best_machine(machine_runs)
    rates = limits_of(machine, args.threads)
    scenes = analyse(prepared, timed, rates)
    for name in scenes:
        scenes[name]["hidden_by_hiz"] = int(statistics.median(
            s["hidden_by_hiz"] for s in timed["stats"][name]))
    flags = cpu_flags()
    others = {"machine": other_load(began, after_machine)["others"],
              "frames": other_load(before_frames, after_frames)["others"]}
    steal = {"frames": other_load(before_frames, after_frames)["steal"]}
    meta = {
        "command": command, "date": datetime.date.today().isoformat(), "cpu": cpu_model(),
        "cores": os.cpu_count(), "caches": caches(),
        "vector": ", ".join(f for f in ("avx", "avx2", "fma", "avx512f") if f in flags) or "none",
        "memory_gib": os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2 ** 30,
        "python": platform.python_version(), "numba": numba.__version__,
        "numpy": np.__version__, "threads": args.threads, "frames": args.frames,
        "load_before": loads, "load_after": load_average(), "others": others, "steal": steal,
        "disturbed": max(others.values()) > 0.10,
    }
    results = {"meta": meta, "machine": machine, "machine_runs": machine_runs, "rates": rates,
               "scenes": scenes}
    results["reading"] = reading(results)
    RESULTS.mkdir(exist_ok=True)
    json_path.write_text(json.dumps(results, indent=1, default=float) + "\n")
    write_report(results, RESULTS / "roofline.md")
    print((RESULTS / "roofline.md").read_text())
    if not args.no_readme:
        print("README updated" if update_readme(results) else "README markers not found")
    return 0


if __name__ == "__main__":
    sys.exit(main())
