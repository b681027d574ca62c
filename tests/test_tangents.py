"""Per-vertex tangents (renderer.tangents) against analytic frames and a slow per-vertex reference."""
from __future__ import annotations

import math

import numpy as np
import pytest

from renderer.normals import vertex_normals
from renderer.tangents import perpendicular_unit, vertex_tangents

TOL = 1e-6  # float32 output: a few ulps of 1


def _unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _rotation(seed):
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _grid(nx=4, ny=3):
    """A planar grid in the local xy plane: local coordinates (n, 2) and CCW faces (normal +z)."""
    x, y = np.meshgrid(np.linspace(-1.0, 1.0, nx + 1), np.linspace(-0.5, 1.0, ny + 1), indexing="ij")
    xy = np.stack([x.ravel(), y.ravel()], axis=1)
    idx = np.arange((nx + 1) * (ny + 1)).reshape(nx + 1, ny + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return xy, faces


def _check_frame(t, normals):
    """Shape, dtype, finite, unit, perpendicular to N, w = +-1."""
    assert t.dtype == np.float32 and t.shape == (len(normals), 4)
    assert np.all(np.isfinite(t))
    xyz = t[:, :3].astype(np.float64)
    np.testing.assert_allclose(np.linalg.norm(xyz, axis=1), 1.0, atol=TOL)
    assert np.abs(np.sum(xyz * normals, axis=1)).max() < TOL
    assert set(np.unique(t[:, 3])) <= {-1.0, 1.0}


# ------------------------------------------------------------------------------------------------
# planes: uv an affine function of position, so dP/du is known exactly


def _affine_plane(seed, mirror_det=False):
    """A rotated, translated planar grid with uv = M xy + c: positions, faces, normals, uvs and the
    exact dP/du, dP/dv (columns of M^-1 carried into 3D)."""
    rng = np.random.default_rng(seed)
    xy, faces = _grid()
    rot = _rotation(seed)
    pos = np.column_stack([xy, np.zeros(len(xy))]) @ rot.T + rng.normal(size=3) * 5
    normals = np.tile(rot[:, 2], (len(xy), 1))
    m = rng.normal(size=(2, 2))
    if (np.linalg.det(m) < 0) != mirror_det:
        m[0] = -m[0]
    uvs = xy @ m.T + rng.normal(size=2)
    inv = np.linalg.inv(m)
    dpdu = rot[:, :2] @ inv[:, 0]
    dpdv = rot[:, :2] @ inv[:, 1]
    return pos, faces, normals, uvs, dpdu, dpdv


@pytest.mark.parametrize("seed", range(6))
def test_affine_plane_gives_dp_du_and_positive_handedness(seed):
    pos, faces, normals, uvs, dpdu, dpdv = _affine_plane(seed)
    t = vertex_tangents(pos, faces, normals, uvs)
    _check_frame(t, normals)
    np.testing.assert_allclose(t[:, :3], np.tile(_unit(dpdu), (len(pos), 1)), atol=TOL)
    assert np.all(t[:, 3] == 1.0)
    # the glTF bitangent cross(N, T) w lies on dP/dv's side of T (T and dP/dv need not be
    # orthogonal for a sheared mapping, their orientation is what w encodes)
    b = np.cross(normals, t[:, :3]) * t[:, 3:]
    assert np.all(b @ dpdv > 0)


@pytest.mark.parametrize("seed", range(4))
def test_orientation_reversing_affine_uv_gives_negative_handedness(seed):
    pos, faces, normals, uvs, dpdu, dpdv = _affine_plane(seed, mirror_det=True)
    t = vertex_tangents(pos, faces, normals, uvs)
    _check_frame(t, normals)
    np.testing.assert_allclose(t[:, :3], np.tile(_unit(dpdu), (len(pos), 1)), atol=TOL)
    assert np.all(t[:, 3] == -1.0)
    b = np.cross(normals, t[:, :3]) * t[:, 3:]
    assert np.all(b @ dpdv > 0)


def test_mirrored_u_flips_the_tangent_and_the_handedness():
    xy, faces = _grid()
    pos = np.column_stack([xy, np.zeros(len(xy))])
    normals = np.tile([0.0, 0.0, 1.0], (len(xy), 1))
    uvs = 0.25 * xy + 0.5  # u along +x, v along +y
    t = vertex_tangents(pos, faces, normals, uvs)
    np.testing.assert_allclose(t[:, :3], np.tile([1.0, 0.0, 0.0], (len(xy), 1)), atol=TOL)
    assert np.all(t[:, 3] == 1.0)
    mirrored = uvs.copy()
    mirrored[:, 0] = 1.0 - mirrored[:, 0]  # dP/du reverses; dP/dv does not
    tm = vertex_tangents(pos, faces, normals, mirrored)
    np.testing.assert_allclose(tm[:, :3], np.tile([-1.0, 0.0, 0.0], (len(xy), 1)), atol=TOL)
    assert np.all(tm[:, 3] == -1.0)
    # both give the same bitangent, +y = dP/dv
    for frame in (t, tm):
        np.testing.assert_allclose(np.cross(normals, frame[:, :3]) * frame[:, 3:],
                                   np.tile([0.0, 1.0, 0.0], (len(xy), 1)), atol=TOL)


def test_normals_against_the_winding_flip_w_so_that_b_stays_dp_dv():
    xy, faces = _grid()
    pos = np.column_stack([xy, np.zeros(len(xy))])
    normals = np.tile([0.0, 0.0, -1.0], (len(xy), 1))
    t = vertex_tangents(pos, faces, normals, xy)
    np.testing.assert_allclose(t[:, :3], np.tile([1.0, 0.0, 0.0], (len(xy), 1)), atol=TOL)
    assert np.all(t[:, 3] == -1.0)
    np.testing.assert_allclose(np.cross(normals, t[:, :3]) * t[:, 3:],
                               np.tile([0.0, 1.0, 0.0], (len(xy), 1)), atol=TOL)


def test_tangent_is_orthogonalised_against_a_tilted_vertex_normal():
    xy, faces = _grid()
    pos = np.column_stack([xy, np.zeros(len(xy))])
    normals = np.tile(_unit([0.3, 0.0, 1.0]), (len(xy), 1))  # tilted towards +x = dP/du
    t = vertex_tangents(pos, faces, normals, xy)
    _check_frame(t, normals)
    expected = _unit(np.array([1.0, 0, 0]) - normals[0] * normals[0, 0])  # Gram-Schmidt of +x
    np.testing.assert_allclose(t[:, :3], np.tile(expected, (len(xy), 1)), atol=TOL)
    assert np.all(t[:, 3] == 1.0)


@pytest.mark.parametrize("scale", [1e-100, 1e-6, 1e6, 1e100])
def test_uv_and_position_scale_do_not_matter(scale):
    pos, faces, normals, uvs, dpdu, _ = _affine_plane(7)
    ref = vertex_tangents(pos, faces, normals, uvs)
    np.testing.assert_array_equal(vertex_tangents(pos, faces, normals, uvs * scale)[:, 3], ref[:, 3])
    np.testing.assert_allclose(vertex_tangents(pos, faces, normals, uvs * scale), ref, atol=TOL)
    np.testing.assert_allclose(vertex_tangents(pos * min(scale, 1e150), faces, normals, uvs), ref, atol=TOL)


# ------------------------------------------------------------------------------------------------
# mirror seams: vertices shared by both UV orientations


def test_straight_mirror_seam_sides_and_tie():
    """u = |x|: the left half is mirrored. Its own vertices get T = -x, w = -1; the right half
    T = +x, w = +1; the seam vertices (x = 0) have equal angle on both sides: the tie goes to the
    positive side. Nothing averages to zero."""
    xy, faces = _grid(nx=4, ny=3)
    pos = np.column_stack([xy, np.zeros(len(xy))])
    normals = np.tile([0.0, 0.0, 1.0], (len(xy), 1))
    uvs = np.column_stack([np.abs(xy[:, 0]), xy[:, 1]])
    t = vertex_tangents(pos, faces, normals, uvs)
    _check_frame(t, normals)
    left, right, seam = xy[:, 0] < -1e-12, xy[:, 0] > 1e-12, np.abs(xy[:, 0]) <= 1e-12
    assert left.sum() and right.sum() and seam.sum()
    np.testing.assert_allclose(t[left, :3], np.tile([-1.0, 0, 0], (left.sum(), 1)), atol=TOL)
    assert np.all(t[left, 3] == -1.0)
    np.testing.assert_allclose(t[right | seam, :3], np.tile([1.0, 0, 0], ((right | seam).sum(), 1)), atol=TOL)
    assert np.all(t[right | seam, 3] == 1.0)


def _fan(pos_angles, neg_ring_uvs):
    """A planar fan around vertex 0 (the origin, uv (0, 0), normal +z). Ring vertices at
    `pos_angles` (degrees, increasing, the last one < 360) carry uv = their xy (identity map);
    between the last and the first of them, ring vertices at evenly spread angles carry the
    given UVs, chosen so that those triangles have negative UV orientation. Returns positions,
    faces, normals, uvs and a boolean per face: positive orientation."""
    pos_angles = list(pos_angles)
    gap = 360.0 - pos_angles[-1] + pos_angles[0]
    k = len(neg_ring_uvs)
    neg_angles = [pos_angles[-1] + gap * (i + 1) / (k + 1) for i in range(k)]
    angles = np.radians(pos_angles + neg_angles)
    ring = np.column_stack([np.cos(angles), np.sin(angles)])
    uv_ring = np.concatenate([ring[:len(pos_angles)], np.asarray(neg_ring_uvs, dtype=np.float64)])
    xy = np.concatenate([[[0.0, 0.0]], ring])
    uvs = np.concatenate([[[0.0, 0.0]], uv_ring])
    ring_ids = list(range(1, len(xy)))
    faces = np.array([[0, ring_ids[i], ring_ids[(i + 1) % len(ring_ids)]] for i in range(len(ring_ids))])
    pos = np.column_stack([xy, np.zeros(len(xy))])
    normals = np.tile([0.0, 0.0, 1.0], (len(xy), 1))
    def cross2(p):  # z of the cross product of a triangle's two edges, (k, 3, 2) -> (k,)
        e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
        return e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]

    det = cross2(uvs[faces])
    geo = cross2(xy[faces])
    assert np.all(geo > 0)  # counter-clockwise, facing +z
    positive = det > 0
    assert positive.sum() == len(pos_angles) - 1 and (~positive).sum() == k + 1  # as designed
    return pos, faces, normals, uvs, positive


def test_seam_vertex_takes_the_positive_majority():
    # positive (identity) triangles cover 200 degrees at the centre, mirrored ones 160
    pos, faces, normals, uvs, positive = _fan([0.0, 100.0, 200.0], [[0.0, 1.0]])
    t = vertex_tangents(pos, faces, normals, uvs)
    _check_frame(t, normals)
    np.testing.assert_allclose(t[0, :3], [1.0, 0.0, 0.0], atol=TOL)  # the identity map's dP/du
    assert t[0, 3] == 1.0


def test_seam_vertex_takes_the_negative_majority():
    # positive triangle covers 120 degrees, mirrored ones 240: the centre gets what the mirrored
    # triangles alone give it
    pos, faces, normals, uvs, positive = _fan([0.0, 120.0], [[0.0, 1.0], [0.5, 0.5]])
    t = vertex_tangents(pos, faces, normals, uvs)
    _check_frame(t, normals)
    alone = vertex_tangents(pos, faces[~positive], normals, uvs)
    np.testing.assert_allclose(t[0], alone[0], atol=TOL)
    assert t[0, 3] == -1.0
    # and the positive triangle alone would have given +x, w = +1
    np.testing.assert_allclose(vertex_tangents(pos, faces[positive], normals, uvs)[0], [1, 0, 0, 1],
                               atol=TOL)


# ------------------------------------------------------------------------------------------------
# a lat-long sphere: u = longitude, v = latitude


def _latlong_sphere(nu, nv):
    """Unit sphere, vertices on a (nu + 1) x (nv + 1) grid (the u = 0 / 1 seam duplicated),
    P = (cos lat cos phi, sin lat, -cos lat sin phi) with phi = 2 pi u, lat = pi (v - 1/2): the
    parametrisation is orientation preserving with outward normals, so T = dP/dphi / |dP/dphi|
    = (-sin phi, 0, -cos phi) and w = +1."""
    u, v = np.meshgrid(np.linspace(0, 1, nu + 1), np.linspace(0, 1, nv + 1), indexing="ij")
    phi, lat = 2 * np.pi * u.ravel(), np.pi * (v.ravel() - 0.5)
    pos = np.column_stack([np.cos(lat) * np.cos(phi), np.sin(lat), -np.cos(lat) * np.sin(phi)])
    idx = np.arange((nu + 1) * (nv + 1)).reshape(nu + 1, nv + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    uvs = np.column_stack([u.ravel(), v.ravel()])
    expected = np.column_stack([-np.sin(phi), np.zeros_like(phi), -np.cos(phi)])
    return pos, faces, uvs, expected, lat


@pytest.mark.parametrize("nu, nv", [(7, 5), (32, 16), (96, 40)])
def test_latlong_sphere_tangent_is_d_dphi(nu, nv):
    pos, faces, uvs, expected, lat = _latlong_sphere(nu, nv)
    normals = pos.copy()  # analytic normals
    t = vertex_tangents(pos, faces, normals, uvs)
    _check_frame(t, normals)
    assert np.all(t[:, 3] == 1.0)
    away = np.abs(lat) < np.radians(89.0)
    inner = away & (uvs[:, 0] > 0) & (uvs[:, 0] < 1)
    # Inside the map every latitude chord is horizontal and the triangles on either side of a
    # meridian balance each other: the result is d/dphi to float32 rounding.
    assert np.abs(t[inner, :3] - expected[inner]).max() < TOL
    # On the u = 0 / 1 seam the vertices are split (as MikkTSpace would split them) and see one
    # side only: the chord direction, half a longitude step off, projected on N (error angle
    # below h/2 with h = 2 pi / nu).
    seam = away & ~inner
    cos = np.sum(t[seam, :3] * expected[seam], axis=1)
    assert np.all(cos > math.cos(math.pi / nu) - TOL)


def test_latlong_sphere_with_computed_normals():
    pos, faces, uvs, expected, lat = _latlong_sphere(64, 32)
    normals = vertex_normals(pos, faces, "angle")
    t = vertex_tangents(pos, faces, normals, uvs)
    _check_frame(t, normals)
    inner = (np.abs(lat) < np.radians(80.0)) & (uvs[:, 0] > 0) & (uvs[:, 0] < 1)
    # the tangent is horizontal by symmetry whatever the normal's small error along the meridian
    assert np.abs(t[inner, :3] - expected[inner]).max() < 1e-3
    assert np.all(t[:, 3] == 1.0)


# ------------------------------------------------------------------------------------------------
# a cube with per-face UVs (24 vertices)

# (outward normal, u axis, v axis) per face, u x v = normal
_CUBE_FACES = [((1, 0, 0), (0, 0, -1), (0, 1, 0)), ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
               ((0, 1, 0), (1, 0, 0), (0, 0, -1)), ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
               ((0, 0, 1), (1, 0, 0), (0, 1, 0)), ((0, 0, -1), (-1, 0, 0), (0, 1, 0))]


def _cube(mirror=()):
    pos, nrm, uvs, faces, t_expected, w_expected = [], [], [], [], [], []
    for k, (n, a, b) in enumerate(_CUBE_FACES):
        n, a, b = map(np.array, (n, a, b))
        assert np.allclose(np.cross(a, b), n)
        base = len(pos)
        for u, v in ((0, 0), (1, 0), (1, 1), (0, 1)):
            pos.append(0.5 * n + (u - 0.5) * a + (v - 0.5) * b)
            nrm.append(n)
            uvs.append((1 - u if k in mirror else u, v))
            t_expected.append(-a if k in mirror else a)
            w_expected.append(-1.0 if k in mirror else 1.0)
        faces += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return (np.array(pos, float), np.array(faces), np.array(nrm, float), np.array(uvs, float),
            np.array(t_expected, float), np.array(w_expected))


@pytest.mark.parametrize("mirror", [(), (0, 3, 5)])
def test_cube_with_per_face_uvs(mirror):
    pos, faces, normals, uvs, t_expected, w_expected = _cube(mirror)
    t = vertex_tangents(pos, faces, normals, uvs)
    _check_frame(t, normals)
    np.testing.assert_allclose(t[:, :3], t_expected, atol=TOL)
    np.testing.assert_array_equal(t[:, 3], w_expected)


# ------------------------------------------------------------------------------------------------
# degenerate input: fallback perpendicular vectors, never NaN


def test_degenerate_uvs_fall_back_to_a_perpendicular_unit_vector():
    rng = np.random.default_rng(3)
    pos = rng.normal(size=(12, 3))
    faces = rng.integers(0, 12, size=(20, 3))
    normals = _unit(rng.normal(size=(12, 3)))
    for uvs in (np.zeros((12, 2)),                                          # one point
                np.column_stack([np.linspace(0, 1, 12), np.linspace(0, 2, 12)]),  # one line
                np.column_stack([rng.random(12), np.full(12, 0.3)])):        # v constant
        t = vertex_tangents(pos, faces, normals, uvs)
        _check_frame(t, normals)
        assert np.all(t[:, 3] == 1.0)
        np.testing.assert_allclose(t[:, :3], perpendicular_unit(normals), atol=TOL)


def test_perpendicular_unit_is_the_least_aligned_axis_made_perpendicular():
    n = np.array([[0, 0, 1], [0, 1, 0], [1, 0, 0], [0.6, 0.8, 0], [0, 0, 0], [np.nan, 0, 1]], float)
    t = perpendicular_unit(n)
    np.testing.assert_allclose(t[:3], [[1, 0, 0], [1, 0, 0], [0, 1, 0]], atol=1e-15)
    np.testing.assert_allclose(t[3], [0, 0, 1], atol=1e-15)
    np.testing.assert_array_equal(t[4:], [[1, 0, 0], [1, 0, 0]])  # zero / non-finite N


def test_unused_vertices_and_empty_faces_get_the_fallback():
    normals = np.array([[0, 0, 1.0], [0, 1.0, 0], [0, 0, 0]])
    t = vertex_tangents(np.zeros((3, 3)), np.zeros((0, 3), int), normals, np.zeros((3, 2)))
    np.testing.assert_array_equal(t, [[1, 0, 0, 1], [1, 0, 0, 1], [1, 0, 0, 1]])
    assert vertex_tangents(np.zeros((0, 3)), np.zeros((0, 3), int), np.zeros((0, 3)),
                           np.zeros((0, 2))).shape == (0, 4)


def test_zero_area_triangles_and_repeated_indices_are_left_out():
    xy, faces = _grid()
    pos = np.column_stack([xy, np.zeros(len(xy))])
    normals = np.tile([0.0, 0.0, 1.0], (len(xy), 1))
    junk = np.array([[0, 0, 1], [3, 3, 3], [0, 1, 1]])
    t = vertex_tangents(pos, np.concatenate([faces, junk]), normals, xy)
    np.testing.assert_allclose(t, np.tile([1.0, 0, 0, 1.0], (len(xy), 1)), atol=TOL)


@pytest.mark.parametrize("seed", range(8))
def test_random_meshes_never_give_nan(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 60))
    pos = rng.normal(size=(n, 3)) * 10.0 ** rng.integers(-3, 4)
    faces = rng.integers(0, n, size=(int(rng.integers(1, 120)), 3))
    normals = rng.normal(size=(n, 3))
    normals[rng.random(n) < 0.1] = 0.0  # a few zero normals
    normals = np.divide(normals, np.linalg.norm(normals, axis=1, keepdims=True),
                        out=np.zeros_like(normals), where=np.linalg.norm(normals, axis=1, keepdims=True) > 0)
    uvs = rng.random((n, 2))
    uvs[rng.random(n) < 0.2] = 0.5  # coincident UVs: degenerate triangles
    pos[rng.random(n) < 0.1] = pos[0]  # coincident positions
    t = vertex_tangents(pos, faces, normals, uvs)
    assert t.dtype == np.float32 and np.all(np.isfinite(t))
    np.testing.assert_allclose(np.linalg.norm(t[:, :3].astype(float), axis=1), 1.0, atol=TOL)
    ok = np.linalg.norm(normals, axis=1) > 0
    assert np.abs(np.sum(t[ok, :3] * normals[ok], axis=1)).max() < TOL
    assert set(np.unique(t[:, 3])) <= {-1.0, 1.0}


def test_nan_and_inf_input_give_finite_output():
    xy, faces = _grid()
    pos = np.column_stack([xy, np.zeros(len(xy))])
    normals = np.tile([0.0, 0.0, 1.0], (len(xy), 1))
    bad_pos, bad_uv, bad_n = pos.copy(), xy.copy(), normals.copy()
    bad_pos[2] = np.nan
    bad_uv[5] = np.inf
    bad_n[7] = np.nan
    t = vertex_tangents(bad_pos, faces, bad_n, bad_uv)
    assert np.all(np.isfinite(t))
    np.testing.assert_allclose(np.linalg.norm(t[:, :3].astype(float), axis=1), 1.0, atol=TOL)
    # vertices whose every triangle is clean keep the exact answer
    dirty = np.unique(faces[np.isin(faces, [2, 5, 7]).any(axis=1)])
    clean = np.setdiff1d(np.arange(len(xy)), dirty)
    np.testing.assert_allclose(t[clean], np.tile([1.0, 0, 0, 1.0], (len(clean), 1)), atol=TOL)


def test_bad_shapes_are_errors():
    with pytest.raises(ValueError):
        vertex_tangents(np.zeros((3, 3)), [[0, 1, 2]], np.zeros((2, 3)), np.zeros((3, 2)))
    with pytest.raises(ValueError):
        vertex_tangents(np.zeros((3, 3)), [[0, 1, 3]], np.zeros((3, 3)), np.zeros((3, 2)))


# ------------------------------------------------------------------------------------------------
# a slow, per-vertex reference of the documented method (Python loops, float64)


def reference_tangents(pos, faces, normals, uvs):
    n = len(pos)
    out = np.zeros((n, 4))
    for v in range(n):
        nv = normals[v] / np.linalg.norm(normals[v])
        groups = {1: [0.0, np.zeros(3), np.zeros(3)], -1: [0.0, np.zeros(3), np.zeros(3)]}
        for face in faces:
            for j in range(3):
                if face[j] != v:
                    continue
                p0, p1, p2 = pos[face]
                (u0, v0), (u1, v1), (u2, v2) = uvs[face]
                e1, e2 = p1 - p0, p2 - p0
                du1, dv1, du2, dv2 = u1 - u0, v1 - v0, u2 - u0, v2 - v0
                det = du1 * dv2 - du2 * dv1
                if abs(det) <= 1e-10 * (abs(du1 * dv2) + abs(du2 * dv1)):
                    continue
                tf = (e1 * dv2 - e2 * dv1) / det
                bf = (e2 * du1 - e1 * du2) / det
                tp = tf - nv * (nv @ tf)
                a = pos[face[(j + 1) % 3]] - pos[v]
                b = pos[face[(j + 2) % 3]] - pos[v]
                a, b = a - nv * (nv @ a), b - nv * (nv @ b)
                if min(np.linalg.norm(tp), np.linalg.norm(a), np.linalg.norm(b)) < 1e-15:
                    continue
                angle = math.acos(max(-1.0, min(1.0, (a @ b) / np.linalg.norm(a) / np.linalg.norm(b))))
                g = groups[1 if det > 0 else -1]
                g[0] += angle
                g[1] += angle * tp / np.linalg.norm(tp)
                g[2] += angle * bf / np.linalg.norm(bf)
        best = None
        for s in (1, -1):  # positive first: it wins ties (up to a relative 1e-9)
            weight, tsum, bsum = groups[s]
            tsum = tsum - nv * (nv @ tsum)
            if (weight > 0 and np.linalg.norm(tsum) > 1e-8 * weight
                    and (best is None or weight > best[0] * (1 + 1e-9))):
                best = (weight, tsum / np.linalg.norm(tsum), bsum, s)
        if best is None:
            out[v] = [*perpendicular_unit(nv[None])[0], 1.0]
        else:
            _, t, bsum, s = best
            d = np.cross(nv, t) @ bsum
            out[v] = [*t, 1.0 if d > 0 else -1.0 if d < 0 else float(s)]
    return out


@pytest.mark.parametrize("seed", range(5))
def test_matches_the_slow_reference_on_bumpy_mirrored_grids(seed):
    rng = np.random.default_rng(seed)
    xy, faces = _grid(nx=6, ny=5)
    pos = np.column_stack([xy, 0.3 * rng.normal(size=len(xy))]) @ _rotation(seed).T
    normals = vertex_normals(pos, faces, "angle")
    # a smooth map, mirrored on part of the grid, plus noise: both orientations and seam vertices
    uvs = np.column_stack([np.abs(xy[:, 0] - 0.2) + 0.2 * xy[:, 1], xy[:, 1]])
    uvs += 0.05 * rng.normal(size=uvs.shape)
    t = vertex_tangents(pos, faces, normals, uvs)
    ref = reference_tangents(pos, faces, normals, uvs)
    np.testing.assert_allclose(t[:, :3], ref[:, :3], atol=1e-6)
    np.testing.assert_array_equal(t[:, 3], ref[:, 3])
    assert (t[:, 3] == -1).any() and (t[:, 3] == 1).any()
