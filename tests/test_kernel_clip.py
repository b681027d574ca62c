"""kernels.clip (count_subtriangles / fill_subtriangles) against analytic cases and an independent
polygon clipper written here: the near / far planes are clipped in homogeneous space (where they
are linear), the guard band in NDC with a 2-D Sutherland-Hodgman, and areas come from the
shoelace formula.
"""
import math

import numpy as np
import pytest

import gl_matrices
from renderer.kernels import clip as kclip
from renderer.tile_threads import run_workers  # the kernels run as worker threads

ZNEAR = 0.1
ZFAR = 100.0
# Clip space is float64 at every quality (renderer/render.py), so these tests run the kernels on
# float64 arrays, and tolerances are a few float64 ulps.
F64_ULP = float(np.finfo(np.float64).eps)


def perspective(yfov=math.radians(90), aspect=1.0, znear=ZNEAR, zfar=ZFAR):
    return gl_matrices.perspective(yfov, aspect, znear, zfar)


def to_clip(eye_points, **kw):
    """The kernels' clip space: the OpenGL matrix's x, y and w, and z the eye-space depth
    d = -z_eye, which the kernels clip on (renderer/render.py clip_transform): z = w here."""
    eye = np.asarray(eye_points, np.float64).reshape(-1, 3)
    h = np.concatenate([eye, np.ones((len(eye), 1))], axis=1) @ perspective(**kw).T
    h[:, 2] = -eye[:, 2]
    return h


def run_clip(clip, faces, order=None, cull_back=False, znear=ZNEAR, zfar=ZFAR, gx=1e4, gy=1e4,
             n_chunks=1):
    clip = np.ascontiguousarray(clip, np.float64)
    faces = np.ascontiguousarray(np.asarray(faces).reshape(-1, 3), np.int32)
    m = len(faces)
    order = np.arange(m, dtype=np.int32) if order is None else np.asarray(order, np.int32)
    sub_count = np.full(m, -7, np.int32)
    clipped_count = np.full(m, -7, np.int32)
    cull = np.full(m, cull_back, np.uint8)
    run_workers(kclip.count_subtriangles, 2, clip, faces, order, cull, np.float64(znear), np.float64(zfar),
                             np.float64(gx), np.float64(gy), n_chunks, sub_count, clipped_count)
    # Passed by index (-1): kept (1) or dropped (0); clipped: as many sub-triangles as stored.
    unclipped = clipped_count == -1
    assert np.all(np.isin(sub_count[unclipped], (0, 1)))
    assert np.all(sub_count[~unclipped] == clipped_count[~unclipped])
    assert np.all(clipped_count[~unclipped] >= 0)
    sub_offset = np.zeros(m + 1, np.int64)
    np.cumsum(sub_count, out=sub_offset[1:])
    clipped_offset = np.zeros(m + 1, np.int64)
    np.cumsum(np.maximum(clipped_count, 0), out=clipped_offset[1:])
    k = int(sub_offset[-1])
    c = int(clipped_offset[-1])
    sub_src = np.full(k, -7, np.int32)
    sub_slot = np.full(k, -7, np.int32)
    clipped_clip = np.full((c, 3, 4), np.nan, np.float64)
    clipped_bary = np.full((c, 3, 3), np.nan, np.float64)
    run_workers(kclip.fill_subtriangles, 2, clip, faces, order, np.float64(znear), np.float64(zfar),
                            np.float64(gx), np.float64(gy), n_chunks, sub_count, clipped_count,
                            sub_offset, clipped_offset, sub_src, sub_slot, clipped_clip,
                            clipped_bary)
    # Every sub-triangle slot was written.
    assert np.all(sub_src >= 0) and np.all(sub_slot >= -1)
    assert np.all(np.isfinite(clipped_clip)) and np.all(np.isfinite(clipped_bary))
    return dict(sub_count=sub_count, clipped_count=clipped_count, sub_src=sub_src,
                sub_slot=sub_slot, clipped_clip=clipped_clip, clipped_bary=clipped_bary)


# ----------------------------------------------------------------------------- reference geometry

def clip_homogeneous(poly, dist):
    """Sutherland-Hodgman of a list of 4-vectors against dist(p) >= 0 (dist linear)."""
    out = []
    n = len(poly)
    for j in range(n):
        a, b = poly[j], poly[(j + 1) % n]
        da, db = dist(a), dist(b)
        if da >= 0:
            out.append(a)
        if (da >= 0) != (db >= 0):
            s = da / (da - db)
            out.append(a + s * (b - a))
    return out


def clip_2d_box(poly, gx, gy):
    """Sutherland-Hodgman of a 2-D polygon (list of (x, y)) against |x| <= gx, |y| <= gy."""
    for axis, sign, bound in ((0, 1, gx), (0, -1, gx), (1, 1, gy), (1, -1, gy)):
        out = []
        n = len(poly)
        for j in range(n):
            a, b = poly[j], poly[(j + 1) % n]
            da, db = bound - sign * a[axis], bound - sign * b[axis]
            if da >= 0:
                out.append(a)
            if (da >= 0) != (db >= 0):
                s = da / (da - db)
                out.append(a + s * (b - a))
        poly = out
        if not poly:
            break
    return poly


def shoelace(poly):
    if len(poly) < 3:
        return 0.0
    p = np.asarray(poly, np.float64)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def visible_polygon_ndc(tri_clip, znear=ZNEAR, zfar=ZFAR, gx=1e4, gy=1e4):
    """The part of a clip-space triangle that is in front of the near plane, before the far plane
    and inside the guard band, as an NDC polygon."""
    poly = [np.asarray(v, np.float64) for v in tri_clip]
    poly = clip_homogeneous(poly, lambda p: p[3] - znear)
    if zfar > 0 and poly:
        poly = clip_homogeneous(poly, lambda p: zfar - p[3])
    if len(poly) < 3:
        return []
    ndc = [p[:2] / p[3] for p in poly]
    return clip_2d_box(ndc, gx, gy)


def sub_triangles_ndc(res, clip, faces):
    """NDC vertices (k, 3, 2) of every emitted sub-triangle."""
    out = []
    for src, slot in zip(res["sub_src"], res["sub_slot"]):
        if slot < 0:
            v = clip[faces[src]].astype(np.float64)
        else:
            v = res["clipped_clip"][slot].astype(np.float64)
        out.append(v[:, :2] / v[:, 3:4])
    return np.array(out).reshape(-1, 3, 2)


def tri_area(t):
    return 0.5 * ((t[1, 0] - t[0, 0]) * (t[2, 1] - t[0, 1]) - (t[2, 0] - t[0, 0]) * (t[1, 1] - t[0, 1]))


def check_barycentrics(res, clip, faces):
    """Every stored clipped vertex is the barycentric combination of its source triangle's
    clip-space vertices (all four components), with barycentrics in [0, 1] summing to 1."""
    for src, slot in zip(res["sub_src"], res["sub_slot"]):
        if slot < 0:
            continue
        src_v = clip[faces[src]].astype(np.float64)       # (3, 4)
        b = res["clipped_bary"][slot].astype(np.float64)  # (3 vertices, 3 weights)
        assert np.all(b >= -4 * F64_ULP) and np.all(b <= 1 + 4 * F64_ULP)
        np.testing.assert_allclose(b.sum(axis=1), 1.0, rtol=0, atol=4 * F64_ULP)
        rebuilt = b @ src_v
        scale = np.abs(src_v).max()
        np.testing.assert_allclose(res["clipped_clip"][slot], rebuilt, rtol=0, atol=8 * F64_ULP * scale)


# ----------------------------------------------------------------------------- analytic cases

def test_fully_inside_is_passed_by_index():
    clip = to_clip([(-1, -1, -3), (1, -1, -3), (0, 1, -3)])
    res = run_clip(clip, [(0, 1, 2)])
    assert res["sub_count"].tolist() == [1]
    assert res["clipped_count"].tolist() == [-1]  # needs no clipping
    assert res["sub_src"].tolist() == [0]
    assert res["sub_slot"].tolist() == [-1]


def test_partly_off_screen_inside_guard_band_is_not_clipped():
    # Crosses the x = w frustum side, but stays inside the guard band: no clipping needed.
    clip = to_clip([(-1, -1, -3), (8, -1, -3), (0, 1, -3)])
    assert clip[1, 0] > clip[1, 3]
    res = run_clip(clip, [(0, 1, 2)], gx=10.0, gy=10.0)
    assert res["sub_slot"].tolist() == [-1]


def _check_near_split(eye, expected_subs):
    clip = to_clip(eye)
    faces = np.array([(0, 1, 2)], np.int32)
    res = run_clip(clip, faces)
    assert res["sub_count"].tolist() == [expected_subs]
    assert res["clipped_count"].tolist() == [expected_subs]
    assert res["sub_src"].tolist() == [0] * expected_subs
    assert sorted(res["sub_slot"].tolist()) == list(range(expected_subs))
    w = res["clipped_clip"][:, :, 3].astype(np.float64)
    assert np.all(w >= ZNEAR * (1 - 16 * F64_ULP))
    # Vertices are either original in-front ones or new ones exactly on the near plane.
    src_w = clip[:, 3].astype(np.float64)
    on_near = np.abs(w - ZNEAR) <= 16 * F64_ULP * ZNEAR
    original = (w[..., None] == src_w[src_w > ZNEAR][None, None, :]).any(axis=-1)  # copied
    assert np.all(on_near | original)
    new_vertices = {tuple(v) for v in res["clipped_clip"][on_near].tolist()}
    assert len(new_vertices) == 2  # the two edge / plane intersections
    check_barycentrics(res, clip, faces)
    # The union of the sub-triangles is the visible part.
    subs = sub_triangles_ndc(res, clip, faces)
    areas = [tri_area(t) for t in subs]
    ref = shoelace(visible_polygon_ndc(clip[faces[0]]))
    assert abs(ref) > 0.01
    np.testing.assert_allclose(sum(areas), ref, rtol=1e-12)
    np.testing.assert_allclose(sum(abs(a) for a in areas), abs(ref), rtol=1e-12)
    return res, clip


def test_one_vertex_behind_near_gives_two():
    res, clip = _check_near_split([(-1, -1, -3), (1, -1, -3), (0, 1, 1.0)], 2)
    # The new vertices lie on the triangle's edges from the behind vertex (index 2): each has
    # a zero barycentric for one of the two front vertices.
    b = res["clipped_bary"].reshape(-1, 3)
    w = res["clipped_clip"][:, :, 3].reshape(-1)
    new = b[np.abs(w - ZNEAR) < 1e-6]
    assert np.all(np.min(new[:, :2], axis=1) == 0)  # 0 + s * (0 - 0)
    assert np.all(new[:, 2] > 0)


def test_one_vertex_behind_far_beyond_the_eye():
    _check_near_split([(-1, -1, -3), (1, -1, -3), (0, 1, 500.0)], 2)


def test_two_vertices_behind_near_gives_one():
    _check_near_split([(-1, -1, -3), (1, -1, 2.0), (0, 1, 0.05)], 1)


def test_far_plane_clipping():
    clip = to_clip([(-1, -1, -50), (1, -1, -50), (0, 10, -200)])
    faces = np.array([(0, 1, 2)], np.int32)
    res = run_clip(clip, faces)
    assert res["sub_count"].tolist() == [2]
    w = res["clipped_clip"][:, :, 3]
    assert np.all(w <= ZFAR * (1 + 16 * F64_ULP))
    assert np.sum(np.abs(w - ZFAR) <= 16 * F64_ULP * ZFAR) >= 2
    check_barycentrics(res, clip, faces)
    # An infinite far plane (zfar <= 0) does not clip.
    res_inf = run_clip(clip, faces, zfar=-1.0)
    assert res_inf["sub_slot"].tolist() == [-1]


def test_vertex_on_the_eye_plane():
    # w = 0 at one vertex (a direction at infinity in NDC): the clipped polygon is finite.
    _check_near_split([(-1, -1, -3), (1, -1, -3), (0, 5, 0)], 2)
    _check_near_split([(-1, -1, -3), (1, -1, -3), (-4, 5, 0)], 2)


def test_vertex_at_the_eye_is_edge_on():
    # A triangle through the eye lies in a plane through the eye: it is seen edge-on, and
    # nothing (in particular no NaN from x / w with w = 0) comes out.
    clip = to_clip([(-1, -1, -3), (1, -1, -3), (0, 0, 0)])
    res = run_clip(clip, [(0, 1, 2)])
    assert res["sub_count"].tolist() == [0]


@pytest.mark.parametrize("eye, what", [
    ([(-1, -1, 1), (1, -1, 2), (0, 1, 0.5)], "behind the eye"),
    ([(-1, -1, -0.05), (1, -1, -0.09), (0, 1, -0.01)], "between the eye and the near plane"),
    ([(4, -1, -3), (6, -1, -3), (5, 1, -3)], "right of x = w"),
    ([(-6, -1, -3), (-4, -1, -3), (-5, 1, -3)], "left of x = -w"),
    ([(-1, 4, -3), (1, 4, -3), (0, 6, -3)], "above y = w"),
    ([(-1, -6, -3), (1, -6, -3), (0, -4, -3)], "below y = -w"),
    ([(-1, -1, -150), (1, -1, -150), (0, 1, -150)], "beyond the far plane"),
])
def test_fully_outside_one_plane_gives_zero(eye, what):
    clip = to_clip(eye)
    res = run_clip(clip, [(0, 1, 2)])
    assert res["sub_count"].tolist() == [0], what
    assert len(res["sub_src"]) == 0


def test_beyond_far_kept_with_infinite_far_plane():
    clip = to_clip([(-1, -1, -150), (1, -1, -150), (0, 1, -150)])
    assert run_clip(clip, [(0, 1, 2)], zfar=0.0)["sub_count"].tolist() == [1]


def test_huge_triangle_enclosing_the_guard_band():
    # No vertex inside the guard band, yet the triangle covers all of it.
    gx, gy = 2.0, 1.5
    clip = to_clip([(-300, -300, -3), (300, -300, -3), (0, 300, -3)])
    faces = np.array([(0, 1, 2)], np.int32)
    res = run_clip(clip, faces, gx=gx, gy=gy)
    subs = sub_triangles_ndc(res, clip, faces)
    assert len(subs) >= 2
    np.testing.assert_allclose(sum(tri_area(t) for t in subs), 4 * gx * gy, rtol=1e-13)
    assert np.all(np.abs(subs[..., 0]) <= gx * (1 + 1e-13))
    assert np.all(np.abs(subs[..., 1]) <= gy * (1 + 1e-13))
    check_barycentrics(res, clip, faces)


def test_degenerate_dropped():
    clip = to_clip([(0, 0, -1), (1, 0, -2), (2, 0, -3),     # edge-on: in a plane through the eye
                    (0, 0, -2), (1, 1, -2), (1, 1, -2)])    # two equal vertices
    res = run_clip(clip, [(0, 1, 2), (3, 4, 5)])
    assert res["sub_count"].tolist() == [0, 0]


# ----------------------------------------------------------------------------- culling

def test_back_face_culling_ccw_is_front():
    ccw = [(-1, -1, -3), (1, -1, -3), (0, 1, -3)]   # counter-clockwise in NDC
    cw = [(-1, -1, -3), (0, 1, -3), (1, -1, -3)]
    clip = to_clip(ccw + cw)
    faces = [(0, 1, 2), (3, 4, 5)]
    assert run_clip(clip, faces, cull_back=False)["sub_count"].tolist() == [1, 1]
    res = run_clip(clip, faces, cull_back=True)
    assert res["sub_count"].tolist() == [1, 0]
    assert res["sub_src"].tolist() == [0]


def test_back_face_culling_of_triangles_crossing_the_near_plane():
    # Projecting a vertex behind the eye flips it, so a naive NDC-area test gets these wrong; the
    # visible part's orientation decides.
    rng = np.random.default_rng(11)
    eye = []
    for _ in range(300):
        tri = rng.uniform(-3, 3, size=(3, 3))
        tri[:, 2] = rng.uniform(-4, 2, size=3)
        eye.extend(tri)
    clip = to_clip(eye)
    faces = np.arange(len(eye), dtype=np.int32).reshape(-1, 3)
    keep = run_clip(clip, faces, cull_back=False)
    cull = run_clip(clip, faces, cull_back=True)
    n_front = n_back = 0
    for t in range(len(faces)):
        # The part inside the view frustum (guard band = the screen) decides; triangles outside
        # it may be rejected by their outcodes whatever their orientation.
        ref = shoelace(visible_polygon_ndc(clip[faces[t]], gx=1.0, gy=1.0))
        if abs(ref) < 1e-6:
            continue
        crossing = np.any(clip[faces[t], 3] < ZNEAR) and np.any(clip[faces[t], 3] > ZNEAR)
        assert keep["sub_count"][t] > 0
        if ref > 0:
            assert cull["sub_count"][t] == keep["sub_count"][t], t
            n_front += crossing
        else:
            assert cull["sub_count"][t] == 0, t
            n_back += crossing
    assert n_front > 20 and n_back > 20  # both kinds crossing the near plane were exercised


# ----------------------------------------------------------------------------- random clipping vs the reference

def _random_scene(rng, n, spread, zrange):
    eye = rng.uniform(-spread, spread, size=(n * 3, 3))
    eye[:, 2] = rng.uniform(*zrange, size=n * 3)
    return to_clip(eye), np.arange(n * 3, dtype=np.int32).reshape(-1, 3)


@pytest.mark.parametrize("spread, zrange, gx, gy", [
    (60.0, (-6.0, -0.5), 1.5, 1.2),    # all in front, far beyond a tight guard band
    (8.0, (-6.0, 3.0), 1.5, 1.2),      # crossing the near plane and the guard band
    (200.0, (-150.0, 10.0), 3.0, 2.0),  # near, far and guard planes together
])
def test_union_of_subtriangles_is_the_clipped_polygon(spread, zrange, gx, gy):
    rng = np.random.default_rng(int(spread))
    clip, faces = _random_scene(rng, 150, spread, zrange)
    res = run_clip(clip, faces, gx=gx, gy=gy)
    check_barycentrics(res, clip, faces)
    subs = sub_triangles_ndc(res, clip, faces)
    assert np.all(np.abs(subs[..., 0]) <= gx * (1 + 1e-13))
    assert np.all(np.abs(subs[..., 1]) <= gy * (1 + 1e-13))
    offsets = np.concatenate([[0], np.cumsum(res["sub_count"])])
    n_clipped = n_rejected = 0
    for t in range(len(faces)):
        ref_poly = visible_polygon_ndc(clip[faces[t]], gx=gx, gy=gy)
        ref = shoelace(ref_poly)
        mine = subs[offsets[t]:offsets[t + 1]]
        if abs(ref) < 1e-9:
            continue  # sliver: may or may not survive
        if len(mine) == 0:
            # Dropped: allowed only when nothing of it is inside the view frustum itself (the
            # outcode test rejects triangles entirely beyond one frustum side).
            assert abs(shoelace(visible_polygon_ndc(clip[faces[t]], gx=1.0, gy=1.0))) < 1e-9, t
            n_rejected += 1
            continue
        areas = np.array([tri_area(s) for s in mine])
        # Same area, every sub-triangle with the orientation of the source (no overlapping folds).
        np.testing.assert_allclose(areas.sum(), ref, rtol=1e-11, atol=1e-14)
        np.testing.assert_allclose(np.abs(areas).sum(), abs(ref), rtol=1e-11, atol=1e-14)
        n_clipped += res["clipped_count"][t] > 0
        # Point membership: every sample point inside the reference polygon lies in exactly one
        # sub-triangle, every point outside in none (a margin keeps away from the boundaries).
        pts = rng.uniform([-gx, -gy], [gx, gy], size=(200, 2))
        d_ref = _poly_inside_margin(ref_poly, pts)
        cnt = np.zeros(len(pts), int)
        for s in mine:
            cnt += _tri_inside(s, pts)
        sure_in = d_ref > 1e-4
        sure_out = d_ref < -1e-4
        assert np.all(cnt[sure_in] == 1)
        assert np.all(cnt[sure_out] == 0)
    assert n_clipped > 20


def _poly_inside_margin(poly, pts):
    """Signed distance-like margin of points to a convex polygon of either orientation (> 0 inside)."""
    p = np.asarray(poly, np.float64)
    sign = 1.0 if shoelace(poly) > 0 else -1.0
    best = np.full(len(pts), np.inf)
    for j in range(len(p)):
        a, b = p[j], p[(j + 1) % len(p)]
        e = b - a
        length = np.hypot(*e)
        if length == 0:
            continue
        d = sign * (e[0] * (pts[:, 1] - a[1]) - e[1] * (pts[:, 0] - a[0])) / length
        best = np.minimum(best, d)
    return best


def _tri_inside(t, pts):
    s = np.sign(tri_area(t))
    d = []
    for j in range(3):
        a, b = t[j], t[(j + 1) % 3]
        d.append(s * ((b[0] - a[0]) * (pts[:, 1] - a[1]) - (b[1] - a[1]) * (pts[:, 0] - a[0])))
    return (d[0] >= 0) & (d[1] >= 0) & (d[2] >= 0)


# ----------------------------------------------------------------------------- drawing order and chunks

def test_order_and_chunks():
    rng = np.random.default_rng(5)
    clip, faces = _random_scene(rng, 60, 8.0, (-6.0, 3.0))
    order = rng.permutation(len(faces)).astype(np.int32)
    base = run_clip(clip, faces, order=order, gx=1.5, gy=1.5, n_chunks=1)
    # Sub-triangles appear in drawing order, each source's block contiguous.
    kept = [t for t in order if base["sub_count"][list(order).index(t)] > 0]
    src = base["sub_src"].tolist()
    dedup = [s for i, s in enumerate(src) if i == 0 or src[i - 1] != s]
    assert dedup == kept
    # sub_count is indexed by drawing position, not by triangle.
    ident = run_clip(clip, faces, gx=1.5, gy=1.5)
    np.testing.assert_array_equal(base["sub_count"], ident["sub_count"][order])
    for n_chunks in (3, 8, 60):
        other = run_clip(clip, faces, order=order, gx=1.5, gy=1.5, n_chunks=n_chunks)
        for key in base:
            np.testing.assert_array_equal(other[key], base[key], err_msg=f"{key}, {n_chunks} chunks")
