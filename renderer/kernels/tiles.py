"""Raster and shade stage, parallel over screen tiles: the tile kernel.

Each worker owns a tile-sized z-buffer and visibility buffer and walks its tiles: first it
rasterises every sub-triangle binned to the tile (renderer/kernels/raster.py: coverage with the
edge functions, then the depth test on 1/w), then it shades each visible pixel once (deferred),
and writes the tile into the frame. Workers write disjoint tiles, so no two threads write one
location.

Shading runs row by row over a span in three passes: a scalar pass interpolates each visible
pixel's attributes (and samples its textures) into per-worker structure-of-arrays scratch
(renderer/kernels/gather.py), a branch-free pass evaluates the lights over the whole row
(vectorised by LLVM; Phong only), and a last pass combines ka Ia + kd D + ks S into the frame.

`make_render_tiles` builds the kernel for one feature signature (renderer/kernels/variants.py
picks and memoises it): every feature is a compile-time constant, so a frame compiles and runs
only the code of the features it uses.
"""
import functools
from collections import OrderedDict

import numpy as np

from .gather import gather_callees
from .jit import KernelArgument, borrowed, entry_signature, kernel
from .layout import AOV_ALPHA, AOV_DEPTH, AOV_ID, AOV_NORMAL, ENV_NONE, M_KA, M_KS, SHADE_PHONG
from .msaa import combine as msaa_combine
from .blend import blend_over, blend_over_samples, start_samples, triangle_samples
from .msaa import make_partial_background, sort_passes
from .raster import make_raster_tile
from .shade import (F_AO, F_DB, F_DEPTH, F_DG, F_DR, F_EB, F_EG, F_ER, F_KB, F_KG, F_KR, F_NX,
                    F_NY, F_NZ, F_SB, F_SG, F_SPEC, F_SR, N_FIELDS, light_sums_span)
from .work_queue import next_unit

SPAN_TILES = 8  # tiles per work unit, along x
# Pixels shaded per batch, one gather_row call each. Its scratch rows (60 KB) outgrow the L1
# cache, yet frames ran 3-9 % faster than with 128 (fewer calls, each with its bundles to
# unpack); 512 was slower again. 1080p, 2 threads: textured and untextured spheres, Spot.
SHADE_CHUNK = 256


@functools.lru_cache(maxsize=None)
def _make_combine(additive: bool, occlusion: bool):
    """combine compiled with or without the additive term (the environment's reflection,
    emission, unlit colour: the F_ER..F_EB rows) and the ambient occlusion factor (F_AO)."""
    ADDITIVE = additive
    OCCLUSION = occlusion

    @kernel
    def combine(n, y, F, xs, mats, table, ambient, color):
        """color = ka Ia + kd D + ks S (+ the environment's reflection) of the n gathered
        pixels of row y (table: the (q, MATERIAL_FIELDS) material table)."""
        for i in range(n):
            x = xs[i]
            mat = mats[i]
            ao = F[F_AO, i] if OCCLUSION else 1.0
            r = (table[mat, M_KA] * ambient[0] * ao + F[F_KR, i] * F[F_DR, i]
                 + table[mat, M_KS] * F[F_SR, i])
            g = (table[mat, M_KA + 1] * ambient[1] * ao + F[F_KG, i] * F[F_DG, i]
                 + table[mat, M_KS + 1] * F[F_SG, i])
            b = (table[mat, M_KA + 2] * ambient[2] * ao + F[F_KB, i] * F[F_DB, i]
                 + table[mat, M_KS + 2] * F[F_SB, i])
            if ADDITIVE:  # the additive rows on top
                r += F[F_ER, i]
                g += F[F_EG, i]
                b += F[F_EB, i]
            color[y, x, 0] = r
            color[y, x, 1] = g
            color[y, x, 2] = b

    return combine


def shading_callees(features, tile_args):
    """[(kernel, label, argument types)] of the tile kernel's calls that light and combine the gathered
    pixels, for `features` and the tile kernel's arguments after (worker, counter): kernels
    the driver compiles itself while a compile-ahead child compiles the tile kernel
    (renderer/compile_ahead.py), so that the child finds them in the cache when it reaches
    them. The types are those render_tiles passes (tests/test_compile_ahead.py checks them)."""
    from numba import typeof
    from numba.core import types

    _, _, _, _, materials, _, _, lights, target, _ = tile_args[:10]
    count = types.int64  # gather_row's count and the row index
    F = typeof(np.empty((N_FIELDS, SHADE_CHUNK)))
    chunk = typeof(np.empty(SHADE_CHUNK, np.int64))
    calls = []
    if features.shading == SHADE_PHONG:
        calls.append((light_sums_span, "light sums", (count, F, typeof(lights.vec), typeof(lights.rgb),
                                        typeof(lights.kind), typeof(lights.eye), chunk,
                                        types.boolean)))
    if not features.msaa:
        calls.append((_make_combine(features.additive, features.occlusion), "combine",
                      (count, count, F, chunk, chunk, typeof(materials.table),
                       typeof(lights.ambient), typeof(target.color))))
    return calls


MAX_STAGES = 256  # tile_stages' table: (features, argument fingerprint) entries
_stages: OrderedDict = OrderedDict()


def tile_stages(features, tile_args, fingerprint=None):
    """The kernels render_tiles calls by address (jit.KernelArgument) for `features` and the
    tile kernel's arguments after (worker, counter) up to `scratch`: (raster, blend raster,
    gather), and the light sums in Phong shading. Not compiled yet (KernelArgument.ready). The same
    tuple for the same features and `fingerprint` (of the arguments' types, when given):
    computing the types costs a frame tens of microseconds."""
    key = None if fingerprint is None else (features, fingerprint)
    hit = _stages.get(key) if key is not None else None
    if hit is not None:
        _stages.move_to_end(key)
        return hit
    from numba.core import types

    (raster, _, sig), *blended = raster_callees(features, tile_args)
    stages = (KernelArgument(raster, sig, types.int64),)
    stages += (KernelArgument(blended[0][0], sig, types.int64) if blended else stages[0],)
    (gather, _, sig), = gather_callees(features, tile_args)
    stages += (KernelArgument(gather, sig, types.int64),)
    stages += tuple(KernelArgument(kernel, sig) for kernel, label, sig in
                    shading_callees(features, tile_args) if label == "light sums")
    if key is not None:
        _stages[key] = stages
        if len(_stages) > MAX_STAGES:
            _stages.popitem(last=False)
    return stages


def clear_stages() -> None:
    """Forget tile_stages' table."""
    _stages.clear()


def tile_entry(tile_args):
    """(run_render_tiles, label, argument types): the entry through which Python runs a tile
    kernel called with `tile_args` after (worker, counter), for a compile-ahead driver to
    compile meanwhile (renderer/compile_ahead.py)."""
    from numba import typeof

    sig = (typeof(0), typeof(np.zeros(1, np.int64))) + tuple(typeof(a) for a in tile_args)
    return run_render_tiles, "raster and shade (entry)", entry_signature(sig)


def raster_kernels(features):
    """(raster_tile, blend_raster) of render_tiles for `features`: the raster of the opaque
    triangles, and that of the blended ones (the same kernel unless the painter's order draws
    blended triangles, which are depth-tested against the opaque surfaces all the same)."""
    mask = features.alpha_mask
    mask_filters = features.filters if mask else 0
    mask_colors = features.vertex_colors if mask else False
    raster_tile = make_raster_tile(features.depth_test, features.hierarchical_z, mask,
                                   mask_filters, mask_colors)
    if features.depth_test or not features.alpha_blend:
        return raster_tile, raster_tile
    return raster_tile, make_raster_tile(True, False, mask, mask_filters, mask_colors)


def raster_callees(features, tile_args):
    """[(kernel, label, argument types)] of render_tiles' raster kernels for `features` and the
    tile kernel's arguments after (worker, counter): what a driver compiles itself while a
    compile-ahead child compiles the gather and the tile kernel (renderer/compile_ahead.py).
    The types are those render_tiles passes (tests/test_compile_ahead.py checks them)."""
    from numba import from_dtype, typeof
    from numba.core import types

    _, bins, grid, geometry, materials, textures, _, _, _, scratch = tile_args[:10]
    count = types.int64  # corners, strides, the span's sample plane
    index = from_dtype(bins.tile_start.dtype)  # the bin's range
    sig = ((count,) * 6 + (typeof(bins), index, index, typeof(scratch.zbuf[0]),
                           typeof(scratch.sid[0]), count, typeof(grid.sample_offsets),
                           typeof(scratch.hiz_far[0]), typeof(scratch.hiz_spanned[0]),
                           types.float64, typeof(geometry), typeof(materials), typeof(textures)))
    opaque, blended = raster_kernels(features)
    calls = [(opaque, "raster", sig)]
    if blended is not opaque:
        calls.append((blended, "raster (blended)", sig))
    return calls


@kernel(nogil=True)
def run_render_tiles(render_tiles, worker, work_counter, specular, bins, grid, geometry,
                     materials, textures, environment, lights, target, scratch, stages):
    """render_tiles(worker, ..., stages): how Python runs every variant of the tile kernel.
    `render_tiles` arrives by address (jit.KernelArgument), so this kernel is
    compiled once per argument types, not once per variant, and the variants need no Python
    wrapper of their own (jit.kernel's `entry` says why)."""
    render_tiles(worker, work_counter, specular, bins, grid, geometry, materials, textures,
                 environment, lights, target, scratch, stages)


def tile_constants(features):
    """What of `features` (a variants.Features) render_tiles' own code depends on, as a tuple:
    (msaa, Phong shading, alpha blending, additive terms, AOV bits, Toksvig, occlusion, the
    environment's format where MSAA draws partly covered pixels' background, else -1).

    The rest reaches it through the kernels it calls by address (tile_stages): the raster
    (visibility, alpha masks) and the gather (shading frequency, textures, maps, colours,
    the environment). Variants that differ there alone are one tile kernel."""
    background = (features.environment_format
                  if features.msaa and features.environment != ENV_NONE else -1)
    return (features.msaa, features.shading == SHADE_PHONG, features.alpha_blend,
            features.additive, features.aovs, features.toksvig, features.occlusion, background)


def make_render_tiles(features):
    """render_tiles compiled for `features` (a variants.Features): for tile_constants(features),
    which is all of them it reads."""
    MSAA, PHONG, BLEND, ADDITIVE, AOVS, TOKSVIG, OCCLUSION, background = tile_constants(features)
    ALPHA = bool(AOVS & AOV_ALPHA)
    AOV_D = bool(AOVS & AOV_DEPTH)
    AOV_N = bool(AOVS & AOV_NORMAL)
    AOV_I = bool(AOVS & AOV_ID)
    combine = _make_combine(ADDITIVE, OCCLUSION)
    partial_background = make_partial_background(background)

    @kernel(nogil=True, entry=run_render_tiles)
    def render_tiles(worker, work_counter, specular, bins, grid, geometry, materials, textures,
                     environment, lights, target, scratch, stages):
        """Rasterise, shade and write the tiles of the frame that worker `worker` takes.

        The driver runs grid.n_workers of these side by side, in threads (the kernel releases
        the GIL), with one shared work_counter ((1,) int64, zero at the start). Each takes
        the next span of SPAN_TILES tiles along a row of tiles from the counter until none is
        left, so a worker slowed by the machine takes fewer spans; which worker renders a span
        does not change its pixels. Workers write disjoint spans of the frame. (Numba's prange
        around this body compiled three times slower: its parallel lowering optimised the
        whole shading code a second time.) Writing the frame in row segments several tiles
        long streams through memory, where tile-by-tile writes (64 short rows per tile) ran
        about four times slower.

        The bundles (renderer/kernels/layout.py): bins from setup and binning, grid the frame's
        size, tiles and samples, geometry, materials, textures, environment and lights from
        flatten, target the output buffers (only the AOVs of the variant are written) and the
        per-worker count of triangles hierarchical z skipped (target.hidden), scratch the
        workers' buffers (layout.WorkerScratch, row `worker` this worker's: its span's z-buffer
        and visibility buffer arrive cleared, and the gather pass clears each pixel behind it).
        specular: whether some material has ks > 0 (otherwise the lights' specular half is
        skipped). stages: the kernels it calls by address (tile_stages): the raster of the
        opaque triangles, that of the blended ones (Blended triangles are depth-tested against
        the opaque surfaces, under the painter's order too, against the depth it left: the
        last surface drawn at each sample), the gather, and the light sums in Phong shading.

        MSAA (grid.sample_offsets has S > 1 rows): each pixel shades each triangle covering any
        of its samples once, at the centroid of the samples it covers, weighted by their share;
        its AOVs are those of the triangle covering most samples, background only where no
        sample is covered. Coverage (target.alpha, when the variant has the alpha AOV): the
        share of the pixel's samples some triangle covers, 0 or 1 without MSAA.
        """
        raster_tile = stages[0]
        blend_raster = stages[1]
        gather_row = stages[2]
        if PHONG:
            light_sums = stages[3]
        # Views without reference counts (jit.borrowed): the shared arrays' counts are atomic
        # adds that the workers would contend for, per pixel in the texture sampler.
        bins = borrowed(bins); grid = borrowed(grid); geometry = borrowed(geometry)
        materials = borrowed(materials); textures = borrowed(textures)
        environment = borrowed(environment); lights = borrowed(lights); target = borrowed(target)
        width = grid.width; height = grid.height; tile_size = grid.tile_size
        tiles_x = grid.tiles_x; sample_offsets = grid.sample_offsets
        tile_start = bins.tile_start
        color = target.color; hidden = target.hidden
        if ALPHA:
            alpha = target.alpha
        if AOV_D:
            depth = target.depth
        if AOV_N:
            normal_out = target.normal
        if AOV_I:
            triangle_id = target.triangle_id
        table = materials.table
        tiles_y = (height + tile_size - 1) // tile_size
        spans_x = (tiles_x + SPAN_TILES - 1) // SPAN_TILES
        n_units = tiles_y * spans_x
        stride = SPAN_TILES * tile_size
        n_samples = sample_offsets.shape[0]
        plane = stride * tile_size  # one sample's span buffer
        footprint = grid.footprint
        zbuf = scratch.zbuf[worker]; sid = scratch.sid[worker]; F = scratch.F[worker]
        xs = scratch.xs[worker]; mats = scratch.mats[worker]; tris = scratch.tris[worker]
        scratch_i = scratch.scratch_i[worker]; pass_sid = scratch.pass_sid[worker]
        pass_w = scratch.pass_w[worker]; pass_dx = scratch.pass_dx[worker]
        pass_dy = scratch.pass_dy[worker]; bg_w = scratch.bg_w[worker]
        pass_zbuf = scratch.pass_zbuf[worker]; found = scratch.found[worker]
        hiz_far = scratch.hiz_far[worker]; hiz_spanned = scratch.hiz_spanned[worker]
        opaque_z = scratch.opaque_z[worker]; sample_color = scratch.sample_color[worker]
        sample_alpha = scratch.sample_alpha[worker]; bits = scratch.bits[worker]
        if BLEND:
            blend_start = bins.blend_start; bbox = bins.bbox; binned = bins.bins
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
            blended = False  # whether some tile of the span has blended triangles
            for tx in range(tx_first, tx_last):
                tile = ty * tiles_x + tx
                x0 = tx * tile_size
                end = tile_start[tile + 1]
                if BLEND:
                    end = blend_start[tile]
                    blended = blended or end < tile_start[tile + 1]
                hidden[worker] += raster_tile(
                    x0, y0, min(x0 + tile_size, width), y1, ox, stride, bins,
                    tile_start[tile], end, zbuf, sid, plane,
                    sample_offsets, hiz_far, hiz_spanned, footprint, geometry, materials,
                    textures)
            if BLEND and blended:  # the opaque depth, which the shading below clears
                opaque_z[:] = zbuf
            for y in range(y0, y1):
                for xc in range(ox, ox1, SHADE_CHUNK):
                    xe = min(xc + SHADE_CHUNK, ox1)
                    row_base = (y - y0) * stride - ox
                    n_pass = 1
                    if MSAA:
                        n_pass = sort_passes(xc, xe, zbuf, sid, row_base, plane, sample_offsets,
                                             pass_sid, pass_w, pass_dx, pass_dy, bg_w, found)
                        partial_background(y, xc, xe, pass_sid, bg_w, grid, environment,
                                           lights.background, color)
                        if ALPHA:
                            for x in range(xc, xe):
                                alpha[y, x] = 1.0 - bg_w[x - xc]
                    elif ALPHA:  # before the gather, which clears the span as it reads it
                        for x in range(xc, xe):
                            alpha[y, x] = 1.0 if sid[row_base + x] >= 0 else 0.0
                    # The AOVs of the chunk: the background's first, then (below) those of the
                    # triangle each covered pixel shows, which the first pass gathers.
                    if AOV_D:
                        for x in range(xc, xe):
                            depth[y, x] = 0.0
                    if AOV_N:
                        for x in range(xc, xe):
                            normal_out[y, x, 0] = 0.0
                            normal_out[y, x, 1] = 0.0
                            normal_out[y, x, 2] = 0.0
                    if AOV_I:
                        for x in range(xc, xe):
                            triangle_id[y, x] = -1
                    for p in range(n_pass):
                        first = p == 0  # writes the empty pixels and the AOVs
                        # One call site, whose arguments differ by pass under MSAA.
                        row_zbuf = zbuf; row_sid = sid; base = row_base; q = 0
                        if MSAA:
                            row_zbuf = pass_zbuf; row_sid = pass_sid[p]; base = -xc; q = p
                        n = gather_row(y, xc, xe, row_zbuf, row_sid, base, first, pass_dx[q],
                                       pass_dy[q], bins, grid, geometry, materials, textures,
                                       environment, lights, target, F, xs, mats, tris)
                        if first:
                            for i in range(n):
                                x = xs[i]
                                if AOV_D:
                                    depth[y, x] = F[F_DEPTH, i]
                                if AOV_N:
                                    normal_out[y, x, 0] = F[F_NX, i]
                                    normal_out[y, x, 1] = F[F_NY, i]
                                    normal_out[y, x, 2] = F[F_NZ, i]
                                if AOV_I:
                                    triangle_id[y, x] = tris[i]
                        if PHONG:
                            light_sums(n, F, lights.vec, lights.rgb, lights.kind, lights.eye,
                                       scratch_i, specular)
                            if TOKSVIG:  # the filtered normal maps' highlight scale (gather)
                                for i in range(n):
                                    s = F[F_SPEC, i]
                                    F[F_SR, i] *= s; F[F_SG, i] *= s; F[F_SB, i] *= s
                        if MSAA:
                            msaa_combine(n, y, xc, first, F, xs, mats, table, lights.ambient,
                                         ADDITIVE, OCCLUSION, pass_w[p], bg_w, color)
                        else:
                            combine(n, y, F, xs, mats, table, lights.ambient, color)
            if not (BLEND and blended):
                continue
            # Blended triangles, tile by tile, back to front (binning sorted them): each is
            # rasterised alone against the opaque depth, shaded and composited over the frame.
            if MSAA:
                start_samples(y0, y1, ox, ox1, stride, plane, n_samples, color, target.alpha,
                              ALPHA, sample_color, sample_alpha)
            for tx in range(tx_first, tx_last):
                tile = ty * tiles_x + tx
                tx0 = tx * tile_size
                tx1 = min(tx0 + tile_size, width)
                for q in range(blend_start[tile], tile_start[tile + 1]):
                    sb = binned[q]
                    bx0 = max(bbox[sb, 0], tx0); bx1 = min(bbox[sb, 1] + 1, tx1)
                    by0 = max(bbox[sb, 2], y0); by1 = min(bbox[sb, 3] + 1, y1)
                    if bx0 >= bx1 or by0 >= by1:
                        continue
                    for k in range(n_samples):  # the opaque depth over its rectangle
                        for y in range(by0, by1):
                            at = k * plane + (y - y0) * stride - ox
                            for x in range(bx0, bx1):
                                zbuf[at + x] = opaque_z[at + x]
                    blend_raster(tx0, y0, tx1, y1, ox, stride, bins, q, q + 1, zbuf, sid, plane,
                                 sample_offsets, hiz_far, hiz_spanned, footprint, geometry,
                                 materials, textures)
                    for y in range(by0, by1):
                        row_base = (y - y0) * stride - ox
                        for xc in range(bx0, bx1, SHADE_CHUNK):
                            xe = min(xc + SHADE_CHUNK, bx1)
                            row_zbuf = zbuf; row_sid = sid; base = row_base
                            if MSAA:  # the samples it covers, shaded once at their centroid
                                triangle_samples(xc, xe, zbuf, sid, row_base, plane,
                                                 sample_offsets, pass_sid[0], pass_dx[0],
                                                 pass_dy[0], bits)
                                row_zbuf = pass_zbuf; row_sid = pass_sid[0]; base = -xc
                            n = gather_row(y, xc, xe, row_zbuf, row_sid, base, False, pass_dx[0],
                                           pass_dy[0], bins, grid, geometry, materials, textures,
                                           environment, lights, target, F, xs, mats, tris)
                            if PHONG:
                                light_sums(n, F, lights.vec, lights.rgb, lights.kind,
                                           lights.eye, scratch_i, specular)
                                if TOKSVIG:
                                    for i in range(n):
                                        f = F[F_SPEC, i]
                                        F[F_SR, i] *= f; F[F_SG, i] *= f; F[F_SB, i] *= f
                            if MSAA:
                                blend_over_samples(n, y, xc, row_base, plane, n_samples, F, xs,
                                                   mats, table, lights.ambient, ADDITIVE,
                                                   OCCLUSION, bits, sample_color, sample_alpha,
                                                   color, target.alpha, ALPHA)
                            else:
                                blend_over(n, y, F, xs, mats, table, lights.ambient, ADDITIVE,
                                           OCCLUSION, color, target.alpha, ALPHA)
                    for k in range(n_samples):  # left cleared for the next unit
                        for y in range(by0, by1):
                            at = k * plane + (y - y0) * stride - ox
                            for x in range(bx0, bx1):
                                zbuf[at + x] = 0.0

    return render_tiles
