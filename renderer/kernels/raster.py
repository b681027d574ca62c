"""Raster stage of the tile kernel: coverage and the depth test of the sub-triangles binned to a
tile, into span buffers of 1/d and sub-triangle ids (renderer/kernels/tiles.py shades them).

The depth buffer holds 1/d, d = -z_eye the eye-space depth: larger is nearer, 0 is "nothing
drawn", and float32 keeps 24 bits of relative precision of it at every distance. It is
plane_0 / plane_3 = (1/w) / (d/w) of setup's planes. For a perspective camera d = w, plane 3 is
the constant 1 and 1/d = 1/w is exact to interpolate linearly in screen space; so is it for any
triangle whose d/w is constant, which is checked per triangle. Otherwise (an orthographic camera,
where w = 1 and d is affine in screen space) each sample divides.
"""
import functools
import math

import numpy as np

from .alpha import make_sample_alpha
from .jit import kernel
from .layout import ALPHA_MASK, M_ALPHA_CUTOFF, M_ALPHA_MODE
from .setup import HALF, SUBPIXEL, edge

HIZ_REFRESH = 2  # tiles' worth of drawn pixels between refreshes of a tile's hi-z bound


@kernel(inline=True)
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


@kernel(inline=True)
def _crossing(A, B, C):
    """The column where the edge function of a row crosses zero, as f0 + fy * y (float64):
    E = A * (SUBPIXEL x + HALF) + B * (SUBPIXEL y + HALF) + C = 0. Zeros when A = 0 (unused)."""
    if A == 0:
        return 0.0, 0.0
    inv = -1.0 / np.float64(A * SUBPIXEL)
    return np.float64(A * HALF + B * HALF + C) * inv, np.float64(B * SUBPIXEL) * inv


@functools.lru_cache(maxsize=None)
def make_raster_tile(depth_test: bool, hierarchical_z: bool, mask: bool = False,
                     mask_filters: int = 0, mask_colors: bool = False):
    """raster_tile compiled for the z-buffer (depth_test) or the painter's order, with or
    without hierarchical z (which needs the depth test), and with or without the alpha mask
    test (`mask`; its alpha maps read with the filters of the bit set `mask_filters`, with
    vertex alpha when `mask_colors`). A kernel of its own, called once per tile, so that every
    variant with the same visibility shares one compiled raster."""
    DEPTH_TEST = depth_test
    HIZ = hierarchical_z and depth_test
    MASK = mask
    sample_alpha = make_sample_alpha(mask_filters, mask_colors) if MASK else None

    @kernel
    def raster_tile(tx0, ty0, tx1, ty1, ox, stride, bins, b0, b1, zbuf, sid, plane,
                    sample_offsets, far, spanned, footprint, geometry, materials, textures):
        """Rasterise the sub-triangles bins.bins[b0:b1] (a layout.Bins bundle) into the pixels
        [tx0, tx1) x [ty0, ty1), once per sample: sample k of a pixel lies sample_offsets[k] (int64 sub-pixel units) from its
        centre and has its own span buffers, at offset k * plane in zbuf and sid. A triangle's
        data is loaded once for all its samples.

        Without DEPTH_TEST (the painter's order) each triangle overwrites what it covers.
        With MASK, a sample of a triangle whose material is ALPHA_MASK is drawn only where its
        alpha (renderer/kernels/alpha.py; footprint and the geometry, materials and textures
        bundles are its inputs) is at least the material's cutoff.
        Hierarchical z (HIZ, with the depth test), per sample: once every pixel of the tile holds a
        surface, the farthest of them (the smallest 1/d, refreshed whenever the triangles drawn
        since the last refresh have spanned HIZ_REFRESH tiles' worth of pixels, so that the scans
        cost a fraction of the raster work however small the triangles) bounds the tile, and a
        triangle whose nearest point over its part of the tile (1/d is affine in screen space, or a
        ratio of affine functions, so the largest corner of that rectangle) is not nearer is skipped whole: it would fail the
        depth test at every pixel, so the image is the same without it. far (S,) float64 and
        spanned (S,) int64 are scratch. Returns how many (triangle, sample) pairs it skipped so.

        zbuf (float32, 1/d: float32 keeps 24 bits of relative precision at every distance) and sid
        (int32 sub-triangle, -1 = empty) are span buffers whose pixel (x, y) lives at
        (y - ty0) * stride + (x - ox); they arrive cleared. Each row's covered run is found from the
        three edge functions, so only covered pixels are visited.
        """
        corners = bins.corners; bbox = bins.bbox; planes = bins.planes; binned = bins.bins
        if MASK:
            sub_src = bins.sub_src; face_material = geometry.face_material
            table = materials.table
        n_samples = sample_offsets.shape[0]
        for k in range(n_samples):
            far[k] = 0.0  # the tile's farthest 1/d once it is covered; 0: not known to be covered
            spanned[k] = 0  # pixels the triangles drawn since the last refresh spanned
        refresh = HIZ_REFRESH * (tx1 - tx0) * (ty1 - ty0)
        hidden = 0
        for q in range(b0, b1):
            s = binned[q]
            x0 = np.int64(max(bbox[s, 0], tx0))
            x1 = np.int64(min(bbox[s, 1], tx1 - 1))
            y0 = max(bbox[s, 2], ty0)
            y1 = min(bbox[s, 3], ty1 - 1)
            if x0 > x1 or y0 > y1:
                continue
            A0, B0, E0 = edge(corners, s, 0)
            A1, B1, E1 = edge(corners, s, 1)
            A2, B2, E2 = edge(corners, s, 2)
            pa = planes[s, 0, 0]; pb = planes[s, 0, 1]; p0 = planes[s, 0, 2]
            da = planes[s, 3, 0]; db = planes[s, 3, 1]; d0 = planes[s, 3, 2]
            # 1/d = plane_0 / plane_3 is itself a plane where d/w is constant (always in
            # perspective, where plane 3 is exactly 1 and this leaves plane 0 as it is).
            affine = da == 0.0 and db == 0.0
            if affine:
                pa /= d0; pb /= d0; p0 /= d0
            # Along a row, E(x) = A * (SUBPIXEL * x + HALF) + B * sy + C = a * x + c.
            a0 = A0 * SUBPIXEL; a1 = A1 * SUBPIXEL; a2 = A2 * SUBPIXEL
            masked = False
            if MASK:
                t = sub_src[s]
                mat = face_material[t]
                masked = table[mat, M_ALPHA_MODE] == ALPHA_MASK
                cutoff = table[mat, M_ALPHA_CUTOFF]
            for k in range(n_samples):
                dx = sample_offsets[k, 0]
                dy = sample_offsets[k, 1]
                pc = p0 + (pa * dx + pb * dy) * (1.0 / SUBPIXEL)
                dc = d0 + (da * dx + db * dy) * (1.0 / SUBPIXEL)
                if far[k] > 0.0:
                    if affine:
                        near = (pc + max(pa * (x0 + 0.5), pa * (x1 + 0.5))
                                + max(pb * (y0 + 0.5), pb * (y1 + 0.5)))
                    else:
                        near = _nearest_ratio(pa, pb, pc, da, db, dc, x0 + 0.5, x1 + 0.5,
                                              y0 + 0.5, y1 + 0.5)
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
                    if MASK and masked:  # a sample is drawn where its alpha passes the cutoff
                        drow = db * (y + 0.5) + dc
                        ys = y + 0.5 + dy * (1.0 / SUBPIXEL)  # the sample's own point
                        for x in range(lo, hi + 1):
                            iw = zbuf.dtype.type((pa * (x + 0.5) + row) / (da * (x + 0.5) + drow)
                                                 if not affine else pa * (x + 0.5) + row)
                            idx = base + x
                            if (iw > zbuf[idx] or not DEPTH_TEST) and sample_alpha(
                                    s, t, mat, x + 0.5 + dx * (1.0 / SUBPIXEL), ys, footprint,
                                    planes, geometry, materials, textures) >= cutoff:
                                zbuf[idx] = iw
                                sid[idx] = s
                    elif not affine:  # 1/d = plane_0 / plane_3 at every sample
                        drow = db * (y + 0.5) + dc
                        for x in range(lo, hi + 1):
                            iw = zbuf.dtype.type((pa * (x + 0.5) + row) / (da * (x + 0.5) + drow))
                            idx = base + x
                            if iw > zbuf[idx] or not DEPTH_TEST:
                                zbuf[idx] = iw
                                sid[idx] = s
                    elif DEPTH_TEST:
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
                if HIZ and spanned[k] >= refresh and q + 1 < b1:
                    far[k] = _tile_farthest(tx0, ty0, tx1, ty1, k * plane - ox, stride, zbuf)
                    spanned[k] = 0
        return hidden

    return raster_tile


@kernel(inline=True)
def _nearest_ratio(pa, pb, pc, da, db, dc, xa, xb, ya, yb):
    """The largest (a x + b y + c) / (da x + db y + dc) over the rectangle [xa, xb] x [ya, yb]:
    a ratio of affine functions takes its extremes at the corners where the denominator stays
    positive; inf when it does not (no bound)."""
    near = -np.inf
    for x in (xa, xb):
        for y in (ya, yb):
            den = da * x + db * y + dc
            if not (den > 0.0):
                return np.inf
            near = max(near, (pa * x + pb * y + pc) / den)
    return near


@kernel
def _tile_farthest(tx0, ty0, tx1, ty1, offset, stride, zbuf):
    """The smallest 1/d over the tile's pixels in zbuf (pixel (x, y) at (y - ty0) * stride + x
    + offset), or 0 if one is empty."""
    far = np.inf
    for y in range(ty0, ty1):
        base = (y - ty0) * stride + offset
        for x in range(tx0, tx1):
            far = min(far, np.float64(zbuf[base + x]))
    return far if far > 0.0 else 0.0
