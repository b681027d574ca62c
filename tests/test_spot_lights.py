"""rd.SpotLight: glTF's KHR_lights_punctual spot, a point light with a smooth cone falloff,
against the float64 ray caster at every shading frequency, and read from glTF files."""
from __future__ import annotations

import math

import numpy as np
import pytest

import renderer as rd
from reference_renderer import reference_render
from test_loading import _quat_y, write_gltf

W, H = 64, 64


def _floor_scene(light):
    """A finely tessellated floor under a spot light, so that Gouraud and flat shading resolve
    the cone too."""
    n = 24
    xs = np.linspace(-3, 3, n + 1)
    gx, gz = np.meshgrid(xs, xs)
    vertices = np.stack([gx.ravel(), np.full(gx.size, -1.0), gz.ravel() - 5.0], axis=1)
    faces = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            faces += [[a, a + n + 1, a + 1], [a + 1, a + n + 1, a + n + 2]]
    scene = rd.Scene(ambient=(0.05, 0.05, 0.05))
    scene.add(rd.Mesh(vertices, faces, material=rd.Material(ambient=(1, 1, 1), diffuse=(0.8, 0.7, 0.6),
                                                            specular=(0.4, 0.4, 0.4), shininess=16)))
    scene.add(light)
    return scene


CAMERA = rd.Camera.look_at(eye=(0, 2.5, 0), target=(0, -1, -5), yfov=math.radians(70))


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_spot_light_matches_the_ray_caster(shading):
    spot = rd.SpotLight(position=(0.5, 1.5, -4.0), direction=(-0.2, -1.0, -0.3), intensity=(6, 6, 6),
                        inner_cone=0.25, outer_cone=0.55)
    scene = _floor_scene(spot)
    frame = rd.render(scene, CAMERA, W, H, shading=shading)  # the default AOVs: shared kernels
    ref = reference_render(scene, CAMERA, W, H, shading=shading, snap_bits=8)
    same = (frame.triangle_id == ref["triangle_id"]) & (ref["triangle_id"] >= 0)
    err = np.abs(frame.color.astype(np.float64) - ref["color"]).max(axis=2)
    assert same.mean() > 0.9 * (ref["triangle_id"] >= 0).mean() > 0.3
    assert err[same].max() < 2e-5, err[same].max()
    # the cone is in the image: lit inside, only ambient outside
    lit = ref["color"][..., 0][same]
    assert lit.max() > 0.5 and np.isclose(lit.min(), 0.05, atol=1e-6)


def test_spot_light_checks_and_poses():
    with pytest.raises(ValueError, match="inner_cone < outer_cone"):
        rd.SpotLight(inner_cone=0.5, outer_cone=0.4)
    with pytest.raises(ValueError, match="outer_cone <= pi/2"):
        rd.SpotLight(outer_cone=2.0)
    with pytest.raises(ValueError, match="direction"):
        rd.SpotLight(direction=(0, 0, 0))
    scene = rd.Scene()
    pose = np.eye(4)
    pose[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]  # 90 degrees about +Y
    pose[:3, 3] = [1, 2, 3]
    scene.add(rd.SpotLight((0, 0, 0), (0, 0, -1), inner_cone=0.1, outer_cone=0.2), pose=pose)
    (light,) = scene.lights
    np.testing.assert_allclose(light.position, [1, 2, 3])
    np.testing.assert_allclose(light.direction, [-1, 0, 0], atol=1e-12)
    assert (light.inner_cone, light.outer_cone) == (0.1, 0.2)


def test_gltf_spot_lights_load_with_their_cones(tmp_path):
    extra = {"extensionsUsed": ["KHR_lights_punctual"], "extensions": {"KHR_lights_punctual": {"lights": [
        {"type": "spot", "color": [1.0, 0.5, 0.25], "intensity": 4.0,
         "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.7}},
        {"type": "spot"}]}}}
    nodes = [{"mesh": 0},
             {"translation": [1, 2, 3], "rotation": _quat_y(90.0), "extensions": {"KHR_lights_punctual": {"light": 0}}},
             {"extensions": {"KHR_lights_punctual": {"light": 1}}}]
    scene = rd.Scene.load(write_gltf(tmp_path / "s.gltf", nodes=nodes, extra=extra))
    a, b = scene.lights
    assert isinstance(a, rd.SpotLight) and isinstance(b, rd.SpotLight)
    np.testing.assert_allclose(a.position, [1, 2, 3])
    np.testing.assert_allclose(a.direction, [-1, 0, 0], atol=1e-7)  # the node's -Z
    np.testing.assert_allclose(a.intensity, [4, 2, 1])
    assert (a.inner_cone, a.outer_cone) == (0.2, 0.7)
    assert (b.inner_cone, b.outer_cone) == (0.0, pytest.approx(math.pi / 4))  # glTF's defaults
