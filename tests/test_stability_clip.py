"""Stability: triangles crossing the near plane, wholly behind the camera, or spanning ~1e7 pixels.

Each scene is compared with the float64 ray caster (tests/reference_renderer.py) with the
criteria of tests/test_accuracy.py (its compare / assert_matches): linear colour within 1e-3 on
>= 99.5 % of pixels, triangle ids equal on >= 99.5 %, and where both hit the same triangle, eye
depth within 1e-5 relative plus what 1/512-pixel snapping explains. The few pixels allowed to
differ are edge ties (the kernel snaps and applies the top-left rule, the reference casts exact
rays). test_accuracy.py already covers a 1000 x 1000 ground quad and a near-cut grid; here the
geometry is 1e4 times larger (guard-band clipping at 2^20 pixels, int64 edge functions near their
bound), depths span six decades inside one triangle, vertices sit exactly on the near plane, on
the eye plane (w = 0) and at the eye itself, and triangles lie wholly behind the camera.

A two-triangle ground of side 1e5 or 1e7 seen from 1 unit above, and the 1e7 wall, are the
hard cases: they failed while clip space was float32 (see the comment above PARAMS) and pass
with it in float64. Finer tessellations of the same plane (8 x 8 cells, 2 x 2 cells with a far
plane) passed either way.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import renderer as rd
from reference_renderer import reference_render
from stability_scenes import assert_finite, ground_grid
from test_accuracy import assert_matches, compare, kernel_render

W, H = 96, 64


def lit(rgb=(0.6, 0.5, 0.4), shininess=20.0):
    return rd.Material(ambient=(0.05, 0.05, 0.05), diffuse=rgb, specular=(0.3, 0.3, 0.3), shininess=shininess)


def pitched(pitch_deg, eye=(0.0, 0.0, 0.0)):
    a = math.radians(pitch_deg)
    pose = np.eye(4)
    pose[1, 1], pose[1, 2], pose[2, 1], pose[2, 2] = math.cos(a), -math.sin(a), math.sin(a), math.cos(a)
    pose[:3, 3] = eye
    return pose


def huge_ground(cells, half):
    """A ground plane y = -1 of side 2 * half (cells x cells quads, normal +Y), lit by a point
    light near the camera and a directional light: with half = 5e6, triangles of 1e6-1e7 units
    seen from 1 unit above, running far behind the camera and out to the horizon."""
    verts, faces = ground_grid(-1.0, half, cells)
    scene = rd.Scene(ambient=(1, 1, 1), background=(0.05, 0.1, 0.2))
    scene.add(rd.Mesh(verts, np.array(faces), normals=np.tile([0.0, 1.0, 0.0], (len(verts), 1)), material=lit()))
    scene.add(rd.PointLight((0.5, 1.0, -4.0), (8, 8, 8)))
    scene.add(rd.DirectionalLight((0.3, -1.0, -0.2), (0.3, 0.3, 0.3)))
    return scene


def wall_scene(tilted):
    """One triangle ~2e7 units across at depth 10 (~5e7 pixels: guard-band clipped on every side),
    with per-vertex normals; `tilted`: its vertices at depths 0.5, 1e3 and 1e6 instead (1/w varies
    by six decades across one triangle), covering most of the view."""
    if tilted:
        verts = np.array([[0.0, -0.3, -0.5], [4e6, -0.6e6, -1e6], [-3e3, 2e3, -1e3]])
    else:
        verts = np.array([[-1e7, -1e7, -10.0], [1e7, -1e7, -10.0], [0.0, 1e7, -10.0]])
    normals = np.array([[0.3, 0.1, 1.0], [-0.2, 0.3, 1.0], [0.1, -0.3, 1.0]])
    scene = rd.Scene(ambient=(1, 1, 1), background=(0.05, 0.1, 0.2))
    scene.add(rd.Mesh(verts, [[0, 1, 2]], normals=normals, material=lit((0.3, 0.6, 0.5), 40.0)))
    scene.add(rd.PointLight((1.0, 1.0, 0.0), (30, 30, 30)))
    scene.add(rd.DirectionalLight((0.0, 0.0, -1.0), (0.2, 0.2, 0.2)))
    return scene


def near_plane_scene(znear):
    """Triangles crossing the near plane in every way: one vertex behind the camera, two behind,
    a vertex exactly on the near plane, a vertex on the eye plane (w = 0), a vertex at the eye
    itself, and a triangle with two vertices between the eye plane and the near plane."""
    tris = [
        [[0.0, -0.5, 1.0], [-1.0, -0.5, -3.0], [1.0, -0.5, -3.0]],          # floor: 1 vertex behind
        [[-1.5, 0.6, 2.0], [0.0, 0.6, -4.0], [1.5, 0.6, 2.0]],              # ceiling: 2 behind
        [[-1.2, -0.2, -znear], [-0.4, -0.3, -2.0], [-0.8, 0.3, -2.5]],      # a vertex on the near plane
        [[2.0, 0.2, 0.0], [0.9, 0.1, -2.0], [0.8, 0.4, -1.5]],              # a vertex with w = 0
        [[0.0, 0.0, 0.0], [0.3, -0.35, -1.5], [0.5, -0.1, -1.0]],           # a vertex at the eye
        [[-0.3, 0.3, -0.5 * znear], [0.3, 0.3, -0.5 * znear], [0.0, 0.05, -1.2]],   # 2 inside [0, znear]
    ]
    scene = rd.Scene(ambient=(1, 1, 1), background=(0.05, 0.1, 0.2))
    rng = np.random.default_rng(2)
    for k, t in enumerate(tris):
        t = np.array(t)
        n = np.cross(t[1] - t[0], t[2] - t[0])
        scene.add(rd.Mesh(t, [[0, 1, 2]], normals=np.tile(n, (3, 1)) + rng.normal(0, 0.2, (3, 3)),
                          material=lit(tuple(rng.uniform(0.2, 0.9, 3)), 15.0)))
    scene.add(rd.PointLight((0.2, 0.3, 0.5), (3, 3, 3)))
    scene.add(rd.DirectionalLight((0.2, -0.4, -1.0), (0.4, 0.4, 0.4)))
    return scene


CASES = {
    # name: (scene builder, camera pose, znear, zfar)
    "ground 1e7, 2 triangles": (lambda: huge_ground(1, 5e6), pitched(-8.0), 0.05, None),
    "ground 1e5, 2 triangles": (lambda: huge_ground(1, 5e4), pitched(-8.0), 0.05, None),
    "ground 1e7, 8 x 8": (lambda: huge_ground(8, 5e6), pitched(-20.0, (3.0, 0.0, 7.0)), 0.05, None),
    "ground 1e7, far plane 1e4": (lambda: huge_ground(2, 5e6), pitched(-3.0), 0.05, 1e4),
    "wall 1e7 at depth 10": (lambda: wall_scene(False), np.eye(4), 0.1, 100.0),
    "wall, depths 0.5 to 1e6": (lambda: wall_scene(True), np.eye(4), 0.1, None),
    "near plane crossings": (lambda: near_plane_scene(0.1), np.eye(4), 0.1, 50.0),
}

# Fixed (both were float32 once, and these cases failed then): clip-space vertices (a vertex
# 1e7 away off by |v| 2^-24 moved the clipped ground plane's depth by 2e-3 relative) and the
# clipped vertices' barycentrics (2^-24 of a 2e7-unit triangle moved the Phong position by about
# one unit). Both are float64 now (renderer/render.py).
PARAMS = [pytest.param(case, shading, id=f"{case}-{shading}")
          for case in CASES for shading in ("flat", "gouraud", "phong")]


@pytest.mark.parametrize("case, shading", PARAMS)
def test_extreme_clipping_matches_reference(case, shading):
    build, pose, znear, zfar = CASES[case]
    scene = build()
    cam = rd.Camera(pose=pose, yfov=math.radians(60), znear=znear, zfar=zfar)
    frame = kernel_render(scene, cam, W, H, shading)
    assert_finite(frame, case)
    ref = reference_render(scene, cam, W, H, shading)
    stats = compare(frame, ref, f"{case} {shading}")
    assert stats["covered"] > 0.2                         # the geometry is really in view
    assert_matches(stats, f"{case} {shading}")
    drawn = frame.triangle_id >= 0
    assert np.all(frame.depth[drawn] >= np.float32(znear) * (1 - 1e-6))
    if zfar is not None:
        assert np.all(frame.depth[drawn] <= np.float32(zfar) * (1 + 1e-6))


def test_near_plane_scene_draws_every_crossing_triangle():
    """The near-plane scene is not trivially matched: each of its triangles shows on >= 20 pixels
    in both renderers, except the one with a vertex at the eye, which lies in a plane through the
    eye and so is seen exactly edge-on: 0 pixels in both (and no NaN from its w = 0 vertex)."""
    scene = near_plane_scene(0.1)
    cam = rd.Camera(pose=np.eye(4), yfov=math.radians(60), znear=0.1, zfar=50.0)
    frame = kernel_render(scene, cam, W, H, "phong")
    assert_finite(frame, "near plane")
    ref = reference_render(scene, cam, W, H, "phong")
    for t in range(6):
        if t == 4:
            assert (ref["triangle_id"] == t).sum() == 0 and (frame.triangle_id == t).sum() == 0
        else:
            assert (ref["triangle_id"] == t).sum() >= 20, t
            assert (frame.triangle_id == t).sum() >= 20, t


def behind_triangles():
    """Triangles wholly behind the camera: mirror images (z -> -z) of triangles in view (a naive
    division by a negative w would put them on screen), a huge one, one lying in the eye plane
    (w = 0 everywhere), and one between the eye plane and the near plane."""
    front = np.array([[[-0.5, -0.5, -2.0], [0.5, -0.5, -2.0], [0.0, 0.5, -2.0]],
                      [[-1.5, 0.2, -4.0], [-0.2, 0.1, -3.0], [-1.0, 1.2, -5.0]]])
    mirrored = front * np.array([1.0, 1.0, -1.0])
    huge = np.array([[[-1e7, -1e7, 1.0], [1e7, -1e7, 1.0], [0.0, 1e7, 1.0]]])
    eye_plane = np.array([[[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]]])
    thin = np.array([[[-1.0, -1.0, -0.05], [1.0, -1.0, -0.01], [0.0, 1.0, -0.09]]])   # 0 < w < znear
    return front, np.concatenate([mirrored, mirrored[:, ::-1], huge, eye_plane, thin])


@pytest.mark.parametrize("shading", ["flat", "phong"])
@pytest.mark.parametrize("cull", ["none", "back"])
def test_triangles_behind_the_camera_draw_nothing(shading, cull):
    """Alone, the behind-the-camera triangles leave every buffer at the background (0 pixels
    drawn). Listed before two visible triangles, they change nothing: ids are exactly shifted by
    their count and the colour, depth and normal buffers are bit-identical to the visible pair's."""
    front, behind = behind_triangles()
    cam = rd.Camera(pose=np.eye(4), yfov=math.radians(60), znear=0.1, zfar=100.0)
    mat = lit()

    def scene_of(*groups):
        scene = rd.Scene(ambient=(1, 1, 1), background=(0.2, 0.3, 0.4))
        for g in groups:
            scene.add(rd.Mesh(g.reshape(-1, 3), np.arange(3 * len(g)).reshape(-1, 3), material=mat))
        scene.add(rd.PointLight((0.0, 0.0, 1.0), (5, 5, 5)))
        scene.add(rd.PointLight((0.0, 0.0, 3.0), (5, 5, 5)))     # a light behind the camera too
        return scene

    alone = rd.render(scene_of(behind), cam, width=W, height=H, shading=shading, cull=cull)
    assert np.all(alone.triangle_id == -1)
    assert np.all(alone.depth == 0) and np.all(alone.normal == 0)
    assert np.all(alone.color == np.float32([0.2, 0.3, 0.4]))
    a = rd.render(scene_of(front), cam, width=W, height=H, shading=shading, cull=cull)
    a = {k: getattr(a, k).copy() for k in ("color", "depth", "normal", "triangle_id")}
    b = rd.render(scene_of(behind, front), cam, width=W, height=H, shading=shading, cull=cull)
    assert (a["triangle_id"] >= 0).sum() > 300
    np.testing.assert_array_equal(b.triangle_id, np.where(a["triangle_id"] >= 0, a["triangle_id"] + len(behind), -1))
    for name in ("color", "depth", "normal"):
        np.testing.assert_array_equal(getattr(b, name), a[name], err_msg=name)
