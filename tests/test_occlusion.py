"""Ambient occlusion maps (glTF's occlusionTexture) against the float64 ray caster: the ambient
term ka Ia times 1 + strength (ao - 1), ao the map's first channel, at every shading frequency;
the diffuse and specular terms untouched."""
from __future__ import annotations

import numpy as np
import pytest

import renderer as rd
from reference_renderer import reference_render

W, H = 48, 36
CAMERA = rd.Camera(pose=np.eye(4), yfov=np.radians(60), znear=0.1)


def _scene(strength: float, lit: bool = True):
    v = np.array([[-2.0, -1.5, -3.0], [2.0, -1.5, -4.5], [2.0, 1.5, -4.5], [-2.0, 1.5, -3.0]])
    ao = rd.Texture(np.random.default_rng(3).random((4, 4, 3)).astype(np.float32), colorspace="linear",
                    filter="bilinear")
    material = rd.Material(ambient=(0.6, 0.5, 0.4), diffuse=(0.3, 0.3, 0.3), specular=(0.2, 0.2, 0.2),
                           shininess=20, occlusion_texture=ao, occlusion_strength=strength)
    scene = rd.Scene(ambient=(0.8, 0.8, 0.8), background=(0.02, 0.03, 0.04))
    scene.add(rd.Mesh(v, [[0, 1, 2], [0, 2, 3]], uvs=[[0, 0], [1, 0], [1, 1], [0, 1]], material=material))
    if lit:
        scene.add(rd.PointLight((1, 2, 0), (4, 4, 4)))
    return scene


def _compare(scene, shading):
    frame = rd.render(scene, CAMERA, W, H, shading=shading, texture_filter="bilinear")
    ref = reference_render(scene, CAMERA, W, H, shading=shading, snap_bits=8)
    same = (frame.triangle_id == ref["triangle_id"]) & (ref["triangle_id"] >= 0)
    assert same.mean() > 0.5
    return np.abs(frame.color.astype(np.float64) - ref["color"]).max(axis=2)[same].max(), frame, ref


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_occlusion_matches_the_ray_caster(shading):
    err, frame, _ = _compare(_scene(0.75), shading)
    print(f"\n[occlusion {shading}] max error {err:.2e}")
    assert err < 2e-5
    # the map really darkens the ambient term: compare with strength 0
    plain = rd.render(_scene(0.0), CAMERA, W, H, shading=shading, texture_filter="bilinear")
    assert np.abs(plain.color - frame.color).max() > 0.05


def test_unlit_by_lights_the_frame_is_ka_ia_times_the_occlusion():
    # No lights: every pixel is ka Ia (1 + s (ao - 1)) exactly as the ray caster has it, and a
    # strength of 0 leaves ka Ia alone.
    err, frame, ref = _compare(_scene(1.0, lit=False), "phong")
    assert err < 2e-6
    plain = rd.render(_scene(0.0, lit=False), CAMERA, W, H, texture_filter="bilinear")
    covered = plain.triangle_id >= 0
    np.testing.assert_allclose(plain.color[covered], np.broadcast_to([0.48, 0.4, 0.32], (covered.sum(), 3)),
                               atol=1e-6)


def test_strength_outside_zero_to_one_is_refused():
    with pytest.raises(ValueError, match="occlusion_strength"):
        rd.Material(occlusion_strength=1.5)
    with pytest.raises(TypeError, match="occlusion_texture"):
        rd.Material(occlusion_texture=np.zeros((2, 2, 3)))
