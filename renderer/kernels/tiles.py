"""Raster and shade stage, parallel over screen tiles.

Each worker owns a tile-sized z-buffer and visibility buffer and walks its tiles: first it
rasterises every sub-triangle binned to the tile (coverage with the edge functions, then the
depth test on 1/w, which is exact to interpolate linearly in screen space and keeps float
precision at every distance), then it shades each visible pixel once (deferred), and writes
the tile into the frame. Workers write disjoint tiles, so no two threads write one location.

Shading runs row by row over a span in three passes: a scalar pass interpolates each visible
pixel's attributes (and samples its texture) into per-worker structure-of-arrays scratch, a
branch-free pass evaluates the lights over the whole row (vectorised by LLVM), and a last pass
combines ka Ia + kd D + ks S into the frame.

The depth buffer holds 1/w = 1/(-z_eye): larger is nearer, 0 is "nothing drawn".
"""
import math

import numba as nb
import numpy as np

from .setup import HALF, SUBPIXEL, edge
from .environment_sample import ENV_FILTER_TRILINEAR, sample_environment
from .shade import (F_DB, F_DG, F_DR, F_EB, F_EG, F_ER, F_KB, F_KG, F_KR, F_NX, F_NY, F_NZ,
                    F_PX, F_PY, F_PZ, F_SB, F_SG, F_SHIN, F_SR, N_FIELDS, light_sums_span)
from .surface_detail import MAP_BUMP, MAP_NORMAL, perturb_normal
from .texture_sample import FIRST_MIP_FILTER, TI_FILTER, sample_texture
from .work_queue import next_unit

SHADE_FLAT = 0
SHADE_GOURAUD = 1
SHADE_PHONG = 2
SPAN_TILES = 8  # tiles per work unit, along x
AOV_DEPTH = 1  # bits of render_tiles' `aovs`: the extra buffers written beside colour
AOV_NORMAL = 2
AOV_ID = 4
SHADE_CHUNK = 128
HIZ_REFRESH = 2  # tiles' worth of drawn pixels between refreshes of a tile's hi-z bound  # pixels shaded per batch: the scratch rows then stay in the L1 cache


@nb.njit(cache=True, error_model="numpy", inline="always")
def _edge_span(a, c, xf, lo, hi):
    """Narrow the pixel range [lo, hi] of a row to where a*x + c >= 0 (int64 a, c: an edge
    function along the row, x the pixel column). xf is a float estimate of the crossing -c/a;
    exact integer tests correct it, so the span is exactly the set the edge function accepts."""
    if a == 0:
        return (lo, hi) if c >= 0 else (hi + 1, hi)
    if a > 0:  # x >= -c / a
        if xf <= lo - 1:
            x = lo
        elif xf > hi + 1:
            return hi + 1, hi
        else:
            x = np.int64(math.ceil(xf))
        while x > lo and a * (x - 1) + c >= 0:
            x -= 1
        while x <= hi and a * x + c < 0:
            x += 1
        return x, hi
    if xf >= hi + 1:  # a < 0: x <= -c / a
        x = hi
    elif xf < lo - 1:
        return hi + 1, hi
    else:
        x = np.int64(math.floor(xf))
    while x < hi and a * (x + 1) + c >= 0:
        x += 1
    while x >= lo and a * x + c < 0:
        x -= 1
    return lo, x


@nb.njit(cache=True, error_model="numpy", inline="always")
def _crossing(A, B, C):
    """The column where the edge function of a row crosses zero, as f0 + fy * y (float64):
    E = A * (SUBPIXEL x + HALF) + B * (SUBPIXEL y + HALF) + C = 0. Zeros when A = 0 (unused)."""
    if A == 0:
        return 0.0, 0.0
    inv = -1.0 / np.float64(A * SUBPIXEL)
    return np.float64(A * HALF + B * HALF + C) * inv, np.float64(B * SUBPIXEL) * inv


@nb.njit(cache=True, error_model="numpy", inline="always")
def _raster_tile(tx0, ty0, tx1, ty1, ox, stride, corners, bbox, planes, bins, b0, b1, depth_test,
                 zbuf, sid, plane, sample_offsets, hierarchical_z, far, spanned):
    """Rasterise the sub-triangles bins[b0:b1] into the pixels [tx0, tx1) x [ty0, ty1), once
    per sample: sample k of a pixel lies sample_offsets[k] (int64 sub-pixel units) from its
    centre and has its own span buffers, at offset k * plane in zbuf and sid. A triangle's
    data is loaded once for all its samples.

    Hierarchical z (with the depth test), per sample: once every pixel of the tile holds a
    surface, the farthest of them (the smallest 1/w, refreshed whenever the triangles drawn
    since the last refresh have spanned HIZ_REFRESH tiles' worth of pixels, so that the scans
    cost a fraction of the raster work however small the triangles) bounds the tile, and a
    triangle whose nearest point over its part of the tile (1/w is affine in screen space, so
    the largest corner of that rectangle) is not nearer is skipped whole: it would fail the
    depth test at every pixel, so the image is the same without it. far (S,) float64 and
    spanned (S,) int64 are scratch. Returns how many (triangle, sample) pairs it skipped so.

    zbuf (float32, 1/w: float32 keeps 24 bits of relative precision at every distance) and sid
    (int32 sub-triangle, -1 = empty) are span buffers whose pixel (x, y) lives at
    (y - ty0) * stride + (x - ox); they arrive cleared. Each row's covered run is found from the
    three edge functions, so only covered pixels are visited.
    """
    n_samples = sample_offsets.shape[0]
    for k in range(n_samples):
        far[k] = 0.0  # the tile's farthest 1/w once it is covered; 0: not known to be covered
        spanned[k] = 0  # pixels the triangles drawn since the last refresh spanned
    refresh = HIZ_REFRESH * (tx1 - tx0) * (ty1 - ty0)
    hidden = 0
    for q in range(b0, b1):
        s = bins[q]
        x0 = np.int64(max(bbox[s, 0], tx0))
        x1 = np.int64(min(bbox[s, 1], tx1 - 1))
        y0 = max(bbox[s, 2], ty0)
        y1 = min(bbox[s, 3], ty1 - 1)
        if x0 > x1 or y0 > y1:
            continue
        A0, B0, E0 = edge(corners, s, 0)
        A1, B1, E1 = edge(corners, s, 1)
        A2, B2, E2 = edge(corners, s, 2)
        pa = planes[s, 0, 0]; pb = planes[s, 0, 1]
        # Along a row, E(x) = A * (SUBPIXEL * x + HALF) + B * sy + C = a * x + c.
        a0 = A0 * SUBPIXEL; a1 = A1 * SUBPIXEL; a2 = A2 * SUBPIXEL
        for k in range(n_samples):
            dx = sample_offsets[k, 0]
            dy = sample_offsets[k, 1]
            pc = planes[s, 0, 2] + (pa * dx + pb * dy) * (1.0 / SUBPIXEL)
            if far[k] > 0.0:
                near = (pc + max(pa * (x0 + 0.5), pa * (x1 + 0.5))
                        + max(pb * (y0 + 0.5), pb * (y1 + 0.5)))
                # A relative margin far above rounding keeps the test conservative.
                if near + abs(near) * 1e-9 <= far[k]:
                    hidden += 1
                    continue
            # The sample offset moves every edge function by A dx + B dy (exact integers, so
            # the top-left rule holds at every sample position).
            C0 = E0 + A0 * dx + B0 * dy
            C1 = E1 + A1 * dx + B1 * dy
            C2 = E2 + A2 * dx + B2 * dy
            f0, g0 = _crossing(A0, B0, C0)
            f1, g1 = _crossing(A1, B1, C1)
            f2, g2 = _crossing(A2, B2, C2)
            po = k * plane - ox
            drawn = 0
            for y in range(y0, y1 + 1):
                sy = np.int64(y) * SUBPIXEL + HALF
                lo, hi = _edge_span(a0, A0 * HALF + B0 * sy + C0, f0 + g0 * y, x0, x1)
                lo, hi = _edge_span(a1, A1 * HALF + B1 * sy + C1, f1 + g1 * y, lo, hi)
                lo, hi = _edge_span(a2, A2 * HALF + B2 * sy + C2, f2 + g2 * y, lo, hi)
                if lo > hi:
                    continue
                drawn += hi - lo + 1
                row = pb * (y + 0.5) + pc
                base = (y - ty0) * stride + po
                if depth_test:
                    for x in range(lo, hi + 1):
                        iw = zbuf.dtype.type(pa * (x + 0.5) + row)
                        idx = base + x
                        if iw > zbuf[idx]:
                            zbuf[idx] = iw
                            sid[idx] = s
                else:
                    for x in range(lo, hi + 1):
                        idx = base + x
                        zbuf[idx] = pa * (x + 0.5) + row
                        sid[idx] = s
            spanned[k] += drawn
            if hierarchical_z and depth_test and spanned[k] >= refresh and q + 1 < b1:
                far[k] = _tile_farthest(tx0, ty0, tx1, ty1, k * plane - ox, stride, zbuf)
                spanned[k] = 0
    return hidden


@nb.njit(cache=True, error_model="numpy")
def _tile_farthest(tx0, ty0, tx1, ty1, offset, stride, zbuf):
    """The smallest 1/w over the tile's pixels in zbuf (pixel (x, y) at (y - ty0) * stride + x
    + offset), or 0 if one is empty."""
    far = np.inf
    for y in range(ty0, ty1):
        base = (y - ty0) * stride + offset
        for x in range(tx0, tx1):
            far = min(far, np.float64(zbuf[base + x]))
    return far if far > 0.0 else 0.0


@nb.njit(parallel=True, cache=True, error_model="numpy")
def render_tiles(corners, bbox, planes, sub_src, bins, tile_start, width, height, tile_size, tiles_x,
                 n_workers, depth_test, shading, faces, rel_pos, normals, uvs, face_normals,
                 face_material, materials, material_texture, texels, levels, tex_info, tex_lod,
                 max_aniso, tangents, map_tex, map_scale, env_texels, env_levels, env_info,
                 env_params, env_mode, env_camera, light_vec, light_rgb, light_kind, ambient, background, vertex_light,
                 face_light, color, depth, normal_out, triangle_id, aovs, footprint,
                 sample_offsets, hierarchical_z, hidden, wants_pyramid):
    """Rasterise, shade and write every tile.

    Inputs from setup/binning: corners (k, 3, 2) int32, bbox (k, 4) int32, planes (k, 3, 3) float64,
    sub_src (k,) int32, bins (b,) int32, tile_start (n_tiles + 1,) int64.
    Scene arrays: faces (m, 3) int32; rel_pos, normals (n, 3) float32; uvs (n, 2) float32;
    face_normals (m, 3) float32; face_material (m,) int32; materials (q, 10) float32;
    material_texture (q,) int32 (-1: none); texels, levels, tex_info, tex_lod as in
    kernels.texture_sample, max_aniso float64 (anisotropic and EWA filters); tangents (n, 4)
    float32 (xyz, handedness; zeros where no map needs them), map_tex (q, 2) int32 normal and
    bump map texture of each material (-1: none), map_scale (q, 2) float32 their scales
    (kernels.surface_detail); the environment packed as renderer/kernels/environment_sample.py says,
    env_mode 0 (none), 1 (background) or 2 (background and reflections), env_camera (3, 3)
    float64 rows: the camera's right and up axes scaled by the half extents of the image plane
    at distance 1, and its forward axis (world space), giving each pixel's view direction;
    lights as in kernels.shade; ambient, background (3,) float32; vertex_light (n, 6) and
    face_light (m, 6) float32 light sums for Gouraud and flat (unused otherwise).
    Outputs: color (H, W, 3) float32, depth (H, W) float32, normal_out (H, W, 3) float32,
    triangle_id (H, W) int32, of which only those named in the bit set aovs (AOV_DEPTH |
    AOV_NORMAL | AOV_ID) are written (the others may be any array, e.g. 1 x 1); footprint
    (float64) scales the screen-space derivatives that choose mip levels (1 / k when each pixel
    is one of k x k samples of a larger one); sample_offsets (S, 2) int64: the coverage and
    depth samples of a pixel, in sub-pixel units from its centre (x right, y down): one row of
    zeros for one sample, S rows for MSAA, where each pixel shades each triangle covering any
    of its samples once, at the centroid of the samples it covers, weighted by their share
    (its AOVs are those of the triangle covering most samples, background only where no sample
    is covered); hierarchical_z: skip triangles a tile's depth bound hides (_raster_tile),
    counting them per worker in hidden (n_workers,) int64; wants_pyramid (n_workers, t)
    int32: set to 1 where a worker minified texture t while its pyramid was not packed.

    Work is handed out in spans of SPAN_TILES tiles along a row of tiles: writing the frame in
    row segments several tiles long streams through memory, where tile-by-tile writes (64 short
    rows per tile) ran about four times slower. Each worker takes the next span from a shared
    counter until none is left, so a worker slowed by the machine takes fewer spans. Which
    worker renders a span does not change its pixels.
    """
    tiles_y = (height + tile_size - 1) // tile_size
    spans_x = (tiles_x + SPAN_TILES - 1) // SPAN_TILES
    n_units = tiles_y * spans_x
    stride = SPAN_TILES * tile_size
    aov_depth = (aovs & AOV_DEPTH) != 0
    aov_normal = (aovs & AOV_NORMAL) != 0
    aov_id = (aovs & AOV_ID) != 0
    # Without a specular material the lights' specular half is skipped (S stays 0).
    specular = False
    for q in range(materials.shape[0]):
        for c in range(6, 9):
            if materials[q, c] != 0.0:
                specular = True
    n_samples = sample_offsets.shape[0]
    msaa = n_samples > 1
    plane = stride * tile_size  # one sample's span buffer
    work_counter = np.zeros(1, np.int64)
    for worker in nb.prange(n_workers):
        # Cleared once here; afterwards the gather pass clears each pixel as it reads it.
        zbuf = np.zeros(n_samples * plane, rel_pos.dtype)  # float64 in reference quality
        sid = np.full(n_samples * plane, -1, np.int32)
        F = np.empty((N_FIELDS, SHADE_CHUNK))
        xs = np.empty(SHADE_CHUNK, np.int64)
        mats = np.empty(SHADE_CHUNK, np.int64)
        scratch_i = np.empty(SHADE_CHUNK, np.int64)
        # MSAA: per chunk of a row, the triangles of each pixel as passes (pass p holds each
        # pixel's p-th most covering triangle), their weights and centroid offsets.
        pass_sid = np.full((n_samples, SHADE_CHUNK), -1, np.int32)
        pass_w = np.zeros((n_samples, SHADE_CHUNK))
        pass_dx = np.zeros((n_samples, SHADE_CHUNK))
        pass_dy = np.zeros((n_samples, SHADE_CHUNK))
        bg_w = np.zeros(SHADE_CHUNK)
        pass_zbuf = np.zeros(SHADE_CHUNK, rel_pos.dtype)  # what the gather clears: unused
        found = np.zeros((4, n_samples), np.int64)
        hiz_far = np.zeros(n_samples)
        hiz_spanned = np.zeros(n_samples, np.int64)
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
            for tx in range(tx_first, tx_last):
                tile = ty * tiles_x + tx
                x0 = tx * tile_size
                hidden[worker] += _raster_tile(
                    x0, y0, min(x0 + tile_size, width), y1, ox, stride, corners, bbox, planes, bins,
                    tile_start[tile], tile_start[tile + 1], depth_test, zbuf, sid, plane,
                    sample_offsets, hierarchical_z, hiz_far, hiz_spanned)
            for y in range(y0, y1):
                for xc in range(ox, ox1, SHADE_CHUNK):
                    xe = min(xc + SHADE_CHUNK, ox1)
                    row_base = (y - y0) * stride - ox
                    n_pass = 1
                    if msaa:
                        n_pass = _msaa_passes(xc, xe, zbuf, sid, row_base, plane, sample_offsets,
                                              pass_sid, pass_w, pass_dx, pass_dy, bg_w, found)
                        _msaa_partial_background(y, xc, xe, pass_sid, bg_w, width, height,
                                                 env_texels, env_levels, env_info, env_params,
                                                 env_mode, env_camera, footprint, background,
                                                 color)
                    for p in range(n_pass):
                        if msaa:
                            row_sid = pass_sid[p]; row_zbuf = pass_zbuf; base = -xc
                        else:
                            row_sid = sid; row_zbuf = zbuf; base = row_base
                        first = p == 0  # writes the AOVs and the empty pixels
                        n = _gather_row(y, xc, xe, row_zbuf, row_sid, base, planes, sub_src,
                                        shading, faces, rel_pos, normals, uvs, face_normals,
                                        face_material, materials, material_texture,
                                        (texels, levels, tex_info, tex_lod, max_aniso, tangents,
                                         map_tex, map_scale, env_texels, env_levels, env_info,
                                         env_params, env_mode, env_camera, width, height,
                                         aov_depth and first, aov_normal and first,
                                         aov_id and first, footprint, first, msaa, pass_dx[p],
                                         pass_dy[p]), background, vertex_light, face_light,
                                        color, depth, normal_out, triangle_id, F, xs, mats,
                                        wants_pyramid[worker])
                        if shading == SHADE_PHONG:
                            light_sums_span(n, F, light_vec, light_rgb, light_kind, scratch_i,
                                            specular)
                        if msaa:
                            _msaa_combine(n, y, xc, first, F, xs, mats, materials, ambient,
                                          env_mode, pass_w[p], bg_w, color)
                            continue
                        _combine(n, y, F, xs, mats, materials, ambient, env_mode, color)


@nb.njit(cache=True, error_model="numpy", inline="always")
def _combine(n, y, F, xs, mats, materials, ambient, env_mode, color):
    """color = ka Ia + kd D + ks S (+ the environment's reflection) of the n gathered pixels."""
    if env_mode == 2:
        for i in range(n):  # the environment's reflection on top
            x = xs[i]
            mat = mats[i]
            color[y, x, 0] = materials[mat, 0] * ambient[0] + F[F_KR, i] * F[F_DR, i] + materials[mat, 6] * F[F_SR, i] + F[F_ER, i]
            color[y, x, 1] = materials[mat, 1] * ambient[1] + F[F_KG, i] * F[F_DG, i] + materials[mat, 7] * F[F_SG, i] + F[F_EG, i]
            color[y, x, 2] = materials[mat, 2] * ambient[2] + F[F_KB, i] * F[F_DB, i] + materials[mat, 8] * F[F_SB, i] + F[F_EB, i]
        return
    for i in range(n):
        x = xs[i]
        mat = mats[i]
        color[y, x, 0] = materials[mat, 0] * ambient[0] + F[F_KR, i] * F[F_DR, i] + materials[mat, 6] * F[F_SR, i]
        color[y, x, 1] = materials[mat, 1] * ambient[1] + F[F_KG, i] * F[F_DG, i] + materials[mat, 7] * F[F_SG, i]
        color[y, x, 2] = materials[mat, 2] * ambient[2] + F[F_KB, i] * F[F_DB, i] + materials[mat, 8] * F[F_SB, i]


@nb.njit(cache=True, error_model="numpy")
def _msaa_combine(n, y, xc, first, F, xs, mats, materials, ambient, env_mode, weight, bg_w,
                  color):
    """MSAA: add each gathered pixel's shading times its triangle's share of the samples
    (weight, indexed by x - xc); the first pass starts from the background's share of what
    _msaa_partial_background wrote (nothing where no sample is empty)."""
    for i in range(n):
        x = xs[i]
        mat = mats[i]
        w = weight[x - xc]
        for c in range(3):
            value = materials[mat, c] * ambient[c] + F[F_KR + c, i] * F[F_DR + c, i] + materials[mat, 6 + c] * F[F_SR + c, i]
            if env_mode == 2:
                value += F[F_ER + c, i]
            if not first:
                color[y, x, c] += w * value
            elif bg_w[x - xc] > 0.0:
                color[y, x, c] = bg_w[x - xc] * color[y, x, c] + w * value
            else:
                color[y, x, c] = w * value


@nb.njit(cache=True, error_model="numpy")
def _msaa_partial_background(y, xc, xe, pass_sid, bg_w, width, height, env_texels, env_levels,
                             env_info, env_params, env_mode, env_camera, footprint, background,
                             color):
    """MSAA: the background (flat or the environment) of the pixels of row y in [xc, xe) that
    are partly covered, for _msaa_combine to weight (wholly empty pixels are the gather's)."""
    x = xc
    while x < xe:
        if not (bg_w[x - xc] > 0.0 and pass_sid[0, x - xc] >= 0):
            x += 1
            continue
        run_end = x + 1
        while run_end < xe and bg_w[run_end - xc] > 0.0 and pass_sid[0, run_end - xc] >= 0:
            run_end += 1
        if env_mode > 0:
            _environment_row(y, x, run_end, width, height, env_texels, env_levels, env_info,
                             env_params, env_camera, footprint, color)
        else:
            for r in range(x, run_end):
                for c in range(3):
                    color[y, r, c] = background[c]
        x = run_end


@nb.njit(cache=True, error_model="numpy")
def _msaa_passes(xc, xe, zbuf, sid, row_base, plane, sample_offsets, pass_sid, pass_w, pass_dx,
                 pass_dy, bg_w, found):
    """Sort the samples of pixels [xc, xe) of one row (sample q of pixel x at sid[q * plane +
    row_base + x]) into passes: pass p holds, for every pixel, the triangle covering its p-th
    most samples (-1: none), with its share of the samples (pass_w) and the centroid of those
    samples in pixels from the centre (pass_dx, pass_dy), where the triangle is shaded: inside
    it, as GL's centroid sampling. bg_w: each pixel's share of empty samples. Clears the
    samples read. found (4, S) int64 is scratch. Returns the number of passes needed (>= 1)."""
    S = sample_offsets.shape[0]
    inv_s = 1.0 / S
    n_pass = 1
    for x in range(xc, xe):
        i = x - xc
        distinct = 0
        empty = 0
        for q in range(S):
            at = q * plane + row_base + x
            s = sid[at]
            sid[at] = -1
            zbuf[at] = 0.0
            if s < 0:
                empty += 1
                continue
            j = 0
            while j < distinct and found[0, j] != s:
                j += 1
            if j == distinct:
                found[0, j] = s
                found[1, j] = 0
                found[2, j] = 0
                found[3, j] = 0
                distinct += 1
            found[1, j] += 1
            found[2, j] += sample_offsets[q, 0]
            found[3, j] += sample_offsets[q, 1]
        # Most samples first: the first pass writes the AOVs.
        for p in range(distinct):
            best = p
            for j in range(p + 1, distinct):
                if found[1, j] > found[1, best]:
                    best = j
            for r in range(4):
                found[r, p], found[r, best] = found[r, best], found[r, p]
            count = found[1, p]
            pass_sid[p, i] = found[0, p]
            pass_w[p, i] = count * inv_s
            pass_dx[p, i] = found[2, p] / (count * SUBPIXEL)
            pass_dy[p, i] = found[3, p] / (count * SUBPIXEL)
        for p in range(distinct, S):
            pass_sid[p, i] = -1
        bg_w[i] = empty * inv_s
        n_pass = max(n_pass, distinct)
    return n_pass


@nb.njit(cache=True, error_model="numpy", inline="always")
def _gather_row(y, x_begin, x_end, zbuf, sid, sid_base, planes, sub_src, shading, faces, rel_pos,
                normals, uvs, face_normals, face_material, materials, material_texture, texturing,
                background, vertex_light, face_light, color, depth, normal_out, triangle_id, F, xs,
                mats, wants_pyramid):
    """Write background, depth, normal and triangle id of row y in [x_begin, x_end), and gather
    the visible pixels' shading inputs into F / xs / mats, clearing zbuf / sid behind it for the
    next unit. Returns how many were gathered. `texturing` is the tuple of the texture,
    environment and AOV arguments (unpacked below): Numba inlines a function of at most about thirty arguments,
    and inlining this one into the tile loop is worth about 15 % of a frame."""
    (texels, levels, tex_info, tex_lod, max_aniso, tangents, map_tex, map_scale, env_texels,
     env_levels, env_info, env_params, env_mode, env_camera, width, height, aov_depth, aov_normal,
     aov_id, footprint, draw_background, msaa, shade_dx, shade_dy) = texturing
    py = y + 0.5
    n = 0
    x = x_begin
    while x < x_end:
        s = sid[sid_base + x]
        if s < 0:
            # A run of background: plain fills, which LLVM turns into wide stores.
            run_end = x + 1
            while run_end < x_end and sid[sid_base + run_end] < 0:
                run_end += 1
            if not draw_background:  # a later MSAA pass: nothing more to draw here
                x = run_end
                continue
            if env_mode > 0:
                _environment_row(y, x, run_end, width, height, env_texels, env_levels, env_info,
                                 env_params, env_camera, footprint, color)
            else:
                for r in range(x, run_end):
                    color[y, r, 0] = background[0]
                    color[y, r, 1] = background[1]
                    color[y, r, 2] = background[2]
            if aov_normal:
                for r in range(x, run_end):
                    normal_out[y, r, 0] = 0.0
                    normal_out[y, r, 1] = 0.0
                    normal_out[y, r, 2] = 0.0
            if aov_depth:
                for r in range(x, run_end):
                    depth[y, r] = 0.0
            if aov_id:
                for r in range(x, run_end):
                    triangle_id[y, r] = -1
            x = run_end
            continue
        # A run of pixels of one sub-triangle: its data is loaded once for the run.
        run_end = x + 1
        while run_end < x_end and sid[sid_base + run_end] == s:
            run_end += 1
        t = sub_src[s]
        pa0 = planes[s, 0, 0]; pb0 = planes[s, 0, 1]; pc0 = planes[s, 0, 2] + planes[s, 0, 1] * py
        pa1 = planes[s, 1, 0]; pb1 = planes[s, 1, 1]; pc1 = planes[s, 1, 2] + pb1 * py
        pa2 = planes[s, 2, 0]; pb2 = planes[s, 2, 1]; pc2 = planes[s, 2, 2] + pb2 * py
        i0 = faces[t, 0]; i1 = faces[t, 1]; i2 = faces[t, 2]
        mat = face_material[t]
        kr0 = np.float64(materials[mat, 3]); kg0 = np.float64(materials[mat, 4]); kb0 = np.float64(materials[mat, 5])
        shin = materials[mat, 9]
        tex = material_texture[mat]
        normal_tex = map_tex[mat, MAP_NORMAL]
        bump_tex = map_tex[mat, MAP_BUMP]
        # Normal and bump maps change the per-pixel normal, so they apply in Phong shading only.
        detail = shading == SHADE_PHONG and (normal_tex >= 0 or bump_tex >= 0)
        reflectivity = map_scale[mat, 2] if env_mode == 2 else 0.0
        mipmapped = detail or reflectivity > 0.0
        u0 = 0.0; u1 = 0.0; u2 = 0.0; v0 = 0.0; v1 = 0.0; v2 = 0.0
        if tex >= 0 or detail:
            if tex >= 0 and tex_info[tex, TI_FILTER] >= FIRST_MIP_FILTER:
                mipmapped = True
            u0 = np.float64(uvs[i0, 0]); u1 = np.float64(uvs[i1, 0]); u2 = np.float64(uvs[i2, 0])
            v0 = np.float64(uvs[i0, 1]); v1 = np.float64(uvs[i1, 1]); v2 = np.float64(uvs[i2, 1])
        fnx = np.float64(face_normals[t, 0]); fny = np.float64(face_normals[t, 1]); fnz = np.float64(face_normals[t, 2])
        # Vertex attributes in locals: the stores below could alias them as far as LLVM knows.
        n0x = np.float64(normals[i0, 0]); n0y = np.float64(normals[i0, 1]); n0z = np.float64(normals[i0, 2])
        n1x = np.float64(normals[i1, 0]); n1y = np.float64(normals[i1, 1]); n1z = np.float64(normals[i1, 2])
        n2x = np.float64(normals[i2, 0]); n2y = np.float64(normals[i2, 1]); n2z = np.float64(normals[i2, 2])
        p0x = np.float64(rel_pos[i0, 0]); p0y = np.float64(rel_pos[i0, 1]); p0z = np.float64(rel_pos[i0, 2])
        p1x = np.float64(rel_pos[i1, 0]); p1y = np.float64(rel_pos[i1, 1]); p1z = np.float64(rel_pos[i1, 2])
        p2x = np.float64(rel_pos[i2, 0]); p2y = np.float64(rel_pos[i2, 1]); p2z = np.float64(rel_pos[i2, 2])
        for xr in range(x, run_end):
            sid[sid_base + xr] = -1
            zbuf[sid_base + xr] = 0.0
            px = xr + 0.5
            q0 = pc0; q1 = pc1; q2 = pc2
            if msaa:  # shaded at the centroid of the samples it covers
                px += shade_dx[sid_base + xr]
                dy = shade_dy[sid_base + xr]
                q0 += pb0 * dy; q1 += pb1 * dy; q2 += pb2 * dy
            w = 1.0 / (pa0 * px + q0)
            # Perspective-correct barycentrics in the source triangle: b_i = (b_i / w) / (1 / w).
            b1 = (pa1 * px + q1) * w
            b2 = (pa2 * px + q2) * w
            b0 = 1.0 - b1 - b2
            kr = kr0; kg = kg0; kb = kb0
            u = 0.0; v = 0.0
            dudx = 0.0; dvdx = 0.0; dudy = 0.0; dvdy = 0.0
            d1x = 0.0; d2x = 0.0; d1y = 0.0; d2y = 0.0
            if mipmapped:
                # Exact screen-space derivatives: b_i = P_i / Q with P_i, Q linear in x, y,
                # so d b_i / dx = (P_i,x - b_i Q_x) w (and b_0 = 1 - b_1 - b_2).
                d1x = (pa1 - b1 * pa0) * w; d2x = (pa2 - b2 * pa0) * w
                d1y = (pb1 - b1 * pb0) * w; d2y = (pb2 - b2 * pb0) * w
                if footprint != 1.0:  # a sample's footprint is a fraction of the pixel's
                    d1x *= footprint; d2x *= footprint; d1y *= footprint; d2y *= footprint
            if tex >= 0 or detail:
                u = b0 * u0 + b1 * u1 + b2 * u2
                v = b0 * v0 + b1 * v1 + b2 * v2
                if mipmapped:
                    dudx = (u1 - u0) * d1x + (u2 - u0) * d2x
                    dvdx = (v1 - v0) * d1x + (v2 - v0) * d2x
                    dudy = (u1 - u0) * d1y + (u2 - u0) * d2y
                    dvdy = (v1 - v0) * d1y + (v2 - v0) * d2y
            if tex >= 0:
                tr, tg, tb, wants = sample_texture(texels, levels, tex_info, tex_lod, tex, u, v,
                                                   dudx, dvdx, dudy, dvdy, max_aniso)
                if wants:
                    wants_pyramid[tex] = 1
                kr *= tr; kg *= tg; kb *= tb
            if shading == SHADE_FLAT:
                nx = fnx; ny = fny; nz = fnz
                for c in range(6):
                    F[F_DR + c, n] = face_light[t, c]
            else:
                nx = b0 * n0x + b1 * n1x + b2 * n2x
                ny = b0 * n0y + b1 * n1y + b2 * n2y
                nz = b0 * n0z + b1 * n1z + b2 * n2z
                n2 = nx * nx + ny * ny + nz * nz
                if n2 > 1e-24:
                    inv = 1.0 / math.sqrt(n2)
                    nx *= inv; ny *= inv; nz *= inv
                else:  # opposite or zero vertex normals: fall back to the face's own
                    nx = fnx; ny = fny; nz = fnz
                if detail:
                    tx = b0 * tangents[i0, 0] + b1 * tangents[i1, 0] + b2 * tangents[i2, 0]
                    ty = b0 * tangents[i0, 1] + b1 * tangents[i1, 1] + b2 * tangents[i2, 1]
                    tz = b0 * tangents[i0, 2] + b1 * tangents[i1, 2] + b2 * tangents[i2, 2]
                    hand = b0 * tangents[i0, 3] + b1 * tangents[i1, 3] + b2 * tangents[i2, 3]
                    nx, ny, nz = perturb_normal(nx, ny, nz, tx, ty, tz, hand, u, v, dudx, dvdx,
                                                dudy, dvdy, normal_tex, map_scale[mat, MAP_NORMAL],
                                                bump_tex, map_scale[mat, MAP_BUMP], texels, levels,
                                                tex_info, tex_lod, max_aniso, wants_pyramid)
                if shading == SHADE_GOURAUD:
                    for c in range(6):
                        F[F_DR + c, n] = b0 * vertex_light[i0, c] + b1 * vertex_light[i1, c] + b2 * vertex_light[i2, c]
                else:
                    F[F_PX, n] = b0 * p0x + b1 * p1x + b2 * p2x
                    F[F_PY, n] = b0 * p0y + b1 * p1y + b2 * p2y
                    F[F_PZ, n] = b0 * p0z + b1 * p1z + b2 * p2z
                    F[F_NX, n] = nx; F[F_NY, n] = ny; F[F_NZ, n] = nz
                    F[F_SHIN, n] = shin
            if env_mode == 2:
                er = 0.0; eg = 0.0; eb = 0.0
                if reflectivity > 0.0:
                    # Flat shading's normal is constant over the face; the others interpolate.
                    smooth = 0.0 if shading == SHADE_FLAT else 1.0
                    er, eg, eb = _reflection(nx, ny, nz, smooth, b0, b1, b2, d1x, d2x, d1y, d2y,
                                             p0x, p0y, p0z, p1x, p1y, p1z, p2x, p2y, p2z,
                                             n0x, n0y, n0z, n1x, n1y, n1z, n2x, n2y, n2z,
                                             env_texels, env_levels, env_info, env_params)
                F[F_ER, n] = er * reflectivity
                F[F_EG, n] = eg * reflectivity
                F[F_EB, n] = eb * reflectivity
            F[F_KR, n] = kr; F[F_KG, n] = kg; F[F_KB, n] = kb
            xs[n] = xr
            mats[n] = mat
            if aov_depth:
                depth[y, xr] = w
            if aov_normal:
                normal_out[y, xr, 0] = nx
                normal_out[y, xr, 1] = ny
                normal_out[y, xr, 2] = nz
            if aov_id:
                triangle_id[y, xr] = t
            n += 1
        x = run_end
    return n


@nb.njit(cache=True, error_model="numpy", inline="always")
def _unit_and_derivatives(x, y, z, ax, ay, az, bx, by, bz):
    """u = d / |d| and its derivatives du = (dd - u (u . dd)) / |d| for two derivatives a, b
    of d; zeros for a zero d."""
    length = math.sqrt(x * x + y * y + z * z)
    if not (length > 0.0):
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    inv = 1.0 / length
    x *= inv; y *= inv; z *= inv
    da = x * ax + y * ay + z * az
    db = x * bx + y * by + z * bz
    return (x, y, z, (ax - x * da) * inv, (ay - y * da) * inv, (az - z * da) * inv,
            (bx - x * db) * inv, (by - y * db) * inv, (bz - z * db) * inv)


@nb.njit(cache=True, error_model="numpy")
def _environment_row(y, x_begin, x_end, width, height, env_texels, env_levels, env_info,
                     env_params, env_camera, footprint, color):
    """The environment seen through pixels [x_begin, x_end) of row y (the skybox), mip-filtered
    with the exact derivatives of the view direction across the pixel, times footprint."""
    ndc_y = 1.0 - 2.0 * (y + 0.5) / height
    sx = 2.0 * footprint / width  # d(ndc x) per pixel
    sy = -2.0 * footprint / height
    rx = env_camera[0, 0]; ry = env_camera[0, 1]; rz = env_camera[0, 2]
    ux = env_camera[1, 0]; uy = env_camera[1, 1]; uz = env_camera[1, 2]
    fx = env_camera[2, 0] + ndc_y * ux; fy = env_camera[2, 1] + ndc_y * uy; fz = env_camera[2, 2] + ndc_y * uz
    for r in range(x_begin, x_end):
        ndc_x = 2.0 * (r + 0.5) / width - 1.0
        dx, dy, dz, ax, ay, az, bx, by, bz = _unit_and_derivatives(
            fx + ndc_x * rx, fy + ndc_x * ry, fz + ndc_x * rz,
            rx * sx, ry * sx, rz * sx, ux * sy, uy * sy, uz * sy)
        er, eg, eb = sample_environment(env_texels, env_levels, env_info, env_params, dx, dy, dz,
                                        ax, ay, az, bx, by, bz, ENV_FILTER_TRILINEAR)
        color[y, r, 0] = er
        color[y, r, 1] = eg
        color[y, r, 2] = eb


@nb.njit(cache=True, error_model="numpy")
def _reflection(nx, ny, nz, smooth, b0, b1, b2, d1x, d2x, d1y, d2y, p0x, p0y, p0z, p1x, p1y,
                p1z, p2x, p2y, p2z, n0x, n0y, n0z, n1x, n1y, n1z, n2x, n2y, n2z, env_texels,
                env_levels, env_info, env_params):
    """The environment along the mirror reflection r = 2 (n . v) n - v of the view vector v
    (unit, towards the eye) about the shading normal n, mip-filtered with the screen-space
    derivatives of r: those of v from the interpolated camera-relative position (the eye is at
    the origin) and those of n from the interpolated vertex normals (smooth = 1; 0 for a constant
    normal). A normal or bump map's own variation is not in the derivatives."""
    # v = -P / |P| and its derivatives.
    px = b0 * p0x + b1 * p1x + b2 * p2x
    py = b0 * p0y + b1 * p1y + b2 * p2y
    pz = b0 * p0z + b1 * p1z + b2 * p2z
    vx, vy, vz, vax, vay, vaz, vbx, vby, vbz = _unit_and_derivatives(
        -px, -py, -pz,
        -((p1x - p0x) * d1x + (p2x - p0x) * d2x), -((p1y - p0y) * d1x + (p2y - p0y) * d2x),
        -((p1z - p0z) * d1x + (p2z - p0z) * d2x),
        -((p1x - p0x) * d1y + (p2x - p0x) * d2y), -((p1y - p0y) * d1y + (p2y - p0y) * d2y),
        -((p1z - p0z) * d1y + (p2z - p0z) * d2y))
    # Derivatives of the unit normal from the interpolated (unnormalised) one.
    mx = b0 * n0x + b1 * n1x + b2 * n2x
    my = b0 * n0y + b1 * n1y + b2 * n2y
    mz = b0 * n0z + b1 * n1z + b2 * n2z
    _, _, _, nax, nay, naz, nbx, nby, nbz = _unit_and_derivatives(
        mx, my, mz,
        (n1x - n0x) * d1x + (n2x - n0x) * d2x, (n1y - n0y) * d1x + (n2y - n0y) * d2x,
        (n1z - n0z) * d1x + (n2z - n0z) * d2x,
        (n1x - n0x) * d1y + (n2x - n0x) * d2y, (n1y - n0y) * d1y + (n2y - n0y) * d2y,
        (n1z - n0z) * d1y + (n2z - n0z) * d2y)
    nax *= smooth; nay *= smooth; naz *= smooth
    nbx *= smooth; nby *= smooth; nbz *= smooth
    nv = nx * vx + ny * vy + nz * vz
    rx = 2.0 * nv * nx - vx
    ry = 2.0 * nv * ny - vy
    rz = 2.0 * nv * nz - vz
    # dr = 2 [(dn . v + n . dv) n + (n . v) dn] - dv
    ka = 2.0 * (nax * vx + nay * vy + naz * vz + nx * vax + ny * vay + nz * vaz)
    kb = 2.0 * (nbx * vx + nby * vy + nbz * vz + nx * vbx + ny * vby + nz * vbz)
    rax = ka * nx + 2.0 * nv * nax - vax
    ray = ka * ny + 2.0 * nv * nay - vay
    raz = ka * nz + 2.0 * nv * naz - vaz
    rbx = kb * nx + 2.0 * nv * nbx - vbx
    rby = kb * ny + 2.0 * nv * nby - vby
    rbz = kb * nz + 2.0 * nv * nbz - vbz
    return sample_environment(env_texels, env_levels, env_info, env_params, rx, ry, rz,
                              rax, ray, raz, rbx, rby, rbz, ENV_FILTER_TRILINEAR)
