"""Displacement mapping (renderer/displacement.py) against analytic references: a sphere under a
constant height, a zero map, a plane under a linear ramp, the tessellation's counts and
watertightness, the seam rule, the memory limit, the cache, and the silhouette of a displaced
sphere in a rendered frame."""
import math
import tracemalloc
import warnings

import numpy as np
import pytest
import trimesh

import renderer as rd
from renderer.displacement import (TessellationLimitWarning, displace, sample_height,
                                   tessellate)
from renderer.normals import vertex_normals
from texture_reference import CLAMP, MIRROR, REPEAT, bilinear

WRAP_NAMES = {REPEAT: "repeat", CLAMP: "clamp", MIRROR: "mirror"}


# ---------------------------------------------------------------------------------------------
# meshes and maps

def height_texture(values, wrap="repeat"):
    """A linear data texture from a (H, W) array given with row 0 at v = 0 (texels' layout)."""
    values = np.asarray(values, np.float32)
    return rd.Texture(values[::-1].copy(), colorspace="linear", wrap=wrap)


def latlong_uv(p):
    d = p / np.linalg.norm(p, axis=1, keepdims=True)
    return np.stack([0.5 + np.arctan2(d[:, 0], -d[:, 2]) / (2 * np.pi),
                     0.5 + np.arcsin(np.clip(d[:, 1], -1.0, 1.0)) / np.pi], axis=1)


def unit_icosphere(subdivisions=3, texture=None, scale=0.25, normals=True):
    ico = trimesh.creation.icosphere(subdivisions=subdivisions)
    v = np.array(ico.vertices, dtype=np.float64)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    material = rd.Material(displacement_texture=texture, displacement_scale=scale)
    return rd.Mesh(v, ico.faces, normals=v if normals else None, uvs=latlong_uv(v),
                   material=material, name="ico")


def grid_plane(n=8, uv_of=None, texture=None, scale=0.5):
    """(n + 1)^2 vertices on [-1, 1]^2 in the XY plane, normals +Z, CCW seen from +Z."""
    x, y = np.meshgrid(np.linspace(-1, 1, n + 1), np.linspace(-1, 1, n + 1))
    v = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    uv = uv_of(v) if uv_of is not None else (v[:, :2] + 1) / 2
    normals = np.tile([0.0, 0.0, 1.0], (len(v), 1))
    material = rd.Material(displacement_texture=texture, displacement_scale=scale)
    return rd.Mesh(v, faces, normals=normals, uvs=uv, material=material, name="plane")


def octahedron():
    v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    faces = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
                      [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    return v, faces


def edge_lengths(mesh):
    e = mesh.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    return np.linalg.norm(mesh.vertices[e[:, 1]] - mesh.vertices[e[:, 0]], axis=1)


def edge_face_counts(faces):
    """How many faces use each undirected edge."""
    e = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    return np.unique(e, axis=0, return_counts=True)[1]


def weld(vertices, faces):
    """Faces re-indexed by distinct position."""
    _, inverse = np.unique(vertices + 0.0, axis=0, return_inverse=True)
    return inverse.reshape(-1)[faces]


def volume(vertices, faces):
    p = vertices[faces]
    return np.sum(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2]))) / 6.0


# ---------------------------------------------------------------------------------------------
# the height sampler

@pytest.mark.parametrize("ws", [REPEAT, CLAMP, MIRROR])
@pytest.mark.parametrize("wt", [REPEAT, CLAMP, MIRROR])
def test_sample_height_matches_the_exact_bilinear_reference(ws, wt):
    rng = np.random.default_rng(7 + 3 * ws + wt)
    img = rng.random((5, 7, 3)).astype(np.float32)  # rows bottom-up, as texels
    tex = rd.Texture(img[::-1].copy(), colorspace="linear", wrap=(WRAP_NAMES[ws], WRAP_NAMES[wt]))
    assert np.array_equal(tex.texels, img)
    uv = rng.uniform(-2.5, 3.5, size=(300, 2))
    uv[:20] = np.round(uv[:20] * 14) / 14  # on texel edges and centres
    got = sample_height(tex, uv)
    want = np.array([bilinear(img, ws, wt, u, v)[0] for u, v in uv])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_sample_height_constant_map_is_exact():
    tex = height_texture(np.full((8, 8), 0.7))
    uv = np.random.default_rng(1).uniform(-5, 5, size=(1000, 2))
    assert np.all(sample_height(tex, uv) == np.float64(np.float32(0.7)))


# ---------------------------------------------------------------------------------------------
# sphere under a constant height

def test_constant_height_sphere_without_tessellation_lies_on_radius_one_plus_s():
    s = 0.25
    mesh = unit_icosphere(3, height_texture(np.ones((4, 4))), scale=s)
    out = displace(mesh, target_edge=10.0)  # above every edge: nothing is split
    assert len(out.faces) == len(mesh.faces)
    radius = np.linalg.norm(out.vertices, axis=1)
    assert np.max(np.abs(radius - (1 + s))) < 1e-12
    # Recomputed normals: those of the icosphere scaled by 1 + s, radial within the icosphere's
    # own deviation of its smooth normals from the sphere's.
    cos = np.sum(out.normals * out.vertices, axis=1) / radius
    assert np.all(cos > math.cos(0.01))  # icosphere(3)'s smooth normals: 6.7e-3 rad at worst
    np.testing.assert_allclose(out.normals, vertex_normals(mesh.vertices, mesh.faces), atol=1e-12)


def test_constant_height_sphere_tessellated_moves_every_vertex_by_s_along_its_normal():
    s = 0.25
    mesh = unit_icosphere(3, height_texture(np.ones((4, 4))), scale=s)
    target = 0.05
    out = displace(mesh, target_edge=target)
    flat = tessellate(mesh, target_edge=target)
    assert np.array_equal(out.faces, flat.faces) and len(out.faces) == 1280 * 16
    # The input vertices lie on the sphere of radius 1 + s; every vertex, old or new, moved by
    # exactly s along the direction of its undisplaced position (the normals are positions).
    r0 = np.linalg.norm(flat.vertices, axis=1)
    r1 = np.linalg.norm(out.vertices, axis=1)
    assert np.max(np.abs(r1[:len(mesh.vertices)] - (1 + s))) < 1e-12
    assert np.max(np.abs(r1 - (r0 + s))) < 1e-12
    np.testing.assert_allclose(out.vertices / r1[:, None], flat.vertices / r0[:, None],
                               rtol=0, atol=1e-12)
    # New vertices lie on the flat facets, inside the sphere by at most the facets' sagitta.
    assert np.all(r1 <= 1 + s + 1e-12) and np.min(r1) > 1 + s - 0.01
    # Normals of the displaced surface: radial within the tilt of the input facets, which the
    # tessellated surface inherits (flat splits, then displacement along the sphere's normal).
    cos = np.sum(out.normals * out.vertices, axis=1) / r1
    p = mesh.vertices[mesh.faces]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    facet_tilt = np.max(np.arccos(np.clip(np.einsum("fj,fcj->fc", fn, p), -1, 1)))
    angle = np.arccos(np.clip(cos, -1, 1))
    # At an input vertex the displacement scales the facets' tangential extent by 1 + s and
    # keeps their radial one, so a facet's tilt alpha becomes atan(tan(alpha) / (1 + s)).
    assert np.max(angle) < math.atan(math.tan(facet_tilt) / (1 + s))  # 0.033 < 0.076 rad


def test_zero_map_only_tessellates():
    mesh = unit_icosphere(2, height_texture(np.zeros((16, 16))), scale=0.5)
    out = displace(mesh, target_edge=0.1)
    flat = tessellate(mesh, target_edge=0.1)
    assert len(out.faces) > len(mesh.faces)
    assert np.array_equal(out.vertices, flat.vertices)
    assert np.array_equal(out.vertices[:len(mesh.vertices)], mesh.vertices)
    assert np.array_equal(out.faces, flat.faces) and np.array_equal(out.uvs, flat.uvs)


def test_missing_normals_are_computed_smooth_and_welded():
    s = 0.1
    mesh = unit_icosphere(2, height_texture(np.ones((4, 4))), scale=s, normals=False)
    out = displace(mesh, target_edge=10.0)
    n = vertex_normals(mesh.vertices, mesh.faces)
    np.testing.assert_allclose(out.vertices, mesh.vertices + s * n, rtol=0, atol=1e-14)


# ---------------------------------------------------------------------------------------------
# plane under a linear ramp

@pytest.mark.parametrize("s", [0.5, -1.5])
def test_ramp_plane_gives_z_equal_s_u_and_the_analytic_normal(s):
    W = 64
    # h = u at the texel centres ((k + 0.5) / W, exact in float32): bilinear filtering
    # reproduces h = u exactly for u in [0.5 / W, 1 - 0.5 / W].
    ramp = np.tile((np.arange(W) + 0.5) / W, (8, 1))
    tex = height_texture(ramp, wrap="clamp")
    mesh = grid_plane(8, uv_of=lambda v: np.stack([0.25 + 0.25 * (v[:, 0] + 1),
                                                   0.3 + 0.2 * (v[:, 1] + 1)], 1),
                      texture=tex, scale=s)
    out = displace(mesh, target_edge=0.1)
    assert len(out.faces) > 4 * len(mesh.faces)
    u = out.uvs[:, 0]
    flat = tessellate(mesh, target_edge=0.1)
    np.testing.assert_allclose(out.uvs[:, 0], 0.25 + 0.25 * (flat.vertices[:, 0] + 1), atol=1e-15)
    assert np.array_equal(out.vertices[:, :2], flat.vertices[:, :2])  # moved along +Z only
    np.testing.assert_allclose(out.vertices[:, 2], s * u, rtol=0, atol=1e-15)
    # z = s u(x) with du/dx = 0.25, du/dy = 0: n = normalize(-s du/dx, -s du/dy, 1).
    expected = np.array([-s * 0.25, 0.0, 1.0]) / math.hypot(s * 0.25, 1.0)
    np.testing.assert_allclose(out.normals, np.broadcast_to(expected, out.normals.shape),
                               rtol=0, atol=1e-13)
    assert out.tangents is None


# ---------------------------------------------------------------------------------------------
# tessellation

@pytest.mark.parametrize("levels", [1, 2, 3])
def test_equal_edges_refine_as_uniform_one_to_four_subdivision(levels):
    v, faces = octahedron()
    mesh = rd.Mesh(v, faces)
    edge = math.sqrt(2.0)
    out = tessellate(mesh, target_edge=0.75 * edge / 2 ** (levels - 1))
    assert len(out.faces) == 8 * 4 ** levels
    assert len(out.vertices) == 6 + 12 * (4 ** levels - 1) // 3  # V - E + F = 2 on a sphere
    np.testing.assert_allclose(edge_lengths(out), edge / 2 ** levels, rtol=1e-12)
    assert set(edge_face_counts(out.faces).tolist()) == {2}
    ico = trimesh.creation.icosphere(subdivisions=0)
    out = tessellate(rd.Mesh(ico.vertices, ico.faces), target_edge=0.75 * ico.edges_unique_length.max()
                     / 2 ** (levels - 1))
    assert len(out.faces) == 20 * 4 ** levels


@pytest.mark.parametrize("target", [0.9, 0.3, 0.08])
def test_adaptive_refinement_is_watertight_and_below_the_target(target):
    # An ellipsoid of mixed edge lengths: only the long edges are split.
    ico = trimesh.creation.icosphere(subdivisions=1)
    v = np.array(ico.vertices) * [3.0, 1.0, 0.4]
    mesh = rd.Mesh(v, ico.faces, normals=ico.vertex_normals)
    out = tessellate(mesh, target_edge=target)
    lengths = edge_lengths(out)
    assert lengths.max() < target
    assert lengths.max() >= target / 2  # not refined further than the rule asks
    assert set(edge_face_counts(out.faces).tolist()) == {2}  # closed: no T-junction
    # The surface is unchanged (flat splits): same area, same volume, same orientation.
    assert volume(out.vertices, out.faces) == pytest.approx(volume(v, ico.faces), rel=1e-12)
    # Fewer triangles than uniform subdivision to the same target would make.
    uniform_levels = max(0, math.floor(math.log2(edge_lengths(mesh).max() / target)) + 1)
    assert len(out.faces) <= len(mesh.faces) * 4 ** uniform_levels
    # Interpolated attributes stay on the input's faces: normals are unit.
    np.testing.assert_allclose(np.linalg.norm(out.normals, axis=1), 1.0, atol=1e-12)


def test_tangents_and_uvs_are_interpolated_linearly():
    v, faces = octahedron()
    uv = v[:, :2] * 0.5 + 0.5
    tangents = np.concatenate([np.tile([1.0, 0, 0], (6, 1)), np.ones((6, 1))], axis=1)
    mesh = rd.Mesh(v, faces, uvs=uv, tangents=tangents)
    out = tessellate(mesh, target_edge=0.5)
    # uv is linear in position on this mesh (uv = xy / 2 + 1/2), so it must stay so.
    np.testing.assert_allclose(out.uvs, out.vertices[:, :2] * 0.5 + 0.5, atol=1e-15)
    np.testing.assert_allclose(out.tangents[:, :3], np.tile([1.0, 0, 0], (len(out.vertices), 1)))
    assert np.all(out.tangents[:, 3] == 1.0)


def test_default_target_is_one_texel_along_the_surface():
    # Plane [-1, 1]^2 with uv = (xy + 1) / 2 on a W x H map: one texel is 2 / W along x and
    # 2 / H along y; the target is the smaller.
    for W, H in ((32, 32), (32, 8), (8, 16)):
        tex = height_texture(np.zeros((H, W)))
        mesh = grid_plane(2, texture=tex)
        out = displace(mesh)
        texel = 2.0 / max(W, H)
        lengths = edge_lengths(out)
        assert lengths.max() < texel and lengths.max() >= texel / 2
        # No edge spans a whole texel, whatever its direction.
        e = out.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
        duv = out.uvs[e[:, 1]] - out.uvs[e[:, 0]]
        assert np.max(np.hypot(duv[:, 0] * W, duv[:, 1] * H)) < 1.0


def test_default_target_with_anisotropic_uvs_resolves_every_direction():
    # A sheared, stretched UV mapping: the edges' own ratios overestimate the texel length in
    # the finest direction; no edge of the result may span a texel.
    W = H = 16
    tex = height_texture(np.zeros((H, W)))
    mesh = grid_plane(3, uv_of=lambda v: np.stack([0.3 * v[:, 0] + 0.9 * v[:, 1], 0.1 * v[:, 1]], 1),
                      texture=tex)
    out = displace(mesh)
    e = out.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    duv = out.uvs[e[:, 1]] - out.uvs[e[:, 0]]
    span = np.hypot(duv[:, 0] * W, duv[:, 1] * H)
    assert span.max() < 1.0 and span.max() > 0.25


def test_default_target_on_a_uv_sphere_with_rounded_poles_terminates():
    # A lat-long grid sphere: seam column and pole rows duplicated, and the pole vertices apart
    # by rounding only (cos(pi / 2) = 6e-17): the fan triangles of the poles are degenerate and
    # must not ask for endless splits.
    nu, nv, size = 16, 8, 32
    U, V = np.meshgrid(np.linspace(0, 1, nu + 1), np.linspace(0, 1, nv + 1))
    lat, lon = (V - 0.5) * np.pi, (U - 0.5) * 2 * np.pi
    p = np.stack([np.cos(lat) * np.sin(lon), np.sin(lat), -np.cos(lat) * np.cos(lon)], -1)
    p = p.reshape(-1, 3)
    assert np.ptp(p[:nu + 1], axis=0).max() > 0  # the south pole's vertices differ, barely
    idx = np.arange(p.shape[0]).reshape(nv + 1, nu + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    faces = np.concatenate([np.stack([a, c, b], 1), np.stack([a, d, c], 1)])
    uv = np.stack([U.ravel(), V.ravel()], 1)
    tex = height_texture(np.zeros((size, size)))
    mesh = rd.Mesh(p, faces, normals=p, uvs=uv, material=rd.Material(displacement_texture=tex))
    with warnings.catch_warnings():
        warnings.simplefilter("error", TessellationLimitWarning)
        out = displace(mesh)
    assert len(faces) < len(out.faces) < 200_000
    e = out.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    duv = out.uvs[e[:, 1]] - out.uvs[e[:, 0]]
    span = np.hypot(duv[:, 0] * size, duv[:, 1] * size)
    y = np.abs(out.vertices[:, 1])
    ring = math.cos(math.pi / nv) - 1e-9  # off the pole fans every edge is within a texel
    assert span[(y[e[:, 0]] < ring) & (y[e[:, 1]] < ring)].max() < 1.0


def test_seams_split_alike_on_both_sides_and_do_not_crack_under_equal_heights():
    # A cube with one set of vertices per face (24 vertices, UV seams on all 12 edges), smooth
    # normals shared across the seams, and a different UV scale per face, so that the default
    # per-triangle targets differ across every seam.
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    verts, uvs, faces = [], [], []
    for k, q in enumerate(quads):
        base = len(verts)
        scale = 0.1 + 0.15 * k
        for c, (a, b) in zip(q, ((0, 0), (1, 0), (1, 1), (0, 1))):
            verts.append(corners[c])
            uvs.append((0.05 + scale * a, 0.05 + scale * b * 0.7))
        faces += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    verts = np.array(verts)
    tex = height_texture(np.full((16, 16), 1.0))
    s = 0.2
    mesh = rd.Mesh(verts, faces, normals=verts / math.sqrt(3), uvs=uvs,
                   material=rd.Material(displacement_texture=tex, displacement_scale=s))
    assert volume(verts, np.array(faces)) == pytest.approx(8.0)
    out = displace(mesh)
    assert len(out.faces) > 100
    # Welded by position, the displaced surface is closed: every edge of one side of a seam
    # has its twin on the other side, so neither a T-junction nor a crack opened.
    welded = weld(out.vertices, out.faces)
    assert set(edge_face_counts(welded).tolist()) == {2}
    # Twins (same position) have the same recomputed normal: normals are welded.
    _, first, inverse = np.unique(out.vertices, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    assert len(first) < len(out.vertices)
    np.testing.assert_array_equal(out.normals, out.normals[first][inverse])


def test_seams_with_different_heights_crack_as_documented():
    # Two faces of a cube meeting at the edge x = 1, z = 0, mapped to different parts of a map
    # whose height is 0 on the left half and 1 on the right: the seam opens by the scale.
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                  [1, 0, 0], [1, 0, -1], [1, 1, -1], [1, 1, 0]], float)
    faces = [(0, 1, 2), (0, 2, 3), (4, 5, 6), (4, 6, 7)]
    uv = [(0.0, 0), (0.3, 0), (0.3, 1), (0.0, 1), (0.7, 0), (1, 0), (1, 1), (0.7, 1)]
    tex = height_texture(np.tile(np.r_[np.zeros(8), np.ones(8)], (4, 1)), wrap="clamp")
    n = np.tile([1.0, 0, 1], (8, 1)) / math.sqrt(2)
    mesh = rd.Mesh(v, faces, normals=n, uvs=uv,
                   material=rd.Material(displacement_texture=tex, displacement_scale=0.1))
    out = displace(mesh, target_edge=0.3)
    flat = tessellate(mesh, target_edge=0.3)
    seam = (flat.vertices[:, 0] == 1.0) & (flat.vertices[:, 2] == 0.0)
    left = seam & (flat.uvs[:, 0] == 0.3)
    right = seam & (flat.uvs[:, 0] == 0.7)
    assert left.sum() == right.sum() == 5 and left.sum() + right.sum() == seam.sum()
    # Both sides were split alike: the same positions before displacement...
    assert np.array_equal(np.sort(flat.vertices[left, 1]), np.sort(flat.vertices[right, 1]))
    # ...and apart by h * s along the normal after it.
    moved = np.linalg.norm(out.vertices - flat.vertices, axis=1)
    np.testing.assert_allclose(moved[left], 0.0, atol=1e-15)
    np.testing.assert_allclose(moved[right], 0.1, atol=1e-15)


# ---------------------------------------------------------------------------------------------
# the memory limit

def test_limit_falls_back_to_the_finest_level_within_it_with_a_one_line_warning():
    # (How long the fallback takes is measured in bench/test_bench_loading.py.)
    mesh = unit_icosphere(3, height_texture(np.ones((4, 4))))
    with pytest.warns(TessellationLimitWarning) as record:
        out = displace(mesh, target_edge=1e-6, max_triangles=20_000)
    assert len(out.faces) == 1280 * 4  # one more level (20480) would exceed the limit
    message = str(record[0].message)
    assert "\n" not in message and "max_triangles=20000" in message and "5120 triangles" in message
    needed = float(message.split("needs about ")[1].split(" triangles")[0])
    assert needed == pytest.approx(1280 * 4 ** 18, rel=0.2)  # edges ~ 0.16 ~ 2^17 * 1e-6
    assert record[0].filename == __file__
    # Displacement still applies to the coarser mesh.
    assert np.max(np.abs(np.linalg.norm(out.vertices[:len(mesh.vertices)], axis=1) - 1.25)) < 1e-12
    # The fallback is cached: the next frame neither recomputes nor warns again.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert displace(mesh, target_edge=1e-6, max_triangles=20_000) is out


def test_limit_as_an_error_and_bounded_memory():
    mesh = unit_icosphere(1, height_texture(np.ones((4, 4))))
    with warnings.catch_warnings():
        warnings.simplefilter("error", TessellationLimitWarning)
        with pytest.raises(TessellationLimitWarning, match="max_triangles=1000"):
            displace(mesh, target_edge=1e-9, max_triangles=1000)
    tracemalloc.start()
    try:
        with pytest.warns(TessellationLimitWarning):
            out = displace(mesh, target_edge=1e-12, max_triangles=300_000)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(out.faces) == 80 * 4 ** 5  # 327_680 would exceed the limit
    assert peak < 1000 * 300_000  # bounded by the limit: under 1 kB per allowed triangle
    # An input already over the limit is displaced as it is.
    with pytest.warns(TessellationLimitWarning):
        out = displace(mesh, target_edge=0.01, max_triangles=10)
    assert len(out.faces) == 80


def test_bad_arguments_are_rejected():
    mesh = unit_icosphere(0, height_texture(np.ones((4, 4))))
    for bad in (0.0, -1.0, math.inf, math.nan, "1"):
        with pytest.raises(ValueError, match="target_edge"):
            displace(mesh, target_edge=bad)
    for bad in (0, -5, 2.5, True):
        with pytest.raises(ValueError, match="max_triangles"):
            displace(mesh, max_triangles=bad)


# ---------------------------------------------------------------------------------------------
# caching and the meshes left alone

def test_results_are_cached_per_texture_scale_and_target():
    tex = height_texture(np.full((8, 8), 0.5))
    mesh = unit_icosphere(1, tex, scale=0.1)
    first = displace(mesh, target_edge=0.3)
    assert displace(mesh, target_edge=0.3) is first
    assert first.material is mesh.material and first.name == mesh.name and first.tangents is None
    assert displace(first) is first  # a displaced mesh is not displaced again
    mesh.material.displacement_scale = 0.2
    second = displace(mesh, target_edge=0.3)
    assert second is not first
    np.testing.assert_allclose(np.linalg.norm(second.vertices[:len(mesh.vertices)], axis=1), 1.1)
    assert displace(mesh, target_edge=0.2) is not second
    mesh.material.displacement_scale = 0.1
    assert displace(mesh, target_edge=0.3) is first
    mesh.material.displacement_texture = height_texture(np.full((8, 8), 0.5))
    assert displace(mesh, target_edge=0.3) is not first


def test_meshes_without_displacement_are_returned_untouched():
    plain = unit_icosphere(1, None)
    assert displace(plain) is plain
    assert vars(plain).keys() == vars(unit_icosphere(1, None)).keys()  # nothing stored on it
    zero = unit_icosphere(1, height_texture(np.ones((4, 4))), scale=0.0)
    assert displace(zero) is zero
    ico = trimesh.creation.icosphere(subdivisions=1)
    no_uv = rd.Mesh(ico.vertices, ico.faces,
                    material=rd.Material(displacement_texture=height_texture(np.ones((4, 4)))))
    assert displace(no_uv) is no_uv


def test_icosphere_on_a_256_map_at_a_two_texel_target():
    """icosphere(3), a 2-texel target at the equator of a 256 x 256 map: two levels finer, 20480
    triangles. Its time is measured in bench/test_bench_loading.py."""
    tex = height_texture(np.random.default_rng(3).random((256, 256)))
    mesh = unit_icosphere(3, tex, scale=0.05)
    out = displace(mesh, target_edge=2 * 2 * math.pi / 256)
    assert len(out.faces) == 20480


# ---------------------------------------------------------------------------------------------
# the silhouette of a displaced sphere

def test_displaced_sphere_renders_with_the_silhouette_of_the_larger_sphere():
    s = 0.3
    mesh = unit_icosphere(3, height_texture(np.ones((4, 4))), scale=s)
    W = H = 160
    d = 5.0
    yfov = math.radians(40.0)
    camera = rd.Camera.look_at(eye=(0, 0, d), target=(0, 0, 0), yfov=yfov, znear=0.1, zfar=50)
    j, i = np.mgrid[0:H, 0:W]
    x = (2 * (i + 0.5) / W - 1) * (W / H)
    y = 1 - 2 * (j + 0.5) / H
    r_pixel = np.hypot(x, y) * H / 2  # pixels from the image centre, in the image plane
    plain = unit_icosphere(3, None)  # no displacement map: drawn as it is
    # The render driver displaces a mesh whose material has a map (with the default target).
    for shape, R, edge in ((displace(mesh, target_edge=0.05), 1 + s, 0.05), (mesh, 1 + s, 0.05),
                           (plain, 1.0, 0.16)):
        scene = rd.Scene()
        scene.add(shape)
        scene.add(rd.DirectionalLight(direction=(0, 0, -1)))
        frame = rd.render(scene, camera, W, H)
        covered = frame.triangle_id >= 0
        r_disc = math.tan(math.asin(R / d)) / math.tan(yfov / 2) * H / 2
        inside = r_pixel < r_disc
        differ = covered != inside
        assert np.all(np.abs(r_pixel[differ] - r_disc) <= 1.0)
        assert differ.sum() < 0.02 * inside.sum()
        # The other sphere's disc does not fit: the test sees the displacement.
        r_other = math.tan(math.asin((1.0 if R > 1 else 1 + s) / d)) / math.tan(yfov / 2) * H / 2
        assert np.sum(covered != (r_pixel < r_other)) > 20 * differ.sum() + 100
