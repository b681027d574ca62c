"""Triangle setup stage: viewport transform, 8-bit sub-pixel snapping, edge functions with the
top-left rule, pixel bounding boxes, and the screen-space plane equations of 1/w, b_i/w and d/w
(d the eye-space depth).

Screen space has x to the right and y down (row 0 is the top); pixel (i, j) samples its centre
(i + 0.5, j + 0.5). Snapped vertices are integers in 1/256 pixel. The guard band of the clip stage
keeps |X|, |Y| below 2^29, so every product in an edge function fits easily in int64.

Coverage: after orienting each triangle to positive area, a pixel centre is inside when every
edge function is > 0, or = 0 on a top or left edge. The bias is folded into C, so the raster test
is E >= 0 for all three edges. Shared edges are therefore drawn exactly once.

Setup stores a triangle's three snapped, oriented corners (int32: 24 bytes), and the raster
stage derives the edge functions from them (`edge`) when it meets the triangle: storing the
nine int64 coefficients took three times the memory (24 MB more for a 330k-triangle frame)
for a few integer operations saved per triangle and tile.
"""
import numpy as np

from .jit import kernel
from .work_queue import next_unit

SUBPIXEL_BITS = 8
SUBPIXEL = 1 << SUBPIXEL_BITS
HALF = SUBPIXEL // 2
SETUP_CHUNK = 2048  # sub-triangles per work unit


@kernel(inline=True)
def _floor_div(a, b):
    return a // b  # Python semantics: floor, also for negative a


@kernel(inline=True)
def _snap_vertex(clip, faces, clipped_clip, clipped_bary, t, s, j, width, height):
    """Snapped screen position (X, Y) and 1/w, b1/w, b2/w, d/w of vertex j of a sub-triangle
    (d: its eye-space depth, clip z)."""
    if s < 0:
        v = faces[t, j]
        x = np.float64(clip[v, 0])
        y = np.float64(clip[v, 1])
        z = np.float64(clip[v, 2])
        w = np.float64(clip[v, 3])
        b1 = 1.0 if j == 1 else 0.0
        b2 = 1.0 if j == 2 else 0.0
    else:
        x = np.float64(clipped_clip[s, j, 0])
        y = np.float64(clipped_clip[s, j, 1])
        z = np.float64(clipped_clip[s, j, 2])
        w = np.float64(clipped_clip[s, j, 3])
        b1 = np.float64(clipped_bary[s, j, 1])
        b2 = np.float64(clipped_bary[s, j, 2])
    inv = 1.0 / w
    sx = (x * inv + 1.0) * 0.5 * width
    sy = (1.0 - y * inv) * 0.5 * height
    X = np.int64(np.floor(sx * SUBPIXEL + 0.5))
    Y = np.int64(np.floor(sy * SUBPIXEL + 0.5))
    # z / w, not z * inv: exactly 1 for a perspective camera (z = w), whose d / w plane is then
    # exactly the constant 1.
    return X, Y, inv, b1 * inv, b2 * inv, z / w


@kernel(inline=True)
def edge(corners, k, e):
    """(A, B, C) int64 of edge e (corner e -> corner e + 1) of sub-triangle k, from its
    positively oriented corners ((k, 3, 2) int32, as setup_triangles writes them): E(X, Y) =
    A*X + B*Y + C in sub-pixel units, with the top-left bias folded into C."""
    f = (e + 1) % 3
    Xa = np.int64(corners[k, e, 0])
    Ya = np.int64(corners[k, e, 1])
    Xb = np.int64(corners[k, f, 0])
    Yb = np.int64(corners[k, f, 1])
    A = Ya - Yb
    B = Xb - Xa
    C = -(A * Xa + B * Ya)
    if not ((Ya == Yb and Xb > Xa) or Yb < Ya):  # not a top or left edge
        C -= 1
    return A, B, C


@kernel
def triangle_edges(corners, edges):
    """edges (k, 3, 3) int64: (A, B, C) of every edge of every sub-triangle, from corners
    (k, 3, 2) int32 -- the edge functions the raster stage evaluates, for tests and tools."""
    for k in range(corners.shape[0]):
        for e in range(3):
            edges[k, e, 0], edges[k, e, 1], edges[k, e, 2] = edge(corners, k, e)


@kernel(inline=True)
def _plane(planes, k, p, f0, f1, f2, x0, y0, dx1, dy1, dx2, dy2, inv_det):
    ga = ((f1 - f0) * dy2 - (f2 - f0) * dy1) * inv_det
    gb = (dx1 * (f2 - f0) - dx2 * (f1 - f0)) * inv_det
    planes[k, p, 0] = ga
    planes[k, p, 1] = gb
    planes[k, p, 2] = f0 - ga * x0 - gb * y0


@kernel(nogil=True, parallel="passes")
def setup_triangles(worker, counter, clip, faces, sub_src, sub_slot, clipped_clip, clipped_bary,
                    width, height, cull, margin, corners, bbox, planes):
    """Run by several workers at once (worker: the worker's number, counter: the (1,) int64
    work queue they share, zero at the start; renderer/tile_threads.py). For every sub-triangle k (see kernels.clip), with samples at most `margin` sub-pixel
    units (int, 0 for one sample at the centre) from their pixel's centre on either axis, and
    cull (m,) uint8 1 where a source triangle is dropped when back-facing:

    corners (k, 3, 2) int32: the snapped corners (X, Y) in sub-pixel units, in positive
        (clockwise on screen) order; edge(corners, k, e) gives the edge functions, a sample
        being inside when all three are >= 0. All zero (no sample inside) for a culled or
        degenerate sub-triangle.
    bbox (k, 4) int32: first and last pixel column and row that may have a covered sample,
        clamped to the screen; x0 > x1 marks a sub-triangle that covers no sample (degenerate,
        culled or off-screen).
    planes (k, 4, 3) float64: (a, b, c) of 1/w, b1/w, b2/w and d/w as a*x + b*y + c at pixel
        coordinates (x, y) (a pixel centre is (i + 0.5, j + 0.5)); b_i are barycentric
        coordinates in the source triangle, so b_i = plane_i / plane_0 and b0 = 1 - b1 - b2;
        d is the eye-space depth (clip z), so d = plane_3 / plane_0, and the depth test's
        1/d = plane_0 / plane_3. For a perspective camera d = w, and plane 3 is exactly
        (0, 0, 1); for an orthographic one w = 1, and plane 0 is (0, 0, 1).
    """
    n = sub_src.shape[0]
    n_chunks = (n + SETUP_CHUNK - 1) // SETUP_CHUNK
    while True:
        chunk = next_unit(counter)
        if chunk >= n_chunks:
            break
        for k in range(chunk * SETUP_CHUNK, min((chunk + 1) * SETUP_CHUNK, n)):
            t = sub_src[k]
            s = sub_slot[k]
            X0, Y0, iw0, p0, r0, d0 = _snap_vertex(clip, faces, clipped_clip, clipped_bary, t, s, 0, width, height)
            X1, Y1, iw1, p1, r1, d1 = _snap_vertex(clip, faces, clipped_clip, clipped_bary, t, s, 1, width, height)
            X2, Y2, iw2, p2, r2, d2 = _snap_vertex(clip, faces, clipped_clip, clipped_bary, t, s, 2, width, height)
            area2 = (X1 - X0) * (Y2 - Y0) - (Y1 - Y0) * (X2 - X0)
            # Front faces are counter-clockwise in NDC, which is negative area with y pointing down.
            if area2 == 0 or (cull[t] != 0 and area2 > 0):
                for j in range(3):  # a point: edge functions that hold no sample
                    corners[k, j, 0] = 0
                    corners[k, j, 1] = 0
                bbox[k, 0] = 1
                bbox[k, 1] = 0
                bbox[k, 2] = 1
                bbox[k, 3] = 0
                continue
            if area2 < 0:
                X1, X2 = X2, X1
                Y1, Y2 = Y2, Y1
                iw1, iw2 = iw2, iw1
                p1, p2 = p2, p1
                r1, r2 = r2, r1
                d1, d2 = d2, d1
            corners[k, 0, 0] = X0
            corners[k, 0, 1] = Y0
            corners[k, 1, 0] = X1
            corners[k, 1, 1] = Y1
            corners[k, 2, 0] = X2
            corners[k, 2, 1] = Y2
            xmin = min(X0, min(X1, X2))
            xmax = max(X0, max(X1, X2))
            ymin = min(Y0, min(Y1, Y2))
            ymax = max(Y0, max(Y1, Y2))
            # Pixels with a sample (centre SUBPIXEL * i + HALF, +- margin) inside [min, max].
            i0 = -_floor_div(-(xmin - HALF - margin), SUBPIXEL)
            i1 = _floor_div(xmax - HALF + margin, SUBPIXEL)
            j0 = -_floor_div(-(ymin - HALF - margin), SUBPIXEL)
            j1 = _floor_div(ymax - HALF + margin, SUBPIXEL)
            bbox[k, 0] = max(i0, 0)
            bbox[k, 1] = min(i1, width - 1)
            bbox[k, 2] = max(j0, 0)
            bbox[k, 3] = min(j1, height - 1)
            # Plane equations through the snapped vertices, in pixel units.
            x0 = X0 / SUBPIXEL
            y0 = Y0 / SUBPIXEL
            dx1 = X1 / SUBPIXEL - x0
            dy1 = Y1 / SUBPIXEL - y0
            dx2 = X2 / SUBPIXEL - x0
            dy2 = Y2 / SUBPIXEL - y0
            inv_det = 1.0 / (dx1 * dy2 - dx2 * dy1)  # area2 != 0, so this is finite
            _plane(planes, k, 0, iw0, iw1, iw2, x0, y0, dx1, dy1, dx2, dy2, inv_det)
            _plane(planes, k, 1, p0, p1, p2, x0, y0, dx1, dy1, dx2, dy2, inv_det)
            _plane(planes, k, 2, r0, r1, r2, x0, y0, dx1, dy1, dx2, dy2, inv_det)
            _plane(planes, k, 3, d0, d1, d2, x0, y0, dx1, dy1, dx2, dy2, inv_det)
