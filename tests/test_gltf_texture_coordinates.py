"""glTF texture coordinates: a texture's texCoord set, KHR_texture_transform, and the
occlusionTexture, from real glTF files written here (JSON + .bin + PNG).

The expected UVs follow the KHR_texture_transform specification's own formula, written out in
glTF's UV space (v down) and only then turned into the renderer's (v up, v = 1 - v_glTF):
uv' = offset + R(rotation) (scale * uv), R = [[cos r, sin r], [-sin r, cos r]].
"""
from __future__ import annotations

import io
import json
import math
import warnings

import numpy as np
import pytest
from PIL import Image

import renderer as rd
from reference_renderer import reference_render

QUAD = np.array([[-1.0, -1.0, -3.0], [1.0, -1.0, -3.0], [1.0, 1.0, -3.0], [-1.0, 1.0, -3.0]], np.float32)
UV0 = np.array([[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]], np.float32)  # glTF's: v down
UV1 = np.array([[0.1, 0.9], [0.6, 0.8], [0.7, 0.2], [0.2, 0.3]], np.float32)
INDICES = np.array([0, 1, 2, 0, 2, 3], np.uint16)
CAMERA = rd.Camera(pose=np.eye(4), yfov=math.radians(60), znear=0.1)


def _write(tmp_path, material: dict, extra: dict | None = None) -> str:
    """A .gltf with one quad primitive (POSITION, TEXCOORD_0, TEXCOORD_1), `material`, and a 4 x 4
    PNG as image 0 (texture 0), beside its .bin."""
    blob = b""
    views, accessors = [], []
    for arr, kind, target in ((QUAD, "VEC3", 34962), (UV0, "VEC2", 34962), (UV1, "VEC2", 34962),
                              (INDICES, "SCALAR", 34963)):
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": arr.nbytes, "target": target})
        acc = {"bufferView": len(views) - 1, "componentType": 5123 if arr.dtype == np.uint16 else 5126,
               "count": len(arr), "type": kind}
        if kind == "VEC3":
            acc.update(min=arr.min(0).tolist(), max=arr.max(0).tolist())
        accessors.append(acc)
        blob += arr.tobytes()
        blob += b"\0" * (-len(blob) % 4)
    (tmp_path / "quad.bin").write_bytes(blob)
    rng = np.random.default_rng(1)
    Image.fromarray(rng.integers(0, 256, (4, 4, 3), dtype=np.uint8)).save(tmp_path / "tex.png")
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
           "meshes": [{"name": "quad", "primitives": [{
               "attributes": {"POSITION": 0, "TEXCOORD_0": 1, "TEXCOORD_1": 2}, "indices": 3, "material": 0}]}],
           "materials": [material], "accessors": accessors, "bufferViews": views,
           "buffers": [{"uri": "quad.bin", "byteLength": len(blob)}],
           "images": [{"uri": "tex.png"}], "textures": [{"source": 0}]}
    doc.update(extra or {})
    path = tmp_path / "quad.gltf"
    path.write_text(json.dumps(doc))
    return str(path)


def _ours(uv_gltf):
    uv = np.asarray(uv_gltf, np.float64)
    return np.column_stack([uv[:, 0], 1.0 - uv[:, 1]])


def _spec_transform(uv_gltf, offset, rotation, scale):
    u = scale[0] * uv_gltf[:, 0]
    v = scale[1] * uv_gltf[:, 1]
    c, s = math.cos(rotation), math.sin(rotation)
    return np.column_stack([offset[0] + c * u + s * v, offset[1] - s * u + c * v])


def _load(path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = rd.Scene.load(path)
    return scene, [str(w.message) for w in caught]


def test_texture_transform_maps_the_uvs_as_the_extension_says(tmp_path):
    transform = {"offset": [0.25, -0.5], "rotation": 0.7, "scale": [2.0, 0.5]}
    path = _write(tmp_path, {"pbrMetallicRoughness": {"baseColorTexture": {
        "index": 0, "extensions": {"KHR_texture_transform": transform}}}},
        {"extensionsUsed": ["KHR_texture_transform"], "extensionsRequired": ["KHR_texture_transform"]})
    scene, messages = _load(path)
    assert not messages
    mesh = scene.meshes[0][0]
    expected = _ours(_spec_transform(UV0.astype(np.float64), transform["offset"], transform["rotation"],
                                     transform["scale"]))
    np.testing.assert_allclose(mesh.uvs, expected, rtol=0, atol=1e-6)
    assert mesh.material.diffuse_texture is not None


def test_a_texture_on_texcoord_1_reads_that_set(tmp_path):
    path = _write(tmp_path, {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "texCoord": 1}}})
    scene, messages = _load(path)
    assert not messages
    np.testing.assert_allclose(scene.meshes[0][0].uvs, _ours(UV1), rtol=0, atol=1e-7)
    # the transform's own texCoord overrides the textureInfo's, as the extension says
    path = _write(tmp_path, {"pbrMetallicRoughness": {"baseColorTexture": {
        "index": 0, "texCoord": 0, "extensions": {"KHR_texture_transform": {"texCoord": 1}}}}})
    np.testing.assert_allclose(_load(path)[0].meshes[0][0].uvs, _ours(UV1), rtol=0, atol=1e-7)


def test_occlusion_on_another_set_reads_the_second_uv_set(tmp_path):
    # Baked occlusion (and an emission map) on TEXCOORD_1 beside a base colour on TEXCOORD_0,
    # with a transform of its own.
    second = {"index": 0, "texCoord": 1, "extensions": {"KHR_texture_transform": {"offset": [0.1, 0.2]}}}
    path = _write(tmp_path, {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}},
                             "occlusionTexture": second, "emissiveTexture": second,
                             "emissiveFactor": [0.3, 0.2, 0.1]})
    scene, messages = _load(path)
    mesh = scene.meshes[0][0]
    assert not messages
    assert mesh.material.occlusion_texture is not None and mesh.material.occlusion_uv_set == 1
    assert mesh.material.emission_texture is not None and mesh.material.emission_uv_set == 1
    np.testing.assert_allclose(mesh.uvs, _ours(UV0), rtol=0, atol=1e-7)
    np.testing.assert_allclose(mesh.uvs2, _ours(UV1 + [0.1, 0.2]), rtol=0, atol=1e-7)
    scene.ambient = np.array([0.8, 0.8, 0.8])
    frame = rd.render(scene, CAMERA, 48, 36, texture_filter="bilinear")
    ref = reference_render(scene, CAMERA, 48, 36, shading="phong", snap_bits=8)
    same = (frame.triangle_id == ref["triangle_id"]) & (ref["triangle_id"] >= 0)
    assert same.mean() > 0.15
    assert np.abs(frame.color.astype(np.float64) - ref["color"]).max(axis=2)[same].max() < 2e-5


def test_a_normal_map_on_another_set_is_dropped_with_a_warning(tmp_path):
    path = _write(tmp_path, {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}},
                             "normalTexture": {"index": 0, "texCoord": 1}})
    scene, messages = _load(path)
    material = scene.meshes[0][0].material
    assert material.diffuse_texture is not None and material.normal_texture is None
    assert len(messages) == 1 and "normalTexture" in messages[0] and "TEXCOORD_1" in messages[0]
    np.testing.assert_allclose(scene.meshes[0][0].uvs, _ours(UV0), rtol=0, atol=1e-7)


def test_bad_transform_values_drop_the_texture_with_a_warning(tmp_path):
    path = _write(tmp_path, {"pbrMetallicRoughness": {"baseColorTexture": {
        "index": 0, "extensions": {"KHR_texture_transform": {"scale": [1.0, "x"]}}}}})
    scene, messages = _load(path)
    assert scene.meshes[0][0].material.diffuse_texture is None
    assert len(messages) == 1 and "KHR_texture_transform" in messages[0]


def test_occlusion_texture_is_drawn_as_the_ray_caster_draws_it(tmp_path):
    path = _write(tmp_path, {"pbrMetallicRoughness": {"baseColorFactor": [0.6, 0.5, 0.4, 1.0],
                                                      "metallicFactor": 0.0},
                             "occlusionTexture": {"index": 0, "strength": 0.75,
                                                  "extensions": {"KHR_texture_transform": {"rotation": 0.3}}}})
    scene, messages = _load(path)
    assert not messages
    material = scene.meshes[0][0].material
    assert material.occlusion_texture is not None and material.occlusion_strength == 0.75
    scene.ambient = np.array([0.8, 0.8, 0.8])
    scene.add(rd.PointLight((1, 2, 0), (4, 4, 4)))
    frame = rd.render(scene, CAMERA, 48, 36, texture_filter="bilinear")
    ref = reference_render(scene, CAMERA, 48, 36, shading="phong", snap_bits=8)
    same = (frame.triangle_id == ref["triangle_id"]) & (ref["triangle_id"] >= 0)
    assert same.mean() > 0.15
    err = np.abs(frame.color.astype(np.float64) - ref["color"]).max(axis=2)[same].max()
    assert err < 2e-5
    strength = np.asarray(Image.open(tmp_path / "tex.png"))  # the map is not flat: it matters
    assert strength.std() > 10


def test_occlusion_strength_outside_the_range_warns_and_takes_one(tmp_path):
    path = _write(tmp_path, {"occlusionTexture": {"index": 0, "strength": 3}})
    scene, messages = _load(path)
    assert scene.meshes[0][0].material.occlusion_strength == 1.0
    assert any("strength" in m for m in messages)
