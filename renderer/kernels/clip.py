"""Clip and cull stage: frustum rejection, back-face culling, and clipping in homogeneous space.

Its kernels run in several workers at once, each taking chunks of triangles from a shared work
queue (renderer/tile_threads.py runs them; they release the GIL). As worker functions rather
than prange loops they compile in about half the time: Numba's parallel lowering compiles a
prange body a second time.

Each triangle becomes zero or more sub-triangles. Triangles that need no clipping (nearly all)
are passed on by index alone; clipped ones get their polygon's vertices stored, each with its
barycentric coordinates in the source triangle, so attributes are always interpolated from the
original vertices.

Clip space here is (x, y, z, w) with w the perspective divisor and z the eye-space depth
d = -z_eye (renderer/render.py sets the projection's z row so): z = w for a perspective camera,
w = 1 for an orthographic one. Clipping planes, as distances that are >= 0 inside:
  near   z - znear            (so every vertex drawn has depth >= znear)
  far    zfar - z             (when zfar > 0; zfar <= 0 means an infinite far plane)
  guard  gx*w -+ x, gy*w -+ y (a guard band far outside the screen, which bounds the screen
                               coordinates, so the fixed-point edge functions cannot overflow)
"""
import numpy as np

from .jit import kernel
from .work_queue import next_unit
from .layout import CLIP_DROPPED, CLIP_INSIDE, CLIP_NEEDED

MAX_POLY = 12  # 3 vertices + at most one more per clipping plane (6 planes)
N_PLANES = 6


@kernel(inline=True)
def _plane_distance(k, x, y, z, w, znear, zfar, gx, gy):
    if k == 0:
        return z - znear
    if k == 1:
        return zfar - z
    if k == 2:
        return gx * w - x
    if k == 3:
        return gx * w + x
    if k == 4:
        return gy * w - y
    return gy * w + y


@kernel(inline=True)
def _outcode(x, y, z, w, znear, zfar, gx, gy):
    """Bits 0-5: outside the view frustum's planes; bit 6: outside a clipping plane."""
    code = 0
    if x > w:
        code |= 1
    if x < -w:
        code |= 2
    if y > w:
        code |= 4
    if y < -w:
        code |= 8
    if z < znear:
        code |= 16 | 64
    if zfar > 0 and z > zfar:
        code |= 32 | 64
    if x > gx * w or x < -gx * w or y > gy * w or y < -gy * w:
        code |= 64
    return code


@kernel(inline=True)
def _classify(clip, faces, t, cull, znear, zfar, gx, gy):
    """CLIP_DROPPED (outside the frustum, back-facing where cull[t], or edge-on), CLIP_INSIDE
    (inside every clipping plane) or CLIP_NEEDED."""
    i0 = faces[t, 0]
    i1 = faces[t, 1]
    i2 = faces[t, 2]
    x0 = np.float64(clip[i0, 0]); y0 = np.float64(clip[i0, 1]); w0 = np.float64(clip[i0, 3])
    x1 = np.float64(clip[i1, 0]); y1 = np.float64(clip[i1, 1]); w1 = np.float64(clip[i1, 3])
    x2 = np.float64(clip[i2, 0]); y2 = np.float64(clip[i2, 1]); w2 = np.float64(clip[i2, 3])
    c0 = _outcode(x0, y0, np.float64(clip[i0, 2]), w0, znear, zfar, gx, gy)
    c1 = _outcode(x1, y1, np.float64(clip[i1, 2]), w1, znear, zfar, gx, gy)
    c2 = _outcode(x2, y2, np.float64(clip[i2, 2]), w2, znear, zfar, gx, gy)
    # All three outside one frustum plane -> invisible.
    if (c0 & c1 & c2 & 63) != 0:
        return CLIP_DROPPED
    # Orientation from the homogeneous determinant det[x y w]: it has the sign of the projected
    # triangle's NDC area on every visible (w > 0) part, even when some vertices lie behind the eye.
    det = x0 * (y1 * w2 - w1 * y2) - y0 * (x1 * w2 - w1 * x2) + w0 * (x1 * y2 - y1 * x2)
    if det == 0.0 or (cull[t] != 0 and det < 0.0):
        return CLIP_DROPPED
    return CLIP_NEEDED if ((c0 | c1 | c2) & 64) != 0 else CLIP_INSIDE


@kernel
def _clip_polygon(clip, faces, t, znear, zfar, gx, gy, poly, tmp):
    """Clip triangle t against every plane. poly/tmp: (MAX_POLY, 7) float64 scratch holding
    x, y, z, w, b0, b1, b2. Returns the vertex count of the clipped polygon, left in poly."""
    for j in range(3):
        v = faces[t, j]
        for c in range(4):
            poly[j, c] = clip[v, c]
        for c in range(3):
            poly[j, 4 + c] = 1.0 if c == j else 0.0
    n = 3
    for k in range(N_PLANES):
        if k == 1 and zfar <= 0:
            continue
        m = 0
        for j in range(n):
            jn = (j + 1) % n
            dc = _plane_distance(k, poly[j, 0], poly[j, 1], poly[j, 2], poly[j, 3], znear, zfar, gx, gy)
            dn = _plane_distance(k, poly[jn, 0], poly[jn, 1], poly[jn, 2], poly[jn, 3], znear, zfar,
                                 gx, gy)
            if dc >= 0:
                for c in range(7):
                    tmp[m, c] = poly[j, c]
                m += 1
            if (dc >= 0) != (dn >= 0):
                # Always interpolate from the inside vertex to the outside one, so that the two
                # triangles sharing an edge compute bit-identical intersection points.
                if dc >= 0:
                    a = j; b = jn; s = dc / (dc - dn)
                else:
                    a = jn; b = j; s = dn / (dn - dc)
                for c in range(7):
                    tmp[m, c] = poly[a, c] + s * (poly[b, c] - poly[a, c])
                m += 1
        for j in range(m):
            for c in range(7):
                poly[j, c] = tmp[j, c]
        n = m
        if n < 3:
            return 0
    return n


@kernel(nogil=True, parallel="passes")
def count_subtriangles(worker, counter, clip, faces, order, cull, znear, zfar, gx, gy,
                       n_chunks, sub_count, clipped_count):
    """Pass 1, run by several workers at once (renderer/tile_threads.py; worker: the worker's
    number, counter: the (1,) int64 work queue they share, zero at the start).
    clip (n, 4) float64; faces (m, 3) int32; order (m,) int32, the drawing order; cull (m,)
    uint8, 1 where a back-facing triangle is dropped (a single-sided material under cull="back").
    Writes sub_count (m,) int32 (sub-triangles of the i-th triangle drawn; for triangles that
    need no clipping, 1 if kept, 0 if dropped) and clipped_count (m,) int32 (-1 for a triangle
    that needs no clipping, else its sub-triangles, which need stored vertices)."""
    m = order.shape[0]
    poly = np.empty((MAX_POLY, 7))
    tmp = np.empty((MAX_POLY, 7))
    while True:
        chunk = next_unit(counter)
        if chunk >= n_chunks:
            break
        for i in range(chunk * m // n_chunks, (chunk + 1) * m // n_chunks):
            t = order[i]
            kind = _classify(clip, faces, t, cull, znear, zfar, gx, gy)
            if kind == CLIP_NEEDED:
                n = _clip_polygon(clip, faces, t, znear, zfar, gx, gy, poly, tmp)
                c = n - 2 if n >= 3 else 0
                sub_count[i] = c
                clipped_count[i] = c
            else:
                sub_count[i] = 1 if kind == CLIP_INSIDE else 0
                clipped_count[i] = -1


@kernel(nogil=True, parallel="passes")
def fill_subtriangles(worker, counter, clip, faces, order, znear, zfar, gx, gy, n_chunks,
                      sub_count, clipped_count, sub_offset, clipped_offset, sub_src, sub_slot,
                      clipped_clip, clipped_bary):
    """Pass 2 (workers as in pass 1), after exclusive prefix sums of the counts (sub_offset, clipped_offset (m,) int64,
    the latter of max(clipped_count, 0)); reads clipped_count to tell the kinds apart.
    Writes sub_src (k,) int32 source triangle, sub_slot (k,) int32 (-1: use the source vertices,
    else a row of clipped_clip (c, 3, 4) float64 and clipped_bary (c, 3, 3) float64)."""
    m = order.shape[0]
    poly = np.empty((MAX_POLY, 7))
    tmp = np.empty((MAX_POLY, 7))
    while True:
        chunk = next_unit(counter)
        if chunk >= n_chunks:
            break
        for i in range(chunk * m // n_chunks, (chunk + 1) * m // n_chunks):
            t = order[i]
            k = sub_offset[i]
            if clipped_count[i] < 0:
                if sub_count[i] == 1:
                    sub_src[k] = t
                    sub_slot[k] = -1
            elif clipped_count[i] > 0:
                n = _clip_polygon(clip, faces, t, znear, zfar, gx, gy, poly, tmp)
                s = clipped_offset[i]
                for j in range(1, n - 1):  # a fan around the first vertex
                    sub_src[k] = t
                    sub_slot[k] = s
                    for c in range(4):
                        clipped_clip[s, 0, c] = poly[0, c]
                        clipped_clip[s, 1, c] = poly[j, c]
                        clipped_clip[s, 2, c] = poly[j + 1, c]
                    for c in range(3):
                        clipped_bary[s, 0, c] = poly[0, 4 + c]
                        clipped_bary[s, 1, c] = poly[j, 4 + c]
                        clipped_bary[s, 2, c] = poly[j + 1, 4 + c]
                    k += 1
                    s += 1
