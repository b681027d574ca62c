"""Emission (Material(emission=..., emission_texture=...)) and unlit materials
(Material(unlit=True), KHR_materials_unlit) against the float64 ray caster, and from files:
glTF emissiveFactor / emissiveTexture / KHR_materials_emissive_strength / KHR_materials_unlit,
MTL Ke / map_Ke."""
from __future__ import annotations

import numpy as np
import pytest

import renderer as rd
from reference_renderer import reference_render
from test_loading import write_gltf

W, H = 48, 48
CAMERA = rd.Camera(pose=np.eye(4), yfov=np.radians(60), znear=0.1)


def _scene(material, colors=None):
    rng = np.random.default_rng(9)
    v = np.array([[-2.0, -1.5, -3.0], [2.0, -1.5, -4.5], [2.0, 1.5, -4.5], [-2.0, 1.5, -3.0]])
    scene = rd.Scene(ambient=(0.3, 0.3, 0.3), background=(0.02, 0.03, 0.04))
    scene.add(rd.Mesh(v, [[0, 1, 2], [0, 2, 3]], uvs=[[0, 0], [1, 0], [1, 1], [0, 1]], material=material,
                      colors=colors))
    # a plain lit neighbour, so that lit and unlit / emissive materials share a frame
    scene.add(rd.Mesh(v * [0.3, 0.3, 1] + [1.2, 1.0, 0.5], [[0, 1, 2]], material=rd.Material()))
    scene.add(rd.PointLight((1, 2, 0), (4, 4, 4)))
    return scene, rng


def _texture(seed):
    return rd.Texture(np.random.default_rng(seed).random((4, 4, 3)).astype(np.float32) * 0.9 + 0.1,
                      colorspace="linear", filter="bilinear")


def _compare(scene, shading="phong"):
    frame = rd.render(scene, CAMERA, W, H, shading=shading, texture_filter="bilinear", aovs=("triangle_id",))
    ref = reference_render(scene, CAMERA, W, H, shading=shading, snap_bits=8)
    same = (frame.triangle_id == ref["triangle_id"]) & (ref["triangle_id"] >= 0)
    err = np.abs(frame.color.astype(np.float64) - ref["color"]).max(axis=2)
    assert same.mean() > 0.5
    return err[same].max(), frame, ref


@pytest.mark.parametrize("shading", ["flat", "phong"])
def test_emission_matches_the_ray_caster(shading):
    mat = rd.Material(diffuse_texture=_texture(1), emission=(0.5, 0.2, 0.1), emission_texture=_texture(2))
    scene, _ = _scene(mat)
    worst, frame, ref = _compare(scene, shading)
    assert worst < 1e-6, worst
    # and the emission is there: the same scene without it is darker by the emission's amount
    plain, _ = _scene(rd.Material(diffuse_texture=mat.diffuse_texture))
    dark = rd.render(plain, CAMERA, W, H, shading=shading, texture_filter="bilinear")
    quad = frame.triangle_id <= 1
    assert (frame.color[quad & (frame.triangle_id >= 0)] - dark.color[quad & (frame.triangle_id >= 0)]).min() > 0.005


def test_unlit_is_kd_times_texture_times_colour():
    colors = np.array([[1, 0.5, 0.5], [0.5, 1, 0.5], [0.5, 0.5, 1], [1, 1, 1]])
    mat = rd.Material(diffuse=(0.9, 0.8, 0.7), diffuse_texture=_texture(3), unlit=True,
                      emission=(0.05, 0.0, 0.0))
    scene, _ = _scene(mat, colors)
    worst, frame, ref = _compare(scene)
    assert worst < 1e-6, worst
    # unlit: no light at all reaches it (a brighter light leaves its pixels as they are)
    scene.lights[0].intensity = np.array([40.0, 40.0, 40.0])
    brighter = rd.render(scene, CAMERA, W, H, texture_filter="bilinear", aovs=("triangle_id",))
    quad = (frame.triangle_id >= 0) & (frame.triangle_id <= 1)
    np.testing.assert_array_equal(brighter.color[quad], frame.color[quad])


def test_gltf_emission_and_unlit(tmp_path):
    materials = [{"name": "glow", "emissiveFactor": [1.0, 0.5, 0.25],
                  "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4.0}}},
                 {"name": "flat", "extensions": {"KHR_materials_unlit": {}},
                  "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.4, 0.6, 1.0]}}]
    for index, check in ((0, lambda m: (np.allclose(m.emission, [4, 2, 1]) and not m.unlit)),
                         (1, lambda m: (m.unlit and not m.emission.any()))):
        path = write_gltf(tmp_path / f"m{index}.gltf", materials=materials,
                          extra={"extensionsUsed": ["KHR_materials_emissive_strength", "KHR_materials_unlit"]})
        import json
        doc = json.loads(open(path).read())
        doc["meshes"][0]["primitives"][0]["material"] = index
        open(path, "w").write(json.dumps(doc))
        mat = rd.Scene.load(path).meshes[0][0].material
        assert check(mat), mat


def test_mtl_ke_and_map_ke(tmp_path):
    import imageio.v3 as iio

    iio.imwrite(tmp_path / "glow.png", np.full((2, 2, 3), 128, np.uint8))
    (tmp_path / "m.mtl").write_text("newmtl a\nKe 0.5 0.25 0\nnewmtl b\nmap_Ke glow.png\n")
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
                                    "usemtl a\nf 1/1 2/2 3/3\nusemtl b\nf 1/1 3/3 2/2\n")
    scene = rd.Scene.load(tmp_path / "m.obj")
    by_name = {m.material.name: m.material for m, _ in scene.meshes}
    np.testing.assert_allclose(by_name["a"].emission, [0.5, 0.25, 0])
    assert by_name["a"].emission_texture is None
    np.testing.assert_allclose(by_name["b"].emission, [1, 1, 1])  # map_Ke alone: Ke = 1
    tex = by_name["b"].emission_texture
    assert tex is not None and tex.colorspace == "srgb"
    np.testing.assert_allclose(tex.texels[0, 0], ((128 / 255 + 0.055) / 1.055) ** 2.4, rtol=1e-6)


def test_gltf_emissive_texture_outside_the_folder_is_refused(tmp_path):
    """The emissive texture follows the rule of every referenced file: outside the scene's
    folder, not read (a warning, and the factor alone)."""
    import json
    import warnings

    import imageio.v3 as iio

    inside = tmp_path / "scene"
    inside.mkdir()
    iio.imwrite(tmp_path / "secret.png", np.full((2, 2, 3), 200, np.uint8))
    materials = [{"name": "glow", "emissiveFactor": [1.0, 1.0, 1.0], "emissiveTexture": {"index": 0}}]
    path = write_gltf(inside / "e.gltf", materials=materials,
                      extra={"textures": [{"source": 0}], "images": [{"uri": "../secret.png"}]})
    doc = json.loads(open(path).read())
    doc["meshes"][0]["primitives"][0]["material"] = 0
    open(path, "w").write(json.dumps(doc))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mat = rd.Scene.load(path).meshes[0][0].material
    assert mat.emission_texture is None and mat.emission.tolist() == [1.0, 1.0, 1.0]
    assert any("secret.png" in str(w.message) and "using the factor alone" in str(w.message)
               for w in caught), [str(w.message) for w in caught]
