"""Texture filtering through the whole pipeline (rd.render), against exact texel values and
against a supersampled ground truth.

Scenes are lit so that a pixel's colour is exactly its filtered texture value: kd = 1, ka = ks
= 0, one unit directional light along the surface normal (n·l = 1).
"""
from __future__ import annotations

import math
import os
import sys

import numpy as np
import pytest

import renderer as rd
from renderer.texture_pyramid import build_pyramid
from texture_truth import plane_truth, rmse

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "bench"))
from scenes import GRAZING_PLANE_HALF, grazing_plane_scene  # noqa: E402

SIZE = 64  # image side; quads are placed in NDC at exact pixel boundaries


def unlit_material(texture):
    return rd.Material(ambient=(0, 0, 0), diffuse=(1, 1, 1), specular=(0, 0, 0), shininess=1,
                       diffuse_texture=texture)


def screen_quad_scene(texture, px0, px1, uv0=(0.0, 0.0), uv1=(1.0, 1.0)):
    """A quad facing the camera covering pixels [px0, px1) in x and y of a SIZE x SIZE image
    (yfov 90 degrees at depth 1, so NDC equals eye x, y), with uv from uv0 (bottom-left) to uv1."""
    x0 = 2.0 * px0 / SIZE - 1.0
    x1 = 2.0 * px1 / SIZE - 1.0
    vertices = np.array([[x0, -x1, -1.0], [x1, -x1, -1.0], [x1, -x0, -1.0], [x0, -x0, -1.0]])
    uvs = np.array([[uv0[0], uv0[1]], [uv1[0], uv0[1]], [uv1[0], uv1[1]], [uv0[0], uv1[1]]])
    scene = rd.Scene()
    scene.add(rd.Mesh(vertices, np.array([[0, 1, 2], [0, 2, 3]]), normals=np.tile([0.0, 0, 1], (4, 1)),
                      uvs=uvs, material=unlit_material(texture)))
    scene.add(rd.DirectionalLight(direction=(0, 0, -1), intensity=(1, 1, 1)))
    camera = rd.Camera(pose=np.eye(4), yfov=math.radians(90), znear=0.5, zfar=2.0)
    return scene, camera


def random_texture(side, seed=0, wrap="clamp"):
    rng = np.random.default_rng(seed)
    return rd.Texture(rng.random((side, side, 3)).astype(np.float32), colorspace="linear", wrap=wrap)


def covered(frame, px0, px1):
    """The quad's pixels of a frame, rows top-down -> (n, n, 3) with row 0 at v = 0 (bottom)."""
    return frame.color[px0:px1, px0:px1][::-1]


@pytest.mark.parametrize("texture_filter", ["nearest", "bilinear", "bicubic", "trilinear",
                                            "anisotropic", "ewa"])
def test_one_texel_per_pixel_reproduces_the_texels(texture_filter):
    # Catmull-Rom interpolates, and at one texel per pixel every mipmapped filter stays at level 0
    # with an isotropic footprint, so all six filters must give the texels back (EWA within its
    # Gaussian's blur: it is a low-pass filter, not an interpolating one, so it is left out of the
    # exact check).
    tex = random_texture(32, seed=1)
    scene, camera = screen_quad_scene(tex, 16, 48)
    # colour only, as the command line renders: the same variants as its tests (bilinear
    # keeps the AOVs, the variant the accuracy tests compile)
    aovs = {} if texture_filter == "bilinear" else {"aovs": ()}
    frame = rd.render(scene, camera, SIZE, SIZE, texture_filter=texture_filter, **aovs)
    got = covered(frame, 16, 48)
    if texture_filter == "ewa":
        assert np.abs(got - tex.texels).mean() < 0.2
        return
    np.testing.assert_allclose(got, tex.texels, rtol=0, atol=2e-7)
    # Flatten packs the pyramid of a texture read with a mipmapped filter (so that no frame is
    # drawn twice); the magnification filters never need one.
    assert tex.has_pyramid == (texture_filter in ("trilinear", "anisotropic"))


def test_half_texel_shift_gives_the_exact_average_of_neighbours():
    tex = random_texture(32, seed=2)
    shift = 0.5 / 32
    scene, camera = screen_quad_scene(tex, 16, 48, uv0=(shift, 0.0), uv1=(1.0 + shift, 1.0))
    frame = rd.render(scene, camera, SIZE, SIZE, texture_filter="bilinear")
    got = covered(frame, 16, 48)
    t = tex.texels.astype(np.float64)
    expected = 0.5 * (t[:, :-1] + t[:, 1:])  # pixel i samples between texels i and i + 1
    np.testing.assert_allclose(got[:, :-1], expected, rtol=0, atol=2e-7)


@pytest.mark.parametrize("level", [1, 2, 3])
def test_trilinear_at_exact_power_of_two_minification_selects_that_level(level):
    texels_per_pixel = 2 ** level
    side = 32 * texels_per_pixel
    tex = random_texture(side, seed=level)
    scene, camera = screen_quad_scene(tex, 16, 48)
    frame = rd.render(scene, camera, SIZE, SIZE, texture_filter="trilinear")
    got = covered(frame, 16, 48)
    pyramid = build_pyramid(tex.texels)
    assert pyramid[level].shape[:2] == (32, 32)
    np.testing.assert_allclose(got, pyramid[level], rtol=0, atol=1e-6)
    # ... and not the neighbouring levels (the random texels tell them apart).
    assert np.abs(got - np.repeat(np.repeat(pyramid[level + 1], 2, 0), 2, 1)).max() > 0.05


def test_anisotropic_footprint_follows_the_major_axis():
    # 4 texels per pixel along u, 1 along v: anisotropic takes 4 probes at level 0; trilinear
    # blurs both axes at level 2.
    rng = np.random.default_rng(5)
    tex = rd.Texture(rng.random((32, 128, 3)).astype(np.float32), colorspace="linear", wrap="clamp")
    scene, camera = screen_quad_scene(tex, 16, 48)
    aniso = covered(rd.render(scene, camera, SIZE, SIZE, texture_filter="anisotropic", anisotropy=16,
                              aovs=()), 16, 48)
    t = tex.texels.astype(np.float64)
    box4 = t.reshape(32, 32, 4, 3).mean(axis=2)  # the exact box footprint of each pixel
    np.testing.assert_allclose(aniso, box4, rtol=0, atol=1e-6)
    tri = covered(rd.render(scene, camera, SIZE, SIZE, texture_filter="trilinear"), 16, 48)
    assert np.abs(tri - box4).mean() > 5 * np.abs(aniso - box4).mean() + 0.01


def test_pyramid_built_once_for_mipmapped_filters_and_never_for_magnification_ones():
    tex = random_texture(256, seed=7)
    scene, camera = screen_quad_scene(tex, 16, 48, uv1=(0.125, 0.125))  # 32 texels on 32 pixels
    rd.render(scene, camera, SIZE, SIZE, texture_filter="bilinear")
    assert not tex.has_pyramid
    far, camera = screen_quad_scene(tex, 16, 48)  # 256 texels on 32 pixels
    first = rd.render(far, camera, SIZE, SIZE, texture_filter="trilinear")
    assert tex.has_pyramid
    pyramid = tex.pyramid()
    again = rd.render(far, camera, SIZE, SIZE, texture_filter="trilinear")
    assert tex.pyramid() is pyramid  # built once, kept by the texture
    # One pass per frame: the frame that built the pyramid is the frame later ones draw.
    np.testing.assert_array_equal(first.color, again.color)
    assert set(first.stats) == set(again.stats) and "raster_shade_mipmapped" not in first.stats


def test_mipmapped_texture_is_held_once_and_packed_without_a_copy():
    """Once the pyramid exists the texture's base texels are its level 0 (the decoded image is
    not kept beside it), and a frame of the one texture reads the pyramid's own array."""
    from renderer.flatten import flatten_scene
    from renderer.texture_pyramid import packed_texels

    tex = random_texture(256, seed=8)
    before = tex.texels.copy()
    far, camera = screen_quad_scene(tex, 16, 48)
    rd.render(far, camera, SIZE, SIZE, texture_filter="trilinear")
    packed = packed_texels(tex.pyramid())
    assert packed is not None and tex.texels.base is packed
    assert np.array_equal(tex.texels, before)
    assert flatten_scene(far, camera.position).texels is packed
    near, _ = screen_quad_scene(rd.Texture(before), 16, 48)  # no pyramid yet: the base as it is
    assert np.shares_memory(flatten_scene(near, camera.position).texels, near.meshes[0][0].material.diffuse_texture.texels)


def test_untextured_scene_packs_no_texels():
    from renderer.flatten import flatten_scene

    scene = rd.Scene()
    scene.add(rd.Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]]))
    flat = flatten_scene(scene, np.zeros(3))
    assert flat.texels.shape == (1, 3) and flat.textures == []


def test_lod_bias_and_clamp():
    # 2 texels per pixel: lambda = 1; bias and clamping move it as GL's
    # clamp(lambda + bias, min_lod, max_lod), and lambda' = 0 means magnification at the base.
    from types import SimpleNamespace

    from reference_renderer import sample_bilinear

    base = random_texture(64, seed=9).texels
    pyramid = build_pyramid(base)
    centres = (np.arange(32) + 0.5) / 32
    uv = np.stack(np.meshgrid(centres, centres), axis=-1).reshape(-1, 2)  # row 0 at v = 0
    for kwargs, level in (({}, 1), ({"lod_bias": 1.0}, 2), ({"max_lod": 0.0}, 0),
                          ({"min_lod": 3.0}, 3), ({"lod_bias": 20.0}, 6)):
        tex = rd.Texture(base[::-1], colorspace="linear", wrap="clamp", **kwargs)
        scene, camera = screen_quad_scene(tex, 16, 48)
        got = covered(rd.render(scene, camera, SIZE, SIZE, texture_filter="trilinear"), 16, 48)
        ref = sample_bilinear(SimpleNamespace(texels=pyramid[level], wrap="clamp"), uv).reshape(32, 32, 3)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-6, err_msg=str(kwargs))


@pytest.fixture(scope="module")
def grazing():
    size = 256  # 512 measured the same ordering; its 16 x 16 truth took 20 s
    scene, camera = grazing_plane_scene()
    tex = scene.meshes[0][0].material.diffuse_texture
    half = GRAZING_PLANE_HALF
    truth, mask = plane_truth(camera, size, size, (0, 0, 0), (0, 1, 0), (0, 0, 0), (1, 0, 0),
                              (0, 0, -1), tex, bounds=((-half, half), (-half, half)), k=16)
    return scene, camera, size, truth, mask


@pytest.mark.slow
def test_grazing_checkerboard_error_ordering(grazing, record_property):
    scene, camera, size, truth, mask = grazing
    errors = {}
    drawn = None  # the plane's pixels: the same raster under every filter, so taken once
    for name, kwargs in (("bilinear", {}), ("trilinear", {"aovs": ()}),
                         ("anisotropic", {"anisotropy": 16, "aovs": ()}),
                         ("ewa", {"anisotropy": 16, "aovs": ()})):
        frame = rd.render(scene, camera, size, size, texture_filter=name, **kwargs)
        assert np.isfinite(frame.color).all()
        if drawn is None:
            drawn = frame.triangle_id >= 0
        errors[name] = rmse(frame.color, truth, mask & drawn)
        record_property(f"rmse_{name}", errors[name])
    print("grazing 256x256 RMSE against the 16x16 box truth:", errors)
    assert mask.mean() > 0.5
    assert errors["anisotropic"] < errors["trilinear"] < errors["bilinear"]
    # Measured: bilinear 0.217, trilinear 0.065, anisotropic 0.017, ewa 0.033 (kept as bounds
    # with a margin, so that a regression in any filter shows).
    assert errors["bilinear"] > 0.18
    assert errors["trilinear"] < 0.075
    assert errors["anisotropic"] < 0.022
    assert errors["ewa"] < errors["trilinear"]
