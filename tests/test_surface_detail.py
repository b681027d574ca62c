"""Bump and normal mapping through the whole pipeline, against analytic normals and shading.

A screen-filling quad faces the camera (normal +Z), with uv = ((x + 1) / 2, (y + 1) / 2) so that
T = dP/du = +X and B = dP/dv = +Y; one unit directional light, kd only, so that a pixel's colour
is exactly max(0, n·l) for its shading normal n, which frame.normal also reports.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import renderer as rd

SIZE = 48


def quad_scene(material, tangents=((1.0, 0.0, 0.0, 1.0),) * 4, light=(0.0, 0.0, -1.0)):
    vertices = np.array([[-1.0, -1.0, -1.0], [1.0, -1.0, -1.0], [1.0, 1.0, -1.0], [-1.0, 1.0, -1.0]])
    uvs = (vertices[:, :2] + 1.0) / 2.0
    scene = rd.Scene()
    scene.add(rd.Mesh(vertices, [[0, 1, 2], [0, 2, 3]], normals=np.tile([0.0, 0.0, 1.0], (4, 1)),
                      uvs=uvs, tangents=None if tangents is None else np.array(tangents, float),
                      material=material))
    scene.add(rd.DirectionalLight(direction=light, intensity=(1, 1, 1)))
    camera = rd.Camera(yfov=math.radians(90), znear=0.5, zfar=2)
    return scene, camera


def plain(**maps):
    return rd.Material(ambient=(0, 0, 0), diffuse=(1, 1, 1), specular=(0, 0, 0), shininess=1, **maps)


def data_texture(values, filter="bilinear"):
    """A linear (data) texture from an (H, W) or (H, W, 3) array given with row 0 at v = 0."""
    arr = np.asarray(values, np.float32)
    if arr.ndim == 2:
        arr = np.repeat(arr[:, :, None], 3, axis=2)
    return rd.Texture(arr[::-1], colorspace="linear", wrap="clamp", filter=filter)


def render(scene, camera, shading="phong"):
    return rd.render(scene, camera, SIZE, SIZE, shading=shading)


LIGHT = np.array([0.3, -0.2, -1.0])


def test_constant_height_map_changes_nothing():
    reference = render(*quad_scene(plain(), light=LIGHT))
    bumped = render(*quad_scene(plain(bump_texture=data_texture(np.full((16, 16), 0.7)),
                                      bump_scale=5.0), light=LIGHT))
    # Bilinear weights of a constant sum to it up to rounding: differences of 1e-16 remain.
    np.testing.assert_allclose(bumped.color, reference.color, rtol=0, atol=1e-12)
    np.testing.assert_allclose(bumped.normal, reference.normal, rtol=0, atol=1e-12)


@pytest.mark.parametrize("slope, scale", [(0.5, 1.0), (2.0, 3.0), (-1.0, 2.0)])
def test_linear_height_ramp_tilts_the_normal_by_the_analytic_angle(slope, scale):
    # h = slope * u sampled at texel centres: bilinear reproduces it exactly, so one texel apart
    # h(u + 1) - h(u) = slope / W, dp/du = scale * slope / W and n = normalize(-dp/du, 0, 1).
    W = 32
    h = slope * (np.arange(W) + 0.5) / W
    tex = data_texture(np.tile(h, (8, 1)))
    frame = render(*quad_scene(plain(bump_texture=tex, bump_scale=scale)))
    dpdu = scale * slope / W
    expected = np.array([-dpdu, 0.0, 1.0]) / math.hypot(dpdu, 1.0)
    # Away from the outer half texels, where clamping flattens h (u < 0.5 / W, u > 1 - 1.5 / W).
    inner = frame.normal[:, 2: SIZE - SIZE // 16 - 2]
    np.testing.assert_allclose(inner.reshape(-1, 3), np.broadcast_to(expected, (inner.size // 3, 3)),
                               rtol=0, atol=2e-6)
    tilt = math.degrees(math.acos(inner[SIZE // 2, SIZE // 4, 2]))  # a pixel inside
    assert tilt == pytest.approx(math.degrees(math.atan(abs(dpdu))), abs=1e-3)


# Minified and trilinear, the frame's default: the gather and the maps then take trilinear's level
# of detail themselves and call trilinear directly (renderer/kernels/surface_detail.py). Both maps
# are on in both tests, one of them flat (which changes nothing, as the tests above show), so
# that the two share one kernel variant.
FLAT_NORMALS = np.tile([0.5, 0.5, 1.0], (8, 8, 1))


def test_minified_trilinear_height_ramp_tilts_the_normal_by_the_analytic_angle():
    # 256 texels over 48 pixels: levels 2 and 3 are read. A box-filtered pyramid of a linear
    # ramp is the same ramp, which bilinear interpolation reproduces on every level, and the
    # bump map's finite difference is one base texel: the same analytic normal as magnified.
    W, slope, scale = 256, 2.0, 3.0
    h = slope * (np.arange(W) + 0.5) / W
    tex = data_texture(np.tile(h, (8, 1)), filter="trilinear")
    material = plain(bump_texture=tex, bump_scale=scale,
                     normal_texture=data_texture(FLAT_NORMALS, filter="trilinear"))
    frame = render(*quad_scene(material))
    dpdu = scale * slope / W
    expected = np.array([-dpdu, 0.0, 1.0]) / math.hypot(dpdu, 1.0)
    inner = frame.normal[:, 2: SIZE - SIZE // 16 - 2]  # clear of level 3's clamped half texels
    np.testing.assert_allclose(inner.reshape(-1, 3), np.broadcast_to(expected, (inner.size // 3, 3)),
                               rtol=0, atol=2e-6)


def test_minified_trilinear_normal_map_gives_the_analytic_shading():
    # Columns alternate between two normals, 128 texels over 48 pixels: levels 1 and 2 are
    # read, where every texel is the mean of the two (the base level would show stripes).
    t1 = np.array([0.3, -0.4, 0.8]) / np.linalg.norm([0.3, -0.4, 0.8])
    t2 = np.array([-0.2, 0.1, 0.9]) / np.linalg.norm([-0.2, 0.1, 0.9])
    columns = np.where((np.arange(128) % 2 == 0)[None, :, None], (t1 + 1) / 2, (t2 + 1) / 2)
    tex = data_texture(np.repeat(columns, 128, axis=0), filter="trilinear")
    material = plain(normal_texture=tex, bump_texture=data_texture(np.full((8, 8), 0.3),
                                                                   filter="trilinear"))
    frame = render(*quad_scene(material, light=LIGHT))
    mean = (t1 + t2) / 2  # the filtered texel, decoded
    n = mean / np.linalg.norm(mean)
    l = -LIGHT / np.linalg.norm(LIGHT)
    drawn = frame.triangle_id >= 0
    assert drawn.all()
    np.testing.assert_allclose(frame.normal[drawn], np.broadcast_to(n, (drawn.sum(), 3)), atol=2e-6)
    np.testing.assert_allclose(frame.color[drawn], max(0.0, float(n @ l)), atol=2e-6)


def test_flat_normal_map_changes_nothing():
    reference = render(*quad_scene(plain(), light=LIGHT))
    flat_map = data_texture(np.tile([0.5, 0.5, 1.0], (8, 8, 1)))
    mapped = render(*quad_scene(plain(normal_texture=flat_map, normal_scale=2.0), light=LIGHT))
    np.testing.assert_allclose(mapped.color, reference.color, rtol=0, atol=1e-7)
    np.testing.assert_allclose(mapped.normal, reference.normal, rtol=0, atol=1e-7)


@pytest.mark.parametrize("handedness, scale", [(1.0, 1.0), (-1.0, 1.0), (1.0, 0.5)])
def test_tilted_normal_map_gives_the_analytic_shading(handedness, scale):
    t = np.array([0.3, -0.4, 0.8])
    t /= np.linalg.norm(t)
    tex = data_texture(np.tile((t + 1.0) / 2.0, (8, 8, 1)))
    tangents = ((1.0, 0.0, 0.0, handedness),) * 4
    frame = render(*quad_scene(plain(normal_texture=tex, normal_scale=scale), tangents=tangents,
                               light=LIGHT))
    # T = +X, B = cross(N, T) * w = +Y * w, N = +Z; x and y scaled, then normalised.
    n = np.array([t[0] * scale, t[1] * scale * handedness, t[2]])
    n /= np.linalg.norm(n)
    l = -LIGHT / np.linalg.norm(LIGHT)
    drawn = frame.triangle_id >= 0
    assert drawn.all()
    # 8-bit-free float texels, so only float32 rounding separates the two.
    np.testing.assert_allclose(frame.normal[drawn], np.broadcast_to(n, (drawn.sum(), 3)), atol=2e-6)
    np.testing.assert_allclose(frame.color[drawn], max(0.0, float(n @ l)), atol=2e-6)


@pytest.mark.parametrize("shading", ["flat", "gouraud"])
def test_maps_do_not_apply_in_flat_and_gouraud_shading(shading):
    t = np.array([0.6, 0.0, 0.8])
    material = plain(normal_texture=data_texture(np.tile((t + 1) / 2, (4, 4, 1))),
                     bump_texture=data_texture(np.random.default_rng(0).random((8, 8))))
    reference = render(*quad_scene(plain(), light=LIGHT), shading=shading)
    mapped = render(*quad_scene(material, light=LIGHT), shading=shading)
    np.testing.assert_array_equal(mapped.color, reference.color)


def test_normal_then_bump_and_no_nan_with_degenerate_tangents():
    # Zero tangents: the frame falls back to any perpendicular, never NaN.
    rng = np.random.default_rng(3)
    material = plain(normal_texture=data_texture(rng.random((8, 8, 3))),
                     bump_texture=data_texture(rng.random((8, 8))), bump_scale=4.0)
    frame = render(*quad_scene(material, tangents=((0.0, 0.0, 0.0, 1.0),) * 4, light=LIGHT))
    assert np.isfinite(frame.color).all() and np.isfinite(frame.normal).all()
    lengths = np.linalg.norm(frame.normal[frame.triangle_id >= 0], axis=1)
    np.testing.assert_allclose(lengths, 1.0, atol=1e-6)


def test_greyscale_normal_map_is_a_clear_error():
    grey = data_texture(np.full((4, 4), 0.5))
    with pytest.raises(ValueError, match="normal map .*three channels"):
        render(*quad_scene(plain(normal_texture=grey)))


def test_rgb_height_map_uses_its_first_channel():
    W = 32
    ramp = 0.5 * (np.arange(W) + 0.5) / W
    rgb = np.stack([np.tile(ramp, (8, 1)), np.zeros((8, W)), np.ones((8, W))], axis=-1)
    frame = render(*quad_scene(plain(bump_texture=data_texture(rgb))))
    grey = render(*quad_scene(plain(bump_texture=data_texture(np.tile(ramp, (8, 1))))))
    np.testing.assert_allclose(frame.normal, grey.normal, atol=1e-12)
