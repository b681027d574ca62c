"""A second UV set (Mesh(uvs2=...)): occlusion and emission maps that read it, beside a diffuse
texture on the first set, against the float64 ray caster."""
from __future__ import annotations

import numpy as np
import pytest

import renderer as rd
from reference_renderer import reference_render

W, H = 48, 36
CAMERA = rd.Camera(pose=np.eye(4), yfov=np.radians(60), znear=0.1)


def _texture(seed: int, colorspace="linear"):
    return rd.Texture(np.random.default_rng(seed).random((4, 4, 3)).astype(np.float32),
                      colorspace=colorspace, filter="bilinear")


def _scene(occlusion_set: int, emission_set: int):
    v = np.array([[-2.0, -1.5, -3.0], [2.0, -1.5, -4.5], [2.0, 1.5, -4.5], [-2.0, 1.5, -3.0]])
    uvs = [[0, 0], [1, 0], [1, 1], [0, 1]]
    uvs2 = [[0.2, 0.9], [0.1, -0.6], [2.3, -0.4], [1.9, 1.2]]  # another layout: a lightmap's
    material = rd.Material(ambient=(0.6, 0.5, 0.4), diffuse=(0.5, 0.5, 0.5), specular=(0.2, 0.2, 0.2),
                           shininess=20, diffuse_texture=_texture(1, "srgb"),
                           occlusion_texture=_texture(2), occlusion_strength=0.9, occlusion_uv_set=occlusion_set,
                           emission=(0.3, 0.2, 0.1), emission_texture=_texture(3, "srgb"),
                           emission_uv_set=emission_set)
    scene = rd.Scene(ambient=(0.7, 0.7, 0.7), background=(0.02, 0.03, 0.04))
    scene.add(rd.Mesh(v, [[0, 1, 2], [0, 2, 3]], uvs=uvs, uvs2=uvs2, material=material))
    scene.add(rd.PointLight((1, 2, 0), (4, 4, 4)))
    return scene


@pytest.mark.parametrize("sets", [(1, 1), (1, 0)])
def test_maps_on_the_second_set_match_the_ray_caster(sets, shading="phong"):
    # Phong only: the second set is read in the gather pass alike at every frequency.
    scene = _scene(*sets)
    frame = rd.render(scene, CAMERA, W, H, shading=shading, texture_filter="bilinear")
    assert "uv2" in frame.stats["variant"]
    ref = reference_render(scene, CAMERA, W, H, shading=shading, snap_bits=8)
    same = (frame.triangle_id == ref["triangle_id"]) & (ref["triangle_id"] >= 0)
    assert same.mean() > 0.5
    err = np.abs(frame.color.astype(np.float64) - ref["color"]).max(axis=2)[same].max()
    print(f"\n[uv2 {shading} {sets}] max error {err:.2e}")
    assert err < 2e-5
    # the second set really is read: the first set gives another picture (the ray caster's:
    # another kernel variant would cost seconds of compiling)
    first = reference_render(_scene(0, 0), CAMERA, W, H, shading=shading, snap_bits=8)
    assert np.abs(first["color"] - frame.color).max(axis=2)[same].max() > 0.05


def test_a_map_on_a_set_the_mesh_lacks_is_not_drawn():
    from renderer.flatten import flatten_scene
    from renderer.kernels.layout import M_UV_SETS, MAP_EMISSION, MAP_OCCLUSION

    scene = _scene(1, 0)
    mesh, _ = scene.meshes[0]
    alone = rd.Scene(ambient=scene.ambient, background=scene.background)
    alone.add(rd.Mesh(mesh.vertices, mesh.faces, uvs=mesh.uvs, material=mesh.material))
    flat = flatten_scene(alone, np.zeros(3))
    assert flat.map_tex[0, MAP_OCCLUSION] == -1 and flat.map_tex[0, MAP_EMISSION] >= 0
    assert flat.materials[0, M_UV_SETS] == 0
    assert (flatten_scene(scene, np.zeros(3)).map_tex[0, MAP_OCCLUSION] >= 0)


def test_uv_set_must_be_zero_or_one():
    with pytest.raises(ValueError, match="occlusion_uv_set must be 0 or 1"):
        rd.Material(occlusion_uv_set=2)
    with pytest.raises(ValueError, match="uvs2 must have shape"):
        rd.Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], uvs2=[[0, 0]])
