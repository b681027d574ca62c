"""Vertex colours (Mesh(colors=...)) against the independent float64 ray caster.

The colours multiply kd (and the diffuse texture), interpolated with perspective-correct
barycentrics at every shading frequency. The scene is a quad tilted far away from the camera, so
that screen-space (affine) interpolation would be visibly wrong: the test checks that too, so it
can fail.
"""
from __future__ import annotations

import numpy as np
import pytest

import renderer as rd
from reference_renderer import reference_render

W, H = 64, 48
CORNER_COLORS = np.array([[1.0, 0.05, 0.05], [0.05, 1.0, 0.05], [0.05, 0.05, 1.0], [1.0, 1.0, 0.2]])


def _quad_scene(textured=False, alpha_column=False, second_mesh=False, colors=True, lit_only=False):
    # A 4 x 12 quad from z = -1.5 to z = -13.5: strong perspective along its length.
    vertices = np.array([[-2.0, -1.0, -1.5], [2.0, -1.0, -1.5], [2.0, 0.6, -13.5], [-2.0, 0.6, -13.5]])
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    uvs = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    colors = CORNER_COLORS if colors else None
    if alpha_column:
        colors = np.concatenate([colors, np.full((4, 1), 0.5)], axis=1)
    tex = None
    if textured:
        rng = np.random.default_rng(3)
        tex = rd.Texture(rng.random((4, 4, 3)).astype(np.float32) * 0.8 + 0.2, colorspace="linear",
                         wrap="repeat", filter="bilinear")
    # lit_only: diffuse light alone, so that a pixel's colour is kd x its vertex colour x D
    material = rd.Material(ambient=(0.0,) * 3 if lit_only else (0.2, 0.2, 0.2), diffuse=(0.9, 0.8, 0.7),
                           specular=(0.0,) * 3 if lit_only else (0.3, 0.3, 0.3), shininess=20.0,
                           diffuse_texture=tex)
    scene = rd.Scene(ambient=(0.3, 0.3, 0.3), background=(0.1, 0.1, 0.1))
    scene.add(rd.Mesh(vertices, faces, uvs=uvs if textured else None, material=material, colors=colors))
    if second_mesh:  # a mesh without colours beside it: kd alone
        small = np.array([[1.2, 0.4, -3.0], [2.2, 0.4, -3.0], [2.2, 1.4, -3.5]])
        scene.add(rd.Mesh(small, [[0, 1, 2]], material=material))
    scene.add(rd.PointLight(position=(1.0, 3.0, 0.0), intensity=(0.8, 0.8, 0.8)))
    scene.add(rd.DirectionalLight(direction=(0.3, -1.0, -0.4), intensity=(0.5, 0.5, 0.5)))
    return scene


def _camera():
    return rd.Camera(pose=np.eye(4), yfov=np.radians(60.0), znear=0.1)


def _same_triangle_error(frame, ref):
    same = (frame.triangle_id.astype(np.int64) == ref["triangle_id"]) & (ref["triangle_id"] >= 0)
    err = np.abs(frame.color.astype(np.float64) - ref["color"]).max(axis=2)
    return same, err


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_vertex_colors_match_the_ray_caster(shading):
    scene = _quad_scene(second_mesh=True)
    frame = rd.render(scene, _camera(), W, H, shading=shading, aovs=("triangle_id",))
    ref = reference_render(scene, _camera(), W, H, shading=shading, snap_bits=8)
    same, err = _same_triangle_error(frame, ref)
    assert same.mean() > 0.35  # the quad fills much of the frame
    # Same triangle: the same colour to float32 rounding (the reference snaps vertices as the
    # raster does); edge pixels may pick the neighbour.
    assert err[same].max() < 1e-6, err[same].max()
    assert (err <= 1e-3).mean() >= 0.99


def test_vertex_colors_multiply_the_texture():
    scene = _quad_scene(textured=True)
    frame = rd.render(scene, _camera(), W, H, texture_filter="bilinear", aovs=("triangle_id",))
    ref = reference_render(scene, _camera(), W, H, snap_bits=8)
    same, err = _same_triangle_error(frame, ref)
    assert err[same].max() < 1e-6, err[same].max()


def test_vertex_colors_are_perspective_correct():
    """The colour of each pixel is that of the true 3-D barycentrics, and far from the one
    screen-space barycentrics would give: the check above could not pass with affine
    interpolation."""
    scene = _quad_scene(lit_only=True)
    frame = rd.render(scene, _camera(), W, H, aovs=("triangle_id",))
    ref = reference_render(scene, _camera(), W, H, snap_bits=8)
    # Affine interpolation: barycentrics of the pixel centre in the projected triangle.
    mesh = scene.meshes[0][0]
    P = _camera().projection_matrix(W / H)
    clip = np.c_[mesh.vertices, np.ones(4)] @ P.T
    screen = np.c_[(clip[:, 0] / clip[:, 3] + 1) * W / 2, (1 - clip[:, 1] / clip[:, 3]) * H / 2]
    tid = ref["triangle_id"]
    ys, xs = np.nonzero(tid >= 0)
    affine = np.zeros((len(xs), 3))
    perspective = np.zeros((len(xs), 3))
    for k, (x, y) in enumerate(zip(xs, ys)):
        corners = mesh.faces[tid[y, x]]
        a, b, c = screen[corners]
        m = np.array([[b[0] - a[0], c[0] - a[0]], [b[1] - a[1], c[1] - a[1]]])
        l1, l2 = np.linalg.solve(m, np.array([x + 0.5, y + 0.5]) - a)
        affine[k] = np.array([1 - l1 - l2, l1, l2]) @ CORNER_COLORS[corners]
        perspective[k] = ref["barycentric"][y, x] @ CORNER_COLORS[corners]
    assert np.abs(affine - perspective).max() > 0.2  # the scene tells the two apart
    mask = frame.triangle_id[ys, xs] == tid[ys, xs]
    # The colour factor: the frame divided by the same frame without vertex colours.
    base = rd.render(_quad_scene(colors=False, lit_only=True), _camera(), W, H, aovs=())
    lit = base.color[ys, xs] > 0.02  # (a ratio of dimmer float32 values is less exact)
    got = frame.color[ys, xs] / np.maximum(base.color[ys, xs], 1e-3)
    keep = mask[:, None] & lit
    assert keep.mean() > 0.9
    assert np.abs(got - perspective)[keep].max() < 1e-4


def test_msaa_and_ssaa_keep_vertex_colors():
    scene = _quad_scene()
    ref = reference_render(scene, _camera(), W, H, snap_bits=8)
    inside = ref["triangle_id"] >= 0
    for kwargs in (dict(msaa=4), dict(ssaa=2)):
        frame = rd.render(scene, _camera(), W, H, aovs=(), **kwargs)
        err = np.abs(frame.color.astype(np.float64) - ref["color"]).max(axis=2)
        # Inside the quad the colour varies slowly: averaging samples moves it by < 1e-2.
        interior = inside & np.roll(inside, 1, 0) & np.roll(inside, -1, 0) & np.roll(inside, 1, 1) \
            & np.roll(inside, -1, 1)
        assert err[interior].max() < 1e-2, (kwargs, err[interior].max())


def test_colors_shapes():
    v = np.zeros((3, 3))
    m = rd.Mesh(v, [[0, 1, 2]], colors=np.ones((3, 3)))
    assert m.colors.shape == (3, 4) and m.colors.dtype == np.float64
    np.testing.assert_array_equal(m.colors[:, 3], 1.0)
    m = rd.Mesh(v, [[0, 1, 2]], colors=np.full((3, 4), 0.5))
    np.testing.assert_array_equal(m.colors, 0.5)
    with pytest.raises(ValueError, match="colors must have shape"):
        rd.Mesh(v, [[0, 1, 2]], colors=np.ones((2, 3)))
    with pytest.raises(ValueError, match="NaN or Inf"):
        rd.Mesh(v, [[0, 1, 2]], colors=np.full((3, 3), np.nan))
