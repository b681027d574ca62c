"""kernels.shade (light_sums, shade_vertices, shade_faces) against a float64 numpy Blinn-Phong
written from docs/conventions.md#blinn-phong-shading:

    D = sum I/r² max(0, n·l),   S = sum I/r² max(0, n·h)^p,   L = ka Ia + kd D + ks S

with l and v unit vectors from the point to the light and to the eye (the eye is at the origin:
positions are camera-relative), h = (l + v)/|l + v|; a directional light's light_vec is the unit
vector towards the light and has no falloff (I/r² becomes I).
"""
import math

import numpy as np
import pytest

from renderer.kernels import shade

POINT, DIRECTIONAL, SPOT = 0, 1, 2
LIGHT_FIELDS = 8  # position or direction (3), spot axis (3), cone scale and offset


def light_table(vec3, spots=()):
    """(L, LIGHT_FIELDS) float32 light_vec from (L, 3) positions / directions; `spots` rows
    (axis (3,), inner, outer) for the first lights (layout.LV_*: no cone is scale 0, offset 1)."""
    vec3 = np.asarray(vec3, np.float64)
    out = np.zeros((len(vec3), LIGHT_FIELDS))
    out[:, :3] = vec3
    out[:, 7] = 1.0
    for k, (axis, inner, outer) in enumerate(spots):
        out[k, 3:6] = unit(np.asarray(axis, np.float64))
        scale = 1.0 / max(1e-3, math.cos(inner) - math.cos(outer))
        out[k, 6] = scale
        out[k, 7] = -math.cos(outer) * scale
    return out.astype(np.float32)
# The homogeneous eye of a perspective camera: the origin of the camera-relative positions.
EYE = np.array([0.0, 0.0, 0.0, 1.0])


def reference_sums(p, n, shininess, light_vec, light_rgb, light_kind, view=None):
    """(N, 6) float64 (D rgb, S rgb) at points p (N, 3) with unit normals n (N, 3), seen from the
    origin, or along the constant unit view vector `view` (an orthographic camera's)."""
    p = np.asarray(p, np.float64)
    n = np.asarray(n, np.float64)
    shininess = np.broadcast_to(np.asarray(shininess, np.float64), (len(p),))
    if view is None:
        v = -p / np.linalg.norm(p, axis=1, keepdims=True)
    else:
        v = np.broadcast_to(np.asarray(view, np.float64), p.shape)
    D = np.zeros((len(p), 3))
    S = np.zeros((len(p), 3))
    for lv, rgb, kind in zip(np.asarray(light_vec, np.float64), np.asarray(light_rgb, np.float64), light_kind):
        if kind in (POINT, SPOT):
            d = lv[None, :3] - p
            r2 = np.sum(d * d, axis=1, keepdims=True)
            l = d / np.sqrt(r2)
            att = 1.0 / r2
            if kind == SPOT:  # the table's own cone: clamp(cos(axis, -l) scale + offset)²
                c = np.clip(-(l @ lv[3:6]) * lv[6] + lv[7], 0.0, 1.0)
                att = att * (c * c)[:, None]
        else:
            # light_vec holds the unit vector towards the light (kernels.shade): used as given.
            # (Renormalising its float32 value changes |l| by ~6e-8, which p = 1e4 turns into
            # a 1e-4 relative change of the highlight: that is the input's precision, not the
            # kernel's.)
            l = np.broadcast_to(lv[:3], p.shape)
            att = np.ones((len(p), 1))
        h = l + v
        h = h / np.linalg.norm(h, axis=1, keepdims=True)
        ndl = np.maximum(0.0, np.sum(n * l, axis=1, keepdims=True))
        ndh = np.maximum(0.0, np.sum(n * h, axis=1, keepdims=True))
        D += att * ndl * rgb
        S += att * ndh ** shininess[:, None] * rgb
    return np.concatenate([D, S], axis=1)


def unit(x):
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def random_lights(rng, n_point=3, n_dir=2):
    vec = np.concatenate([rng.uniform(-8, 8, size=(n_point, 3)), unit(rng.normal(size=(n_dir, 3)))])
    rgb = rng.uniform(0.1, 50.0, size=(n_point + n_dir, 3))
    kind = np.array([POINT] * n_point + [DIRECTIONAL] * n_dir, np.int32)
    perm = rng.permutation(len(kind))  # mixed order
    return light_table(vec[perm]), rgb[perm].astype(np.float32), kind[perm]


def random_surface(rng, n):
    p = rng.uniform(-5, 5, size=(n, 3))
    p[:, 2] -= 8.0
    # Normals biased towards the eye so that both lit and unlit, highlight and no highlight occur.
    nrm = unit(unit(-p) + rng.normal(size=(n, 3)) * 0.8)
    return p.astype(np.float32), nrm.astype(np.float32)


def kernel_light_sums(p, n, shininess, lv, lrgb, lkind):
    out = np.empty((len(p), 6))
    for i in range(len(p)):
        out[i] = shade.light_sums(float(p[i, 0]), float(p[i, 1]), float(p[i, 2]), float(n[i, 0]),
                                  float(n[i, 1]), float(n[i, 2]), float(shininess), lv, lrgb, lkind, EYE)
    return out


def assert_sums_close(got, ref, rtol, what=""):
    # Relative to each channel's own magnitude (S can be tiny at high shininess: compare with a
    # floor of rtol times the largest value of that quantity, so float noise near 0 is not amplified).
    floor = rtol * np.max(np.abs(ref), axis=0, keepdims=True) * 1e-3 + 1e-300
    err = np.abs(got - ref) / np.maximum(np.abs(ref), floor)
    worst = np.unravel_index(np.argmax(err), err.shape)
    assert err.max() <= rtol, f"{what}: worst rel err {err.max():.3e} at {worst}: got {got[worst]!r}, ref {ref[worst]!r}"


# Tolerance for the diffuse sums and low-exponent highlights; see test_high_shininess_precision.
RTOL = 1e-6


@pytest.mark.parametrize("shininess", [0.0, 1.0, 2.0])
def test_light_sums_random(shininess):
    rng = np.random.default_rng(int(shininess) + 1)
    lv, lrgb, lkind = random_lights(rng)
    p, n = random_surface(rng, 400)
    got = kernel_light_sums(p, n, shininess, lv, lrgb, lkind)
    ref = reference_sums(p, n, shininess, lv, lrgb, lkind)
    assert_sums_close(got[:, :3], ref[:, :3], RTOL, "diffuse")
    assert_sums_close(got[:, 3:], ref[:, 3:], RTOL, "specular")
    assert np.all(np.isfinite(got))


def _highlight_inputs(shininess):
    """Random points and lights with half the normals near the half vectors of the first light,
    so that highlights are non-zero even at p = 1e4."""
    rng = np.random.default_rng(int(shininess))
    lv, lrgb, lkind = random_lights(rng)
    p, n = random_surface(rng, 400)
    l0 = lv[0, :3].astype(np.float64)
    l0 = unit(l0[None] - p) if lkind[0] == POINT else np.broadcast_to(l0, p.shape)
    h = unit(l0 + unit(-p.astype(np.float64)))
    spread = 0.3 / math.sqrt(max(shininess, 1.0))
    n[::2] = unit(h[::2] + rng.normal(size=h[::2].shape) * spread).astype(np.float32)
    return p, n, lv, lrgb, lkind


def _highlight_case(shininess):
    p, n, lv, lrgb, lkind = _highlight_inputs(shininess)
    got = kernel_light_sums(p, n, shininess, lv, lrgb, lkind)
    ref = reference_sums(p, n, shininess, lv, lrgb, lkind)
    assert np.sum(ref[:, 3] > 1e-3 * ref[:, 3].max()) > 50
    return got, ref


@pytest.mark.parametrize("shininess", [20.0, 150.0, 1e4])
def test_high_shininess_precision(shininess):
    """rtol 1e-6 against float64 at p = 20, the Spot material's p = 150 and an extreme p = 1e4.
    (Rounding n.h to float32 before pow, as an earlier version did, fails this: the base's
    relative error 2^-24 is multiplied by p, 9e-6 at p = 150 and 6e-4 at p = 1e4.)"""
    got, ref = _highlight_case(shininess)
    assert_sums_close(got[:, :3], ref[:, :3], RTOL, "diffuse")
    assert_sums_close(got[:, 3:], ref[:, 3:], RTOL, "specular")


def test_single_point_light_analytic():
    # Point (0, 0, -2) facing the eye, light at the eye: n·l = 1, h = v = l, r = 2.
    lv = light_table([[0, 0, 0]])
    lrgb = np.array([[4.0, 8.0, 12.0]], np.float32)
    lkind = np.array([POINT], np.int32)
    d = shade.light_sums(0.0, 0.0, -2.0, 0.0, 0.0, 1.0, 50.0, lv, lrgb, lkind, EYE)
    np.testing.assert_allclose(d, [1.0, 2.0, 3.0, 1.0, 2.0, 3.0], rtol=1e-12)
    # Tilt the normal 60 degrees: n·l = 1/2, n·h = 1/2 (h = l), p = 3 -> 1/8.
    c, s = 0.5, math.sqrt(3) / 2
    d = shade.light_sums(0.0, 0.0, -2.0, s, 0.0, c, 3.0, lv, lrgb, lkind, EYE)
    np.testing.assert_allclose(d, [0.5, 1.0, 1.5, 0.125, 0.25, 0.375], rtol=1e-6)


def test_directional_light_has_no_falloff_and_points_towards_the_light():
    lv = light_table([[0, 1, 0]])     # towards the light: straight up
    lrgb = np.array([[2.0, 2.0, 2.0]], np.float32)
    lkind = np.array([DIRECTIONAL], np.int32)
    for dist in (1.0, 1000.0):
        up = shade.light_sums(0.0, 0.0, -dist, 0.0, 1.0, 0.0, 1.0, lv, lrgb, lkind, EYE)
        down = shade.light_sums(0.0, 0.0, -dist, 0.0, -1.0, 0.0, 1.0, lv, lrgb, lkind, EYE)
        np.testing.assert_allclose(up[:3], [2.0, 2.0, 2.0], rtol=1e-12)
        assert down[:3] == (0.0, 0.0, 0.0)
        # h = normalize(up + towards the eye (+z)): n·h = 1/sqrt(2)
        np.testing.assert_allclose(up[3:], [2.0 / math.sqrt(2)] * 3, rtol=1e-6)
        assert down[3:] == (0.0, 0.0, 0.0)


def test_shininess_zero_is_max_power_zero():
    # max(0, n·h)^0 = 1 even where n·h <= 0 (0^0 = 1): the specular sum is I/r² for every light.
    lv = light_table([[0, 0, 5.0], [1, 0, 0]])  # a point light behind the surface
    lrgb = np.array([[1.0, 2.0, 3.0], [0.5, 0.5, 0.5]], np.float32)
    lkind = np.array([POINT, DIRECTIONAL], np.int32)
    d = shade.light_sums(0.0, 0.0, -5.0, 0.0, 0.0, -1.0, 0.0, lv, lrgb, lkind, EYE)
    np.testing.assert_allclose(d[3:], np.array([1.0, 2.0, 3.0]) / 100.0 + 0.5, rtol=1e-6)


def test_light_at_the_point_is_finite():
    lv = light_table([[1.0, 2.0, -3.0], [0, 0, 10]])
    lrgb = np.array([[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]], np.float32)
    lkind = np.array([POINT, POINT], np.int32)
    for shininess in (0.0, 1.0, 150.0, 1e4):
        d = shade.light_sums(1.0, 2.0, -3.0, 0.0, 0.0, 1.0, shininess, lv, lrgb, lkind, EYE)
        assert np.all(np.isfinite(d)), (shininess, d)
        assert min(d) >= 0.0
        # The point at the eye (v undefined) too.
        d = shade.light_sums(0.0, 0.0, 0.0, 0.0, 0.0, 1.0, shininess, lv, lrgb, lkind, EYE)
        assert np.all(np.isfinite(d)), (shininess, d)


def _materials(rng, q):
    m = np.zeros((q, 10), np.float32)
    m[:, :9] = rng.uniform(0, 1, size=(q, 9))
    m[:, 9] = [0.0, 1.0, 30.0, 150.0][:q]
    return m


def test_shade_vertices_matches_reference_with_per_vertex_materials():
    rng = np.random.default_rng(21)
    lv, lrgb, lkind = random_lights(rng)
    p, n = random_surface(rng, 300)
    materials = _materials(rng, 4)
    vmat = rng.integers(0, 4, size=300).astype(np.int32)
    out = np.full((300, 6), np.nan, np.float32)
    shade.shade_vertices(p, n, vmat, materials, lv, lrgb, lkind, EYE, out)
    ref = reference_sums(p, n, materials[vmat, 9], lv, lrgb, lkind)
    # float32 output: compare at float32 precision.
    assert_sums_close(out.astype(np.float64), ref, 2e-6, "shade_vertices")


def test_shade_faces_at_centroid_with_face_normal_and_material():
    rng = np.random.default_rng(22)
    lv, lrgb, lkind = random_lights(rng)
    pos, _ = random_surface(rng, 90)
    faces = rng.permutation(90).reshape(-1, 3).astype(np.int32)
    # Face normals deliberately unrelated to the geometry: the kernel must use the given ones.
    fn = unit(rng.normal(size=(30, 3)) + np.array([0, 0, 1.5])).astype(np.float32)
    materials = _materials(rng, 4)
    fmat = rng.integers(0, 4, size=30).astype(np.int32)
    out = np.full((30, 6), np.nan, np.float32)
    shade.shade_faces(pos, faces, fn, fmat, materials, lv, lrgb, lkind, EYE, out)
    centroid = pos[faces].astype(np.float64).mean(axis=1)
    ref = reference_sums(centroid, fn, materials[fmat, 9], lv, lrgb, lkind)
    assert_sums_close(out.astype(np.float64), ref, 2e-6, "shade_faces")


# ----------------------------------------------------------------------------- per-pixel (Phong) span version

def kernel_span_sums(p, n, shininess, lv, lrgb, lkind, width=None, specular=True, eye=None):
    """shade.light_sums_span on one span holding the points (in a wider scratch, as tiles uses it)."""
    count = len(p)
    width = width or count + 5
    F = np.full((shade.N_FIELDS, width), np.nan)
    F[shade.F_PX, :count] = p[:, 0]; F[shade.F_PY, :count] = p[:, 1]; F[shade.F_PZ, :count] = p[:, 2]
    F[shade.F_NX, :count] = n[:, 0]; F[shade.F_NY, :count] = n[:, 1]; F[shade.F_NZ, :count] = n[:, 2]
    F[shade.F_SHIN, :count] = shininess
    scratch_i = np.zeros(width, np.int64)
    eye = EYE if eye is None else eye
    shade.light_sums_span(count, F, lv, lrgb, lkind, eye, scratch_i, specular)
    rows = [shade.F_DR, shade.F_DG, shade.F_DB, shade.F_SR, shade.F_SG, shade.F_SB]
    return F[rows, :count].T.copy()


def test_light_sums_span_without_specular_has_the_same_diffuse_and_zero_specular():
    p, n, lv, lrgb, lkind = _highlight_inputs(20.0)
    args = (p.astype(np.float64), n.astype(np.float64), 20.0, lv, lrgb, lkind)
    full = kernel_span_sums(*args)
    diffuse_only = kernel_span_sums(*args, specular=False)
    np.testing.assert_array_equal(diffuse_only[:, :3], full[:, :3])
    np.testing.assert_array_equal(diffuse_only[:, 3:], 0.0)
    assert full[:, 3:].max() > 0.1  # the inputs do have highlights


@pytest.mark.parametrize("shininess", [0.0, 1.0, 2.0, 20.0, 150.0, 1e4])
def test_light_sums_span_matches_reference(shininess):
    p, n, lv, lrgb, lkind = _highlight_inputs(shininess)
    got = kernel_span_sums(p.astype(np.float64), n.astype(np.float64), shininess, lv, lrgb, lkind)
    ref = reference_sums(p, n, shininess, lv, lrgb, lkind)
    assert_sums_close(got[:, :3], ref[:, :3], RTOL, "span diffuse")
    assert_sums_close(got[:, 3:], ref[:, 3:], RTOL, "span specular")


def test_light_sums_span_mixed_shininess_and_degenerate_points():
    rng = np.random.default_rng(31)
    lv, lrgb, lkind = random_lights(rng)
    p, n = random_surface(rng, 64)
    p = p.astype(np.float64)
    n = n.astype(np.float64)
    shin = np.array([0.0, 1.0, 150.0, 1e4] * 16)
    # A point exactly at a point light, and one at the eye: finite results.
    point_light = int(np.nonzero(lkind == POINT)[0][0])
    p[5] = lv[point_light, :3]
    p[6] = 0.0
    got = kernel_span_sums(p, n, shin, lv, lrgb, lkind)
    assert np.all(np.isfinite(got)) and np.all(got >= 0)
    ok = np.ones(64, bool)
    ok[[5, 6]] = False
    ref = reference_sums(p[ok], n[ok], shin[ok], lv, lrgb, lkind)
    assert_sums_close(got[ok][:, :3], ref[:, :3], RTOL, "span diffuse")
    assert_sums_close(got[ok][:, 3:], ref[:, 3:], RTOL, "span specular")
    # The scalar version gives the same at the regular points.
    scalar = np.array([shade.light_sums(*p[i], *n[i], shin[i], lv, lrgb, lkind, EYE) for i in range(64)])
    np.testing.assert_allclose(got[ok], scalar[ok], rtol=1e-9, atol=0)


# ----------------------------------------------------------------------------- orthographic view vector

@pytest.mark.parametrize("shininess", [1.0, 20.0, 150.0])
def test_orthographic_eye_gives_the_constant_view_vector(shininess):
    """eye = (b, 0), a point at infinity: every view vector is b, in the scalar and the span
    versions and in Gouraud's and flat shading's kernels; the perspective reference differs."""
    p, n, lv, lrgb, lkind = _highlight_inputs(shininess)
    back = unit(np.array([0.3, -0.2, 1.0]))
    eye = np.append(back, 0.0)
    ref = reference_sums(p, n, shininess, lv, lrgb, lkind, view=back)
    span = kernel_span_sums(p.astype(np.float64), n.astype(np.float64), shininess, lv, lrgb, lkind,
                            eye=eye)
    assert_sums_close(span[:, :3], ref[:, :3], RTOL, "ortho span diffuse")
    assert_sums_close(span[:, 3:], ref[:, 3:], RTOL, "ortho span specular")
    scalar = np.array([shade.light_sums(*map(float, p[i]), *map(float, n[i]), shininess, lv, lrgb,
                                        lkind, eye) for i in range(len(p))])
    assert_sums_close(scalar, ref, RTOL, "ortho scalar")
    materials = np.zeros((1, 10), np.float32)
    materials[0, 9] = shininess
    out = np.full((len(p), 6), np.nan, np.float32)
    shade.shade_vertices(p.astype(np.float32), n.astype(np.float32), np.zeros(len(p), np.int32),
                         materials, lv, lrgb, lkind, eye, out)
    assert_sums_close(out.astype(np.float64), reference_sums(p.astype(np.float32), n.astype(np.float32),
                                                             shininess, lv, lrgb, lkind, view=back),
                      2e-5, "ortho shade_vertices")
    # The test can fail: the view vector from the origin gives other highlights.
    persp = reference_sums(p, n, shininess, lv, lrgb, lkind)
    assert np.abs(persp[:, 3:] - ref[:, 3:]).max() > 100 * RTOL * np.abs(ref[:, 3:]).max()


# ----------------------------------------------------------------------------- spot lights

def _spot_case(rng, n=400):
    """Points all around a spot light's cone edges, two spots among other lights."""
    p, nrm = random_surface(rng, n)
    vec = np.concatenate([rng.uniform(-2, 2, size=(2, 3)) + [0, 0, -4], rng.uniform(-8, 8, size=(1, 3)),
                          unit(rng.normal(size=(1, 3)))])
    centre = p.astype(np.float64).mean(axis=0)
    spots = [(centre - vec[0], 0.2, 0.5), (centre - vec[1] + [1, 0, 0], 0.0, 0.3)]
    lv = light_table(vec, spots)
    lrgb = rng.uniform(0.5, 20.0, size=(4, 3)).astype(np.float32)
    lkind = np.array([SPOT, SPOT, POINT, DIRECTIONAL], np.int32)
    return p, nrm, lv, lrgb, lkind


def test_spot_lights_scalar_span_vertices_and_faces():
    rng = np.random.default_rng(31)
    p, nrm, lv, lrgb, lkind = _spot_case(rng)
    for shininess in (0.0, 2.0, 40.0):
        ref = reference_sums(p, nrm, shininess, lv, lrgb, lkind)
        assert_sums_close(kernel_light_sums(p, nrm, shininess, lv, lrgb, lkind), ref, RTOL, "scalar")
        assert_sums_close(kernel_span_sums(p, nrm, shininess, lv, lrgb, lkind), ref, RTOL, "span")
    materials = _materials(rng, 4)
    vmat = rng.integers(0, 4, size=len(p)).astype(np.int32)
    out = np.full((len(p), 6), np.nan, np.float32)
    shade.shade_vertices(p, nrm, vmat, materials, lv, lrgb, lkind, EYE, out)
    ref = reference_sums(p, nrm, materials[vmat, 9], lv, lrgb, lkind)
    assert_sums_close(out.astype(np.float64), ref, 2e-6, "shade_vertices")
    # the cones cut: some points are outside both, some inside the inner cone
    to_light = unit(lv[0, :3].astype(np.float64) - p)
    cos_angle = -(to_light @ lv[0, 3:6].astype(np.float64))
    assert (cos_angle < math.cos(0.5)).any() and (cos_angle > math.cos(0.2)).any()


def test_spot_cone_analytic():
    """On the axis: full intensity; at the outer cone and beyond: none; halfway in cos between
    the cones: 1/4 (the falloff is squared)."""
    inner, outer = 0.3, 0.6
    lv = light_table([[0, 0, 0]], [((0, 0, -1), inner, outer)])
    lrgb = np.array([[1.0, 1.0, 1.0]], np.float32)
    lkind = np.array([SPOT], np.int32)

    def diffuse_at(angle):  # a point at distance 1 at `angle` off the axis, facing the light
        x, z = math.sin(angle), -math.cos(angle)
        return shade.light_sums(x, 0.0, z, -x, 0.0, -z, 1.0, lv, lrgb, lkind, EYE)[0]

    assert diffuse_at(0.0) == pytest.approx(1.0, rel=1e-6)
    assert diffuse_at(inner * 0.9) == pytest.approx(1.0, rel=1e-6)
    assert diffuse_at(outer) == pytest.approx(0.0, abs=1e-6)
    assert diffuse_at(outer + 0.1) == 0.0
    mid = math.acos((math.cos(inner) + math.cos(outer)) / 2)
    assert diffuse_at(mid) == pytest.approx(0.25, rel=1e-5)
