"""Stability: watertight coverage under random jitter, triangulations and camera poses (hypothesis).

tests/test_accuracy.py::test_watertight_grid checks one fixed jittered grid (two random halves
drawn apart). These tests search over meshes and poses, with three exact detectors:

* planar grid at constant depth: every triangle has the same 1/w at every pixel (bit for bit), so
  the z-buffer (strict test, lower id drawn first) shows the LOWEST id covering a pixel and the
  painter's algorithm (equal centroid depths keep the scene order) the HIGHEST. The two images
  are equal everywhere iff no pixel is covered twice; no pixel -1 iff no hole.
* closed convex mesh, random pose: the coverage of the front faces (cull="back") F and of the
  back faces (the same mesh with reversed winding, cull="back") B are counted exactly per pixel
  (stability_scenes.coverage_count: vertex-disjoint groups drawn one at a time). For any closed
  surface seen from outside, a ray enters as often as it leaves, so F = B at every pixel; the
  top-left rule is a consistent tie-break (it is coverage of the sample point nudged by
  (eps, eps^2)) and snapping moves shared vertices together, so the identity holds exactly for
  the snapped triangles. A hole in one layer (F != B), double coverage (F = 2 on a convex body)
  and a hole in both layers (F = 0 inside the float64 reference silhouette) all fail.
* open height field whose boundary projects outside the screen: F - B = 1 at every pixel (the
  ray enters once more than it leaves), also where the surface folds over itself.
"""
from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import renderer as rd
from reference_renderer import cast, reference_render
from stability_scenes import (SNAP, camera_facing_grid, convex_hull_mesh, coverage_count, height_field,
                              icosphere, interior, screen_disjoint_groups, unlit, vertex_colouring)
from test_accuracy import compare

SETTINGS = dict(deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.differing_executors])


def _ids(verts, faces, cam, W, H, **kw):
    scene = rd.Scene(ambient=(1, 1, 1))
    scene.add(rd.Mesh(verts, faces, material=unlit((1, 1, 1))))
    return rd.render(scene, cam, width=W, height=H, shading="flat", **kw).triangle_id.copy()


@settings(max_examples=25, **SETTINGS)
@given(seed=st.integers(0, 2**32 - 1), cells=st.integers(6, 22), jitter=st.floats(0.0, 0.24),
       degenerate=st.sampled_from([0.0, 0.0, 0.25]), rotation=st.floats(0.0, 2 * math.pi),
       depth=st.sampled_from([1.0, 3.7, 10.0, 123.456]), size=st.sampled_from([(64, 48), (37, 29), (48, 64)]),
       tile=st.sampled_from([8, 16, 64]))
def test_planar_grid_every_pixel_exactly_once(seed, cells, jitter, degenerate, rotation, depth, size, tile):
    """A jittered (up to 0.24 of a cell), randomly triangulated, rotated planar grid facing the
    camera, covering the whole view, with zero-area triangles (a vertex moved exactly onto a
    quad's diagonal) where `degenerate` > 0: z-buffer ids (lowest covering id) == painter ids
    (highest covering id) on every pixel, and no pixel is -1. Exact: 0 pixels may differ (tile
    sizes 8 / 16 / 64 also put tile borders through the grid)."""
    W, H = size
    yfov = math.radians(50)
    rng = np.random.default_rng(seed)
    verts, faces = camera_facing_grid(W, H, yfov, depth, cells, rng, jitter=jitter,
                                      degenerate=degenerate, rotation=rotation)
    if degenerate:
        p2 = verts[faces][:, :, :2]
        area = (p2[:, 1, 0] - p2[:, 0, 0]) * (p2[:, 2, 1] - p2[:, 0, 1]) - (p2[:, 1, 1] - p2[:, 0, 1]) * (p2[:, 2, 0] - p2[:, 0, 0])
        assert np.sum(np.abs(area) <= 1e-9 * np.abs(area).max()) > 0      # zero-area triangles present
    cam = rd.Camera(pose=np.eye(4), yfov=yfov, znear=0.01 * depth, zfar=10 * depth)
    z = _ids(verts, faces, cam, W, H, visibility="zbuffer", tile_size=tile)
    p = _ids(verts, faces, cam, W, H, visibility="painter", cull="back", tile_size=tile)
    holes = z < 0
    assert not holes.any(), f"{holes.sum()} holes, e.g. (j, i) {np.argwhere(holes)[:5].tolist()}"
    twice = z != p
    assert not twice.any(), (f"{twice.sum()} pixels covered by two triangles, e.g. (j, i) "
                             f"{np.argwhere(twice)[:5].tolist()}: ids {z[twice][:5].tolist()} / {p[twice][:5].tolist()}")


def _random_camera(rng_or_params, centre, distance, yfov):
    az, el, roll = rng_or_params
    d = np.array([math.cos(el) * math.sin(az), math.sin(el), math.cos(el) * math.cos(az)])
    eye = centre + distance * d
    # an up vector rolled about the view axis
    ref = np.array([0.0, 1.0, 0.0]) if abs(d[1]) < 0.95 else np.array([1.0, 0.0, 0.0])
    right = np.cross(ref, d)
    right /= np.linalg.norm(right)
    up0 = np.cross(d, right)
    up = math.cos(roll) * up0 + math.sin(roll) * right
    return rd.Camera.look_at(eye=eye, target=centre, up=up, yfov=yfov, znear=0.05, zfar=100.0)


@settings(max_examples=15, **SETTINGS)
@given(seed=st.integers(0, 2**32 - 1), radial=st.floats(0.0, 0.15), az=st.floats(-math.pi, math.pi),
       el=st.floats(-1.5, 1.5), roll=st.floats(-math.pi, math.pi), distance=st.floats(2.3, 6.0),
       offset=st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)))
def test_closed_convex_mesh_front_and_back_layers_cover_once(seed, radial, az, el, roll, distance, offset):
    """A convex hull of a jittered icosphere (162 points, radial jitter up to 15 %, random
    triangulation from the hull), a random camera looking at it (any elevation and roll):

    F == B on every pixel (exact), F <= 1 (no double coverage), F == 1 on every pixel inside the
    float64 ray-cast silhouette by a pixel (no holes), F == 0 outside it by a pixel, and the
    plain z-buffer render with cull="back" shows the counted owner on every covered pixel."""
    W, H = 64, 48
    rng = np.random.default_rng(seed)
    base, _ = icosphere(2)
    tangential = rng.normal(size=base.shape) * 0.03
    pts = (base + tangential) * (1.0 + rng.uniform(-radial, radial, size=(len(base), 1)))
    verts, faces = convex_hull_mesh(pts)
    verts = verts + np.asarray(offset)
    cam = _random_camera((az, el, roll), np.zeros(3), distance, math.radians(50))
    groups = vertex_colouring(faces)
    F, owner = coverage_count(verts, faces, cam, W, H, cull="back", groups=groups)
    B, _ = coverage_count(verts, faces[:, [0, 2, 1]], cam, W, H, cull="back", groups=groups)
    # the float64 silhouette: a ray cast of the eye-space triangles (cull none)
    view = np.linalg.inv(cam.pose)
    eye_tris = (verts[faces] @ view[:3, :3].T) + view[:3, 3]
    ref_cov = cast(eye_tris, cam, W, H)[0] >= 0
    inside, outside = interior(ref_cov), interior(~ref_cov)
    assert inside.sum() > 100
    print(f"\n[convex] {len(faces)} triangles, {len(groups)} groups: F=1 on {int((F == 1).sum())} px, "
          f"F != B on {int((F != B).sum())}, F > 1 on {int((F > 1).sum())}, holes {int((inside & (F != 1)).sum())}")
    bad = F != B
    assert not bad.any(), f"front/back coverage differ on {bad.sum()} px, e.g. (j, i) {np.argwhere(bad)[:5].tolist()}"
    assert F.max() <= 1, f"double coverage on {(F > 1).sum()} px, e.g. {np.argwhere(F > 1)[:5].tolist()}"
    holes = inside & (F != 1)
    assert not holes.any(), f"{holes.sum()} holes inside the silhouette, e.g. {np.argwhere(holes)[:5].tolist()}"
    extra = outside & (F != 0)
    assert not extra.any(), f"{extra.sum()} pixels drawn outside the silhouette: {np.argwhere(extra)[:5].tolist()}"
    full = _ids(verts, faces, cam, W, H, cull="back")
    np.testing.assert_array_equal(full, np.where(F == 1, owner, -1))


def _check_height_field(seed, amplitude, tilt, heading, height):
    """Render the height field case; assert everything; return how many pixels back faces cover."""
    W, H = 48, 40
    rng = np.random.default_rng(seed)
    verts, faces = height_field(40, 60.0, amplitude, rng, frequency=(0.2, 1.0))
    look = np.array([math.sin(tilt) * math.sin(heading), -math.cos(tilt), math.sin(tilt) * math.cos(heading)])
    eye = np.array([0.0, height + amplitude, 0.0])
    cam = rd.Camera.look_at(eye=eye, target=eye + look, up=(math.cos(heading), 0.0, -math.sin(heading)),
                            yfov=math.radians(50), znear=0.05, zfar=200.0)
    groups = screen_disjoint_groups(verts, faces, cam, W, H)
    F, _ = coverage_count(verts, faces, cam, W, H, cull="back", groups=groups)
    B, _ = coverage_count(verts, faces[:, [0, 2, 1]], cam, W, H, cull="back", groups=groups)
    net = F - B
    print(f"\n[height field] {len(groups)} groups; back faces cover {int((B > 0).sum())} px, max F {int(F.max())}")
    assert np.all(net == 1), f"F - B != 1 on {(net != 1).sum()} px, e.g. {np.argwhere(net != 1)[:5].tolist()}"
    scene = rd.Scene(ambient=(0.2, 0.2, 0.2))
    scene.add(rd.Mesh(verts, faces, material=rd.Material(diffuse=(0.7, 0.6, 0.5), specular=(0.2,) * 3, shininess=8)))
    scene.add(rd.DirectionalLight((0.3, -1.0, 0.2), (1, 1, 1)))
    frame = rd.render(scene, cam, width=W, height=H, shading="phong")
    assert np.all(frame.triangle_id >= 0)
    ref = reference_render(scene, cam, W, H, "phong")
    stats = compare(frame, ref, "height field")
    assert stats["depth_ratio"] <= 1.0                       # depth where both see the same triangle
    # Pixels whose ids differ must be edge ties between neighbouring triangles of the surface:
    # adjacent in the mesh, and at the same depth (1e-5 plus the snapping bound of both planes).
    tid, rtid = frame.triangle_id.astype(np.int64), ref["triangle_id"]
    differ = tid != rtid
    assert differ.mean() <= 0.03, f"ids differ on {100 * differ.mean():.2f} % of pixels"
    share = {}
    for t, f in enumerate(faces):
        for v in f:
            share.setdefault(int(v), set()).add(t)
    for j, i in np.argwhere(differ):
        a, b = int(tid[j, i]), int(rtid[j, i])
        assert any(a in share[int(v)] for v in faces[b]), f"pixel ({j}, {i}): triangle {a} drawn, {b} expected, not adjacent"
    d_ref = ref["depth"][differ]
    g = ref["inv_depth_grad"][differ]
    rel = np.abs(frame.depth[differ] - d_ref) / d_ref
    allowed = 1e-5 + 2.02 * d_ref * (np.abs(g[:, 0]) + np.abs(g[:, 1])) * SNAP
    print(f"    {int(differ.sum())} tie pixels, max depth rel err there {rel.max() if rel.size else 0:.2e}")
    assert np.all(rel <= allowed)
    return int((B > 0).sum())


@settings(max_examples=8, **SETTINGS)
@given(seed=st.integers(0, 2**32 - 1), amplitude=st.floats(0.0, 6.0), tilt=st.floats(0.0, 0.6),
       heading=st.floats(-math.pi, math.pi), height=st.floats(2.0, 6.0))
def test_height_field_covers_the_screen_once_net(seed, amplitude, tilt, heading, height):
    """An open 40 x 40 height field over [-60, 60]^2 (relief up to 6 with wavelengths 6-30, so
    oblique views fold it: back faces and self-occlusion), seen from above with a random tilt
    and heading; its boundary projects outside the screen (parts behind the camera are clipped
    away, off screen). F - B == 1 on every pixel (exact; groups here are screen-disjoint, as
    folded front faces overlap), the z-buffer leaves no pixel -1, the visible depth matches the
    float64 reference where the ids agree (1e-5 relative plus the snapping bound, as
    tests/test_accuracy.py), and ids differ on <= 3 % of pixels, each such pixel an edge tie
    between triangles sharing a vertex, at the same depth (the symmetric view amplitude = 0,
    tilt = 0 puts a diagonal exactly through 20 pixel centres: 1.04 %)."""
    _check_height_field(seed, amplitude, tilt, heading, height)


def test_height_field_folded_view_exercises_back_faces():
    """The same checks on a view known to fold (a steep hill seen obliquely): back faces cover
    >= 20 pixels, so F - B == 1 is tested where F = 2 (measured: 50 px)."""
    assert _check_height_field(3, 5.0, 0.6, 0.3, 2.0) >= 20
