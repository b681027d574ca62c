"""Loading OBJ/MTL, glTF and GLB scenes (renderer.loading) and the `info` report."""
from __future__ import annotations

import json
import math
import os
import struct
import warnings

import numpy as np
import pytest

import renderer as rd
from renderer.loading import (SceneFileNotFoundError, SceneLoadError, SceneLoadWarning, load_scene,
                              pbr_to_blinn_phong, scene_from_trimesh)
from renderer.scene_info import describe

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SPOT = os.path.join(ROOT, "scenes", "spot", "spot.obj")
BOX_GLTF = os.path.join(ROOT, "scenes", "box_textured", "BoxTextured.gltf")
BOX_GLB = os.path.join(ROOT, "scenes", "box_textured", "BoxTextured.glb")

TRIANGLE = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]


# ------------------------------------------------------------------------------------------------
# helpers: write small glTF / GLB files by hand (independent of trimesh's exporter)


def write_gltf_document(path, doc, blob, glb):
    """Write glTF JSON `doc` with its one binary buffer `blob`: as a GLB, or as .gltf with a
    .bin beside it. Returns the path."""
    if glb:
        doc["buffers"] = [{"byteLength": len(blob)}]
        js = json.dumps(doc).encode()
        js += b" " * (-len(js) % 4)
        blob += b"\0" * (-len(blob) % 4)
        total = 12 + 8 + len(js) + 8 + len(blob)
        with open(path, "wb") as fh:
            fh.write(struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", len(js), b"JSON") + js
                     + struct.pack("<I4s", len(blob), b"BIN\0") + blob)
    else:
        bin_name = os.path.splitext(os.path.basename(path))[0] + ".bin"
        doc["buffers"] = [{"byteLength": len(blob), "uri": bin_name}]
        with open(os.path.join(os.path.dirname(path), bin_name), "wb") as fh:
            fh.write(blob)
        with open(path, "w") as fh:
            json.dump(doc, fh)
    return path


def write_gltf(path, positions=TRIANGLE, indices=(0, 1, 2), nodes=None, cameras=None, materials=None,
               extra=None, glb=False, normals=None):
    """Write a one-mesh glTF (.gltf + .bin beside it) or GLB; returns the path."""
    path = str(path)
    positions = np.asarray(positions, dtype=np.float32)
    indices = np.asarray(indices, dtype=np.uint32).reshape(-1)
    blob = positions.tobytes()
    accessors = [{"bufferView": 0, "componentType": 5126, "count": len(positions), "type": "VEC3",
                  "min": np.nan_to_num(positions.min(0)).tolist(),
                  "max": np.nan_to_num(positions.max(0)).tolist()}]
    views = [{"buffer": 0, "byteOffset": 0, "byteLength": positions.nbytes}]
    attributes = {"POSITION": 0}
    if normals is not None:
        normals = np.asarray(normals, dtype=np.float32)
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": normals.nbytes})
        accessors.append({"bufferView": len(views) - 1, "componentType": 5126, "count": len(normals),
                          "type": "VEC3"})
        attributes["NORMAL"] = len(accessors) - 1
        blob += normals.tobytes()
    views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": indices.nbytes})
    accessors.append({"bufferView": len(views) - 1, "componentType": 5125, "count": len(indices),
                      "type": "SCALAR"})
    blob += indices.tobytes()
    primitive = {"attributes": attributes, "indices": len(accessors) - 1, "mode": 4}
    doc = {"asset": {"version": "2.0"}, "scene": 0, "accessors": accessors, "bufferViews": views,
           "meshes": [{"name": "tri", "primitives": [primitive]}]}
    if materials:
        doc["materials"] = materials
        primitive["material"] = 0
    nodes = [{"mesh": 0}] if nodes is None else nodes
    children = {c for n in nodes for c in n.get("children", [])}
    doc["nodes"] = nodes
    doc["scenes"] = [{"nodes": [i for i in range(len(nodes)) if i not in children]}]
    if cameras:
        doc["cameras"] = cameras
    if extra:
        doc.update(extra)
    return write_gltf_document(path, doc, blob, glb)


def write_text(path, text):
    with open(path, "w") as fh:
        fh.write(text)
    return str(path)


def parse_obj_reference(path):
    """An independent reading of a triangle OBJ with v/vt/vn faces: per-corner arrays."""
    v, vt, vn, corners = [], [], [], []
    with open(path) as fh:
        for line in fh:
            p = line.split()
            if not p:
                continue
            if p[0] == "v":
                v.append([float(x) for x in p[1:4]])
            elif p[0] == "vt":
                vt.append([float(x) for x in p[1:3]])
            elif p[0] == "vn":
                vn.append([float(x) for x in p[1:4]])
            elif p[0] == "f":
                corners.append([[int(i) - 1 for i in ref.split("/")] for ref in p[1:]])
    c = np.array(corners)  # (m, 3, 3)
    return np.array(v)[c[..., 0]], np.array(vt)[c[..., 1]], np.array(vn)[c[..., 2]]


# ------------------------------------------------------------------------------------------------
# Spot (OBJ + MTL + texture)


@pytest.fixture(scope="module")
def spot():
    return load_scene(SPOT)


def test_spot_counts(spot):
    assert len(spot.meshes) == 1
    mesh, pose = spot.meshes[0]
    assert len(mesh.vertices) == 3225
    assert len(mesh.faces) == 5856
    assert spot.vertex_count == 3225 and spot.triangle_count == 5856
    np.testing.assert_array_equal(pose, np.eye(4))


def test_spot_geometry_normals_and_uvs_come_from_the_file(spot):
    mesh, _ = spot.meshes[0]
    assert mesh.normals is not None and mesh.uvs is not None
    pos, uv, nrm = parse_obj_reference(SPOT)
    np.testing.assert_array_equal(mesh.vertices[mesh.faces], pos)
    np.testing.assert_array_equal(mesh.uvs[mesh.faces], uv)  # trimesh's convention, kept as is
    np.testing.assert_array_equal(mesh.normals[mesh.faces], nrm)


def test_spot_material_exact_values(spot):
    mat = spot.meshes[0][0].material
    assert mat.name == "spot"
    assert mat.ambient.tolist() == [0.005, 0.005, 0.005]
    assert mat.diffuse.tolist() == [1.0, 1.0, 1.0]
    assert mat.specular.tolist() == [0.7937, 0.7937, 0.7937]
    assert mat.shininess == 150.0
    tex = mat.diffuse_texture
    assert tex is not None
    assert (tex.width, tex.height) == (1024, 1024)
    assert tex.colorspace == "srgb"
    assert os.path.basename(tex.path) == "spot_texture.png"


def test_spot_scene_level_defaults(spot):
    assert spot.lights == [] and spot.cameras == []
    assert spot.ambient.tolist() == [0.0, 0.0, 0.0]
    b = spot.bounds()
    pos, _, _ = parse_obj_reference(SPOT)
    np.testing.assert_array_equal(b, [pos.reshape(-1, 3).min(0), pos.reshape(-1, 3).max(0)])


def test_scene_load_classmethod_delegates():
    scene = rd.Scene.load(SPOT)
    assert scene.triangle_count == 5856


# ------------------------------------------------------------------------------------------------
# BoxTextured (glTF and GLB)


@pytest.mark.parametrize("path", [BOX_GLTF, BOX_GLB])
def test_box_textured(path):
    scene = load_scene(path)
    assert len(scene.meshes) == 1
    mesh, pose = scene.meshes[0]
    assert (len(mesh.vertices), len(mesh.faces)) == (24, 12)
    # the root node's matrix [1,0,0,0, 0,0,-1,0, 0,1,0,0, 0,0,0,1] (column-major): x stays,
    # model y -> world -z, model z -> world y
    expected = np.array([[1, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]], dtype=float)
    np.testing.assert_allclose(pose, expected, atol=1e-12)
    np.testing.assert_allclose(scene.bounds(), [[-0.5, -0.5, -0.5], [0.5, 0.5, 0.5]], atol=1e-6)
    assert mesh.normals is not None and mesh.uvs is not None
    mat = mesh.material
    assert mat.name == "Texture"
    tex = mat.diffuse_texture
    assert tex is not None and (tex.width, tex.height) == (211, 211)
    assert tex.colorspace == "srgb"
    # metallicFactor 0, roughness default 1, no baseColorFactor
    assert mat.diffuse.tolist() == [1.0, 1.0, 1.0]
    np.testing.assert_allclose(mat.specular, [0.04] * 3)
    assert mat.shininess == 1.0
    np.testing.assert_allclose(mat.ambient, [1.0] * 3)  # ka = kd


def test_box_sampler_wrap_modes():
    # the .gltf's sampler is wrapS MIRRORED_REPEAT (33648), wrapT CLAMP_TO_EDGE (33071), kept
    # per axis; the .glb's is REPEAT on both axes. Both: magFilter LINEAR, minFilter
    # NEAREST_MIPMAP_LINEAR (9986) -> "trilinear"
    tex = load_scene(BOX_GLTF).meshes[0][0].material.diffuse_texture
    assert (tex.wrap_s, tex.wrap_t) == ("mirror", "clamp") and tex.wrap == ("mirror", "clamp")
    assert tex.filter == "trilinear"
    tex = load_scene(BOX_GLB).meshes[0][0].material.diffuse_texture
    assert tex.wrap == "repeat" and (tex.wrap_s, tex.wrap_t) == ("repeat", "repeat")
    assert tex.filter == "trilinear"


def test_box_texture_texels_match_the_png():
    import imageio.v3 as iio

    from renderer.colorspace import srgb_to_linear

    tex = load_scene(BOX_GLB).meshes[0][0].material.diffuse_texture  # embedded (PIL, mode P)
    png = iio.imread(os.path.join(ROOT, "scenes", "box_textured", "CesiumLogoFlat.png"))[..., :3]
    expected = srgb_to_linear(png / 255.0)[::-1]  # rows bottom-up
    np.testing.assert_allclose(tex.texels, expected, atol=1e-6)


# ------------------------------------------------------------------------------------------------
# generated files


MULTI_MTL = """newmtl red
Ka 0.1 0 0
Kd 0.8 0.1 0.1
Ks 0.5 0.25 0.125
Ns 20
newmtl blue
Ka 0.01 0.02 0.03
Kd 0.1 0.2 0.9
Ks 0.3
Ns 64.5
"""

MULTI_OBJ = """mtllib multi.mtl
v 0 0 0
v 1 0 0
v 0 1 0
v 1 1 0
v 2 0 0
v 2 1 0
usemtl red
f 1 2 3
f 2 4 3
usemtl blue
f 2 5 6
f 2 6 4
f 4 6 3
"""


def test_multi_material_obj(tmp_path):
    write_text(tmp_path / "multi.mtl", MULTI_MTL)
    path = write_text(tmp_path / "multi.obj", MULTI_OBJ)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing is missing: no warning
        scene = load_scene(path)
    assert len(scene.meshes) == 2
    (red, _), (blue, _) = scene.meshes  # in the order the materials appear in the file
    assert red.material.name == "red" and blue.material.name == "blue"
    assert len(red.faces) == 2 and len(blue.faces) == 3
    np.testing.assert_array_equal(red.vertices[red.faces], np.array(
        [[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 1, 0], [0, 1, 0]]], dtype=float))
    np.testing.assert_array_equal(blue.vertices[blue.faces][0], [[1, 0, 0], [2, 0, 0], [2, 1, 0]])
    assert red.material.ambient.tolist() == [0.1, 0.0, 0.0]
    assert red.material.diffuse.tolist() == [0.8, 0.1, 0.1]
    assert red.material.specular.tolist() == [0.5, 0.25, 0.125]
    assert red.material.shininess == 20.0
    assert blue.material.ambient.tolist() == [0.01, 0.02, 0.03]
    assert blue.material.diffuse.tolist() == [0.1, 0.2, 0.9]
    assert blue.material.specular.tolist() == [0.3, 0.3, 0.3]
    assert blue.material.shininess == 64.5
    assert red.normals is None and blue.normals is None  # no vn in the file
    assert red.uvs is None
    assert scene.triangle_count == 5


def test_several_material_libraries(tmp_path):
    write_text(tmp_path / "a.mtl", "newmtl first\nKd 0.25 0.5 0.75\n")
    write_text(tmp_path / "b.mtl", "newmtl second\nKd 0.125 0.0625 1\n")
    path = write_text(tmp_path / "two.obj", "mtllib a.mtl b.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
                      "usemtl first\nf 1 2 3\nusemtl second\nf 3 2 1\n")
    scene = load_scene(path)
    assert [m.material.name for m, _ in scene.meshes] == ["first", "second"]
    assert scene.meshes[0][0].material.diffuse.tolist() == [0.25, 0.5, 0.75]
    assert scene.meshes[1][0].material.diffuse.tolist() == [0.125, 0.0625, 1.0]


def test_obj_without_mtl_gets_the_default_material(tmp_path):
    path = write_text(tmp_path / "plain.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n")
    scene = load_scene(path)
    mesh = scene.meshes[0][0]
    assert len(mesh.faces) == 2  # the quad is split
    assert mesh.material.name == "default"
    assert mesh.material.diffuse.tolist() == [0.8, 0.8, 0.8]
    assert mesh.normals is None and mesh.uvs is None


def test_obj_negative_indices(tmp_path):
    path = write_text(tmp_path / "neg.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n")
    mesh = load_scene(path).meshes[0][0]
    np.testing.assert_array_equal(mesh.vertices[mesh.faces[0]], TRIANGLE)


def test_missing_texture_warns_and_keeps_the_flat_colour(tmp_path):
    write_text(tmp_path / "m.mtl", "newmtl painted\nKd 0.2 0.4 0.6\nmap_Kd nowhere.png\n")
    path = write_text(tmp_path / "m.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\n"
                      "vt 1 0\nvt 0 1\nusemtl painted\nf 1/1 2/2 3/3\n")
    with pytest.warns(SceneLoadWarning) as record:
        scene = load_scene(path)
    messages = [str(w.message) for w in record]
    assert any("m.mtl" in m and "'painted'" in m and "nowhere.png" in m for m in messages), messages
    mat = scene.meshes[0][0].material
    assert mat.diffuse_texture is None
    assert mat.diffuse.tolist() == [0.2, 0.4, 0.6]


def test_missing_mtl_warns(tmp_path):
    path = write_text(tmp_path / "nolib.obj", "mtllib gone.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
                      "usemtl x\nf 1 2 3\n")
    with pytest.warns(SceneLoadWarning, match="gone.mtl"):
        scene = load_scene(path)
    assert scene.meshes[0][0].material.name == "default"


def test_texture_found_beside_the_mtl(tmp_path):
    import imageio.v3 as iio

    (tmp_path / "mat").mkdir()
    iio.imwrite(tmp_path / "mat" / "t.png", np.full((4, 8, 3), 255, np.uint8))
    write_text(tmp_path / "mat" / "m.mtl", "newmtl t\nmap_Kd -s 1 1 1 t.png\n")
    path = write_text(tmp_path / "m.obj", "mtllib mat/m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\n"
                      "usemtl t\nf 1/1 2/1 3/1\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mat = load_scene(path).meshes[0][0].material
    assert (mat.diffuse_texture.width, mat.diffuse_texture.height) == (8, 4)
    assert mat.diffuse.tolist() == [1.0, 1.0, 1.0]  # Kd defaults to 1 under a map_Kd


def test_obj_text_variants(tmp_path):
    # CRLF line ends, tabs, leading blanks, a comment that mentions mtllib before the real one,
    # and a single-value Ks (trimesh alone drops every material of such a library)
    write_text(tmp_path / "v.mtl", "newmtl shiny\r\nKd 0.5 0.25 0.125\r\nKs 0.75\r\nNs 10\r\n")
    text = ("# written by a tool that also reads mtllib files\r\n"
            "mtllib v.mtl\r\n  v\t0 0 0\r\nv 1\t0 0\r\n\tv 0 1 0\r\nusemtl shiny\r\nf\t1 2 3\r\n")
    path = tmp_path / "v.obj"
    path.write_bytes(text.encode())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scene = load_scene(path)
    mesh = scene.meshes[0][0]
    np.testing.assert_array_equal(mesh.vertices[mesh.faces[0]], TRIANGLE)
    assert mesh.material.name == "shiny"
    assert mesh.material.diffuse.tolist() == [0.5, 0.25, 0.125]
    assert mesh.material.specular.tolist() == [0.75, 0.75, 0.75]
    assert mesh.material.shininess == 10.0


def test_bad_mtl_value(tmp_path):
    write_text(tmp_path / "b.mtl", "newmtl m\nKd 0.5 half 0.5\n")
    path = write_text(tmp_path / "b.obj", "mtllib b.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n")
    with pytest.raises(SceneLoadError, match=r"b\.mtl: line 2: material 'm': Kd must be numbers"):
        load_scene(path)


def test_gltf_missing_image_warns_and_keeps_the_base_colour(tmp_path):
    mats = [{"name": "img", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
                                                     "baseColorFactor": [0.5, 0.25, 0.5, 1], "metallicFactor": 0}}]
    extra = {"textures": [{"source": 0}], "images": [{"uri": "gone.png"}]}
    with pytest.warns(SceneLoadWarning, match=r"material 'img': texture 'gone\.png' not found"):
        scene = load_scene(write_gltf(tmp_path / "mi.gltf", materials=mats, extra=extra))
    mat = scene.meshes[0][0].material
    assert mat.diffuse_texture is None and mat.diffuse.tolist() == [0.5, 0.25, 0.5]


def test_gltf_orthographic_camera_is_read(tmp_path):
    cams = [{"type": "orthographic", "orthographic": {"xmag": 2, "ymag": 1.5, "znear": 0.1, "zfar": 10}},
            {"type": "perspective", "perspective": {"yfov": 1.0, "znear": 0.5}}]
    path = write_gltf(tmp_path / "o.gltf", nodes=[{"mesh": 0}, {"camera": 0, "translation": [1, 2, 3]},
                                                  {"camera": 1}], cameras=cams)
    scene = load_scene(path)
    ortho, persp = scene.cameras
    assert ortho.projection == "orthographic" and (ortho.xmag, ortho.ymag) == (2.0, 1.5)
    assert (ortho.znear, ortho.zfar) == (0.1, 10.0) and ortho.position.tolist() == [1, 2, 3]
    assert persp.projection == "perspective" and persp.yfov == 1.0


def test_gltf_unknown_camera_type_is_skipped_with_a_warning(tmp_path):
    cams = [{"type": "fisheye"}, {"type": "perspective", "perspective": {"yfov": 1.0, "znear": 0.5}}]
    path = write_gltf(tmp_path / "o.gltf", nodes=[{"mesh": 0}, {"camera": 0}, {"camera": 1}], cameras=cams)
    with pytest.warns(SceneLoadWarning, match="fisheye"):
        scene = load_scene(path)
    assert len(scene.cameras) == 1 and scene.cameras[0].yfov == 1.0


def _quat_y(deg):
    a = math.radians(deg) / 2
    return [0.0, math.sin(a), 0.0, math.cos(a)]


TWO_CAMERAS = dict(
    nodes=[
        {"mesh": 0, "translation": [0.0, 0.0, -2.0]},
        {"camera": 0, "translation": [0.0, 1.0, 5.0]},
        # a parent that moves +10 in x, then a child camera turned 90 degrees about +Y
        {"translation": [10.0, 0.0, 0.0], "children": [3]},
        {"camera": 1, "translation": [5.0, 0.0, 0.0], "rotation": _quat_y(90.0)},
    ],
    cameras=[
        {"type": "perspective", "name": "front",
         "perspective": {"yfov": 0.8, "znear": 0.1, "zfar": 100.0, "aspectRatio": 1.5}},
        {"type": "perspective", "name": "side", "perspective": {"yfov": 0.5, "znear": 0.25}},
    ])


@pytest.mark.parametrize("glb", [False, True])
def test_gltf_with_two_cameras(tmp_path, glb):
    path = write_gltf(tmp_path / ("cams.glb" if glb else "cams.gltf"), glb=glb, **TWO_CAMERAS)
    scene = load_scene(path)
    # node translation applied to the mesh
    np.testing.assert_allclose(scene.bounds(), [[0, 0, -2], [1, 1, -2]])
    assert len(scene.cameras) == 2
    front, side = scene.cameras
    assert front.name == "front" and side.name == "side"
    np.testing.assert_allclose(front.pose, [[1, 0, 0, 0], [0, 1, 0, 1], [0, 0, 1, 5], [0, 0, 0, 1]],
                               atol=1e-12)
    assert front.yfov == 0.8 and front.znear == 0.1 and front.zfar == 100.0
    # R_y(90): local x -> world -z, local z -> world +x; the camera looks down its -Z = world -x
    np.testing.assert_allclose(side.pose, [[0, 0, 1, 15], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]],
                               atol=1e-7)
    np.testing.assert_allclose(-side.pose[:3, 2], [-1, 0, 0], atol=1e-7)
    assert side.yfov == 0.5 and side.znear == 0.25 and side.zfar is None  # no zfar: infinite


def test_gltf_matrix_node_and_hierarchy(tmp_path):
    # parent scales by 2 (matrix, column-major), child translates by (1, 0, 0)
    matrix = [2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 0, 0, 3, 1]
    path = write_gltf(tmp_path / "h.gltf", nodes=[{"matrix": matrix, "children": [1]},
                                                    {"mesh": 0, "translation": [1.0, 0.0, 0.0]}])
    scene = load_scene(path)
    np.testing.assert_allclose(scene.meshes[0][1], [[2, 0, 0, 2], [0, 2, 0, 0], [0, 0, 2, 3], [0, 0, 0, 1]])
    np.testing.assert_allclose(scene.bounds(), [[2, 0, 3], [4, 2, 3]])


def test_gltf_same_mesh_in_two_nodes(tmp_path):
    path = write_gltf(tmp_path / "inst.gltf", nodes=[{"mesh": 0}, {"mesh": 0, "translation": [0, 0, 1]}])
    scene = load_scene(path)
    assert len(scene.meshes) == 2 and scene.triangle_count == 2
    np.testing.assert_allclose(scene.bounds(), [[0, 0, 0], [1, 1, 1]])


def test_gltf_material_values_are_exact(tmp_path):
    mats = [{"name": "paint", "pbrMetallicRoughness": {
        "baseColorFactor": [0.3, 0.2, 0.1, 1.0], "metallicFactor": 0.5, "roughnessFactor": 0.5}}]
    scene = load_scene(write_gltf(tmp_path / "mat.gltf", materials=mats))
    mat = scene.meshes[0][0].material
    assert mat.name == "paint"
    assert mat.diffuse.tolist() == [0.3, 0.2, 0.1]  # not rounded to 8 bits as trimesh stores it
    np.testing.assert_allclose(mat.specular, [0.04 * 0.5 + 0.3 * 0.5, 0.04 * 0.5 + 0.2 * 0.5,
                                              0.04 * 0.5 + 0.1 * 0.5])
    assert mat.shininess == pytest.approx(2.0 / 0.25 ** 2 - 2.0)  # alpha = 0.25 -> 30
    np.testing.assert_allclose(mat.ambient, [0.3, 0.2, 0.1])  # ka = kd


def test_pbr_mapping_limits():
    smooth = pbr_to_blinn_phong([1, 1, 1], metallic=0.0, roughness=0.0)
    assert smooth.shininess == 1e4 and smooth.specular.tolist() == [0.04] * 3
    rough_metal = pbr_to_blinn_phong([0.5, 0.6, 0.7], metallic=None, roughness=None)  # spec defaults 1, 1
    assert rough_metal.shininess == 1.0
    assert rough_metal.specular.tolist() == [0.5, 0.6, 0.7]
    assert rough_metal.diffuse.tolist() == [0.5, 0.6, 0.7]


def test_gltf_file_normals_are_kept(tmp_path):
    normals = [[0, 0, 1], [0, 0.6, 0.8], [0.6, 0, 0.8]]
    scene = load_scene(write_gltf(tmp_path / "n.gltf", normals=normals))
    np.testing.assert_allclose(scene.meshes[0][0].normals, normals, atol=1e-7)
    scene = load_scene(write_gltf(tmp_path / "nn.gltf"))
    assert scene.meshes[0][0].normals is None


def test_gltf_punctual_lights(tmp_path):
    extra = {"extensionsUsed": ["KHR_lights_punctual"], "extensions": {"KHR_lights_punctual": {"lights": [
        {"type": "point", "color": [1.0, 0.5, 0.25], "intensity": 8.0},
        {"type": "directional", "intensity": 2.0}]}}}
    nodes = [{"mesh": 0},
             {"translation": [1, 2, 3], "extensions": {"KHR_lights_punctual": {"light": 0}}},
             {"rotation": _quat_y(90.0), "extensions": {"KHR_lights_punctual": {"light": 1}}}]
    scene = load_scene(write_gltf(tmp_path / "l.gltf", nodes=nodes, extra=extra))
    point, sun = scene.lights
    assert isinstance(point, rd.PointLight) and isinstance(sun, rd.DirectionalLight)
    np.testing.assert_allclose(point.position, [1, 2, 3])
    np.testing.assert_allclose(point.intensity, [8, 4, 2])
    np.testing.assert_allclose(sun.direction, [-1, 0, 0], atol=1e-7)
    np.testing.assert_allclose(sun.intensity, [2, 2, 2])
    assert load_scene(write_gltf(tmp_path / "l2.gltf", nodes=nodes, extra=extra), lights=False).lights == []


def test_scene_from_trimesh():
    import trimesh

    tm = trimesh.Trimesh(vertices=TRIANGLE, faces=[[0, 1, 2]], process=False)
    scene = scene_from_trimesh(tm)
    assert scene.triangle_count == 1
    np.testing.assert_array_equal(scene.meshes[0][0].vertices, TRIANGLE)
    ts = trimesh.Scene()
    ts.add_geometry(tm, transform=trimesh.transformations.translation_matrix([0, 0, 4]))
    scene = rd.Scene.from_trimesh(ts)
    np.testing.assert_allclose(scene.bounds(), [[0, 0, 4], [1, 1, 4]])
    with pytest.raises(TypeError):
        scene_from_trimesh("not a mesh")


# ------------------------------------------------------------------------------------------------
# bad input: the right exception type, one line naming the file


TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
BAD_OBJ = {
    "empty": ("", "empty"),
    "blank": ("\n  \n\t\n", "empty"),
    "no_faces": (TRI, "no triangles"),
    "comments_only": ("# nothing here\n", "no triangles"),
    "not_a_number": ("v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n", "line 2"),
    "two_coordinates": ("v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n", "line 2"),
    "index_too_big": (TRI + "f 1 2 4\n", "out of range"),
    "index_far_too_big": (TRI + "f 1 2 3\nf 1 2 99\n", "line 5"),
    "index_zero": (TRI + "f 0 1 2\n", "index 0"),
    "relative_too_far": (TRI + "f -1 -2 -4\n", "out of range"),
    "points_only": (TRI + "p 1 2 3\n", "points or lines only"),
    "lines_only": (TRI + "l 1 2 3\n", "points or lines only"),
    "face_with_two_vertices": (TRI + "f 1 2\n", "line 4"),
    "face_not_integer": (TRI + "f 1 2 x\n", "line 4"),
    "nan": ("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "NaN or Inf"),
    "inf": ("v 0 0 0\nv 1 -inf 0\nv 0 1 0\nf 1 2 3\n", "NaN or Inf"),
    "overflow": ("v 0 0 0\nv 1e999 0 0\nv 0 1 0\nf 1 2 3\n", "NaN or Inf"),
    "nan_unused_vertex": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan nan nan\nf 1 2 3\n", "NaN or Inf"),
}


@pytest.mark.parametrize("name", sorted(BAD_OBJ))
def test_bad_obj(tmp_path, name):
    text, fragment = BAD_OBJ[name]
    path = write_text(tmp_path / f"{name}.obj", text)
    with pytest.raises(SceneLoadError) as info:
        load_scene(path)
    message = str(info.value)
    assert isinstance(info.value, ValueError)
    assert "\n" not in message and path in message and fragment in message, message


def test_binary_obj(tmp_path):
    path = tmp_path / "bin.obj"
    path.write_bytes(b"\x00\x01\x02\xff" * 10)
    with pytest.raises(SceneLoadError, match="binary"):
        load_scene(path)


def _nan_positions():
    return [[0, 0, 0], [float("nan"), 0, 0], [0, 1, 0]]


BAD_GLTF = {
    "nan": (dict(positions=_nan_positions()), "NaN or Inf"),
    "inf": (dict(positions=[[0, 0, 0], [0, float("inf"), 0], [0, 1, 0]]), "NaN or Inf"),
    "index_out_of_range": (dict(indices=(0, 1, 5)), "out of range"),
    "no_meshes": (dict(extra={"meshes": []}), "no triangles"),
    "camera_bad_yfov": (dict(nodes=[{"mesh": 0}, {"camera": 0}],
                             cameras=[{"type": "perspective", "perspective": {"yfov": -1, "znear": 0.1}}]),
                        "camera 0"),
    "camera_missing": (dict(nodes=[{"mesh": 0}, {"camera": 3}]), "camera 3"),
    "node_cycle": (dict(nodes=[{"mesh": 0, "children": [1]}, {"children": [0]}],
                        extra={"scenes": [{"nodes": [0]}]}), "cycle"),
}


@pytest.mark.parametrize("glb", [False, True])
@pytest.mark.parametrize("name", sorted(BAD_GLTF))
def test_bad_gltf(tmp_path, name, glb):
    kwargs, fragment = BAD_GLTF[name]
    path = write_gltf(tmp_path / (name + (".glb" if glb else ".gltf")), glb=glb, **kwargs)
    with pytest.raises(SceneLoadError) as info:
        load_scene(path)
    message = str(info.value)
    assert "\n" not in message and path in message and fragment in message, message


@pytest.mark.parametrize("name, content, fragment", [
    ("empty.gltf", b"", "empty"),
    ("truncated.gltf", b'{"asset": {"version": "2.0"}, "meshes": [', "malformed glTF JSON"),
    ("array.gltf", b"[1, 2, 3]", "not an object"),
    ("no_asset.gltf", b'{"meshes": []}', "asset"),
    ("version1.gltf", b'{"asset": {"version": "1.0"}}', "version"),
    ("empty.glb", b"", "empty"),
    ("text.glb", b"hello, not a glb file", "bad header"),
    ("truncated.glb", b"glTF" + struct.pack("<II", 2, 1000) + b"\0" * 12, "truncated"),
])
def test_malformed_gltf_files(tmp_path, name, content, fragment):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(SceneLoadError) as info:
        load_scene(path)
    assert fragment in str(info.value) and str(path) in str(info.value)


def test_missing_buffer(tmp_path):
    path = write_gltf(tmp_path / "lost.gltf")
    os.remove(tmp_path / "lost.bin")
    with pytest.raises(FileNotFoundError) as info:
        load_scene(path)
    assert isinstance(info.value, SceneFileNotFoundError)
    assert "lost.bin" in str(info.value) and path in str(info.value)


def test_missing_file_and_unknown_extension(tmp_path):
    with pytest.raises(FileNotFoundError) as info:
        load_scene(tmp_path / "nothing.obj")
    assert str(tmp_path / "nothing.obj") in str(info.value)
    other = write_text(tmp_path / "mesh.3ds", "solid x\nendsolid x\n")
    with pytest.raises(SceneLoadError, match=r"unsupported file type '\.3ds'"):
        load_scene(other)
    with pytest.raises(SceneLoadError, match="folder"):
        load_scene(tmp_path)


# ------------------------------------------------------------------------------------------------
# the info report


def test_describe_spot(spot):
    text = describe(spot, SPOT)
    assert text.splitlines()[0] == f"scene: {SPOT}"
    assert ("  [0] spot.obj: 3225 vertices, 5856 triangles, material 'spot', normals from file, uvs"
            in text.splitlines())
    assert "total: 3225 vertices, 5856 triangles" in text
    assert "  'spot': ka 0.005, kd 1, ks 0.7937, shininess 150, diffuse texture 1024x1024" in text.splitlines()
    assert "  spot_texture.png 1024x1024 srgb wrap=repeat" in text.splitlines()
    assert "cameras: none" in text


def test_describe_cameras_and_bounds(tmp_path):
    scene = load_scene(write_gltf(tmp_path / "c.gltf", **TWO_CAMERAS))
    lines = describe(scene, "c.gltf").splitlines()
    assert "cameras: 2" in lines
    assert any(l.startswith("  [1] side: eye (15, 0, 0), looking along (-1, 0, 0)") and "zfar inf" in l
               for l in lines), lines
    assert "bounds: min (0, 0, -2) max (1, 1, -2)" in lines


# ------------------------------------------------------------------------------------------------
# glTF samplers (wrap per axis, filters), bad texture files


UV_TRIANGLE = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]


def _png_bytes(image):
    import io

    import imageio.v3 as iio

    buf = io.BytesIO()
    iio.imwrite(buf, np.asarray(image, dtype=np.uint8), extension=".png")
    return buf.getvalue()


def write_textured_gltf(path, sampler=None, image=None, embed=False, glb=False, texture=None,
                        base=(0.5, 0.25, 0.5, 1.0)):
    """A one-triangle glTF/GLB with UVs and a baseColorTexture: the image is `image` (PNG bytes;
    default a 2x2 white PNG), stored in a file "tex.png" beside the scene (uri) or, with `embed`,
    in a bufferView. `sampler` is the texture's sampler (None: no sampler), `texture` overrides
    the texture object. Returns the path."""
    path = str(path)
    image = _png_bytes(np.full((2, 2, 3), 255)) if image is None else image
    pos = np.asarray(TRIANGLE, dtype=np.float32)
    uv = np.asarray(UV_TRIANGLE, dtype=np.float32)
    idx = np.array([0, 1, 2], dtype=np.uint32)
    parts = [pos.tobytes(), uv.tobytes(), idx.tobytes()]
    if embed:
        parts.append(image)
    views, blob = [], b""
    for part in parts:
        blob += b"\0" * (-len(blob) % 4)
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(part)})
        blob += part
    accessors = [
        {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
         "min": pos.min(0).tolist(), "max": pos.max(0).tolist()},
        {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"},
        {"bufferView": 2, "componentType": 5125, "count": 3, "type": "SCALAR"},
    ]
    tex = {"source": 0} if texture is None else texture
    if sampler is not None and texture is None:
        tex["sampler"] = 0
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
           "meshes": [{"name": "tri", "primitives": [
               {"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2, "material": 0}]}],
           "materials": [{"name": "img", "pbrMetallicRoughness": {
               "baseColorTexture": {"index": 0}, "baseColorFactor": list(base), "metallicFactor": 0}}],
           "textures": [tex], "accessors": accessors, "bufferViews": views,
           "images": [{"bufferView": 3, "mimeType": "image/png"} if embed else {"uri": "tex.png"}]}
    if sampler is not None:
        doc["samplers"] = [sampler]
    if not embed:
        with open(os.path.join(os.path.dirname(path), "tex.png"), "wb") as fh:
            fh.write(image)
    return write_gltf_document(path, doc, blob, glb)


def _loaded_texture(path):
    return load_scene(path).meshes[0][0].material.diffuse_texture


@pytest.mark.parametrize("glb", [False, True], ids=["gltf", "glb"])
@pytest.mark.parametrize("sampler, wrap, filt", [
    (None, ("repeat", "repeat"), None),
    ({}, ("repeat", "repeat"), None),
    ({"wrapS": 33071, "wrapT": 10497}, ("clamp", "repeat"), None),
    ({"wrapS": 10497, "wrapT": 33648}, ("repeat", "mirror"), None),
    ({"wrapS": 33648, "wrapT": 33648}, ("mirror", "mirror"), None),
    ({"wrapT": 33071}, ("repeat", "clamp"), None),
    ({"minFilter": 9728}, ("repeat", "repeat"), "nearest"),
    ({"minFilter": 9729}, ("repeat", "repeat"), "bilinear"),
    ({"minFilter": 9729, "magFilter": 9729}, ("repeat", "repeat"), "bilinear"),
    ({"minFilter": 9729, "magFilter": 9728}, ("repeat", "repeat"), "nearest"),
    ({"minFilter": 9728, "magFilter": 9729}, ("repeat", "repeat"), "nearest"),
    ({"minFilter": 9984}, ("repeat", "repeat"), "trilinear"),
    ({"minFilter": 9985}, ("repeat", "repeat"), "trilinear"),
    ({"minFilter": 9986}, ("repeat", "repeat"), "trilinear"),
    ({"minFilter": 9987, "magFilter": 9728}, ("repeat", "repeat"), "trilinear"),
    ({"magFilter": 9728}, ("repeat", "repeat"), None),
    ({"magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33648}, ("clamp", "mirror"), "trilinear"),
])
def test_gltf_sampler_mapping(tmp_path, sampler, wrap, filt, glb):
    path = write_textured_gltf(tmp_path / ("s.glb" if glb else "s.gltf"), sampler=sampler, embed=glb, glb=glb)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # valid samplers: no warning
        tex = _loaded_texture(path)
    assert (tex.wrap_s, tex.wrap_t) == wrap
    assert tex.wrap == (wrap[0] if wrap[0] == wrap[1] else wrap)
    assert tex.filter == filt


@pytest.mark.parametrize("sampler, wrap, filt, fragment", [
    ({"wrapS": "33071"}, ("repeat", "repeat"), None, "wrapS '33071'"),
    ({"wrapS": 12345, "wrapT": 33071}, ("repeat", "clamp"), None, "wrapS 12345"),
    ({"wrapT": None, "wrapS": 33648}, ("mirror", "repeat"), None, "wrapT None"),
    ({"wrapS": 33071.0}, ("repeat", "repeat"), None, "wrapS 33071.0"),
    ({"minFilter": 9729.5}, ("repeat", "repeat"), None, "minFilter 9729.5"),
    ({"minFilter": True}, ("repeat", "repeat"), None, "minFilter True"),
    ({"minFilter": 1234, "magFilter": 9728}, ("repeat", "repeat"), None, "minFilter 1234"),
    ({"minFilter": 9729, "magFilter": "nearest"}, ("repeat", "repeat"), "bilinear", "magFilter 'nearest'"),
    ({"minFilter": [9728]}, ("repeat", "repeat"), None, "minFilter [9728]"),
])
def test_gltf_invalid_sampler_values_warn_and_take_the_defaults(tmp_path, sampler, wrap, filt, fragment):
    path = write_textured_gltf(tmp_path / "bad.gltf", sampler=sampler)
    with pytest.warns(SceneLoadWarning) as record:
        tex = _loaded_texture(path)
    messages = [str(w.message) for w in record]
    assert any(fragment in m and "sampler 0" in m and path in m for m in messages), messages
    assert (tex.wrap_s, tex.wrap_t) == wrap and tex.filter == filt


@pytest.mark.parametrize("texture, samplers, fragment", [
    ({"source": 0, "sampler": 3}, [{"wrapS": 33071}], "sampler 3"),
    ({"source": 0, "sampler": "0"}, [{"wrapS": 33071}], "sampler '0'"),
    ({"source": 0, "sampler": 0}, [42], "sampler 0"),
    ({"source": 0, "sampler": -1}, [{"wrapS": 33071}], "sampler -1"),
])
def test_gltf_sampler_that_does_not_exist_warns(tmp_path, texture, samplers, fragment):
    path = write_textured_gltf(tmp_path / "ns.gltf", texture=texture)
    with open(path) as fh:
        doc = json.load(fh)
    doc["samplers"] = samplers
    with open(path, "w") as fh:
        json.dump(doc, fh)
    with pytest.warns(SceneLoadWarning, match=fragment):
        tex = _loaded_texture(path)
    assert tex is not None and tex.wrap == "repeat" and tex.filter is None


def test_gltf_texture_that_does_not_exist_warns(tmp_path):
    path = write_textured_gltf(tmp_path / "nt.gltf")
    with open(path) as fh:
        doc = json.load(fh)
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"] = 7
    with open(path, "w") as fh:
        json.dump(doc, fh)
    with pytest.warns(SceneLoadWarning, match="texture 7"):
        mat = load_scene(path).meshes[0][0].material
    assert mat.diffuse_texture is None and mat.diffuse.tolist() == [0.5, 0.25, 0.5]


def test_describe_prints_wrap_pairs_and_own_filters(tmp_path):
    path = write_textured_gltf(tmp_path / "d.gltf", sampler={"wrapS": 33071, "wrapT": 10497, "minFilter": 9728})
    assert "  tex.png 2x2 srgb wrap=clamp/repeat filter=nearest" in describe(load_scene(path)).splitlines()
    path = write_textured_gltf(tmp_path / "e.gltf", sampler={"wrapS": 33648, "wrapT": 33648})
    assert "  tex.png 2x2 srgb wrap=mirror" in describe(load_scene(path)).splitlines()
    lines = describe(load_scene(BOX_GLTF)).splitlines()
    assert "  CesiumLogoFlat.png 211x211 srgb wrap=mirror/clamp filter=trilinear" in lines


def test_converter_shares_textures_per_wrap_pair_and_filter(tmp_path):
    import imageio.v3 as iio

    from renderer.loading.textures import TextureCache

    iio.imwrite(tmp_path / "t.png", np.full((2, 3, 3), 128, np.uint8))
    textures = TextureCache()
    a = textures.from_path(str(tmp_path / "t.png"), "clamp")
    assert textures.from_path(str(tmp_path / "t.png"), ("clamp", "clamp")) is a
    b = textures.from_path(str(tmp_path / "t.png"), ("clamp", "repeat"), "nearest")
    c = textures.from_path(str(tmp_path / "t.png"), ("clamp", "repeat"))
    assert b is not a and c is not b and b.filter == "nearest" and c.filter is None
    assert a.texels is b.texels is c.texels  # one decoded image


def _render_flat_triangle(scene):
    scene.add(rd.DirectionalLight(direction=(0, 0, -1), intensity=(1, 1, 1)))
    camera = rd.Camera.look_at(eye=(0.3, 0.3, 3), target=(0.3, 0.3, 0), yfov=math.radians(30), znear=0.1, zfar=10)
    return rd.render(scene, camera, width=16, height=16)


@pytest.mark.parametrize("kind", ["gltf", "glb"])
def test_missing_gltf_image_warns_and_the_render_goes_on(tmp_path, kind):
    path = write_textured_gltf(tmp_path / f"gone.{kind}", glb=kind == "glb")
    os.remove(tmp_path / "tex.png")
    with pytest.warns(SceneLoadWarning) as record:
        scene = load_scene(path)
    messages = [str(w.message) for w in record]
    assert any(path in m and "'img'" in m and "'tex.png' not found" in m for m in messages), messages
    mat = scene.meshes[0][0].material
    assert mat.diffuse_texture is None and mat.diffuse.tolist() == [0.5, 0.25, 0.5]
    frame = _render_flat_triangle(scene)
    r, g, b = frame.color[8, 8]  # n.l = 1: the flat base colour plus a grey highlight
    assert abs((r - g) - 0.25) < 1e-3 and abs(r - b) < 1e-5


def test_missing_obj_texture_the_render_goes_on(tmp_path):
    write_text(tmp_path / "m.mtl", "newmtl painted\nKd 0.5 0.25 0.5\nKs 0 0 0\nmap_Kd nowhere.png\n")
    path = write_text(tmp_path / "m.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\n"
                      "vt 1 0\nvt 0 1\nusemtl painted\nf 1/1 2/2 3/3\n")
    with pytest.warns(SceneLoadWarning, match="texture 'nowhere.png' not found"):
        scene = load_scene(path)
    frame = _render_flat_triangle(scene)
    np.testing.assert_allclose(frame.color[8, 8], [0.5, 0.25, 0.5], atol=1e-4)


BAD_IMAGES = {
    "corrupt": _png_bytes(np.zeros((4, 4, 3)))[:41] + b"garbage!" * 16,
    "zero-byte": b"",
    "text": b"this is not an image\n",
    "too wide": _png_bytes(np.zeros((1, 16385))),
}


@pytest.mark.parametrize("what", BAD_IMAGES)
def test_unusable_gltf_image_file_is_an_error_naming_it(tmp_path, what):
    path = write_textured_gltf(tmp_path / "b.gltf", image=BAD_IMAGES[what])
    with pytest.raises(SceneLoadError) as info:
        load_scene(path)
    message = str(info.value)
    assert str(tmp_path / "tex.png") in message and "'img'" in message, message
    assert "\n" not in message
    if what == "too wide":
        assert "16384" in message
    if what == "zero-byte":
        assert "empty" in message


@pytest.mark.parametrize("what", ["corrupt", "text", "too wide"])
def test_unusable_embedded_glb_image_is_an_error_naming_it(tmp_path, what):
    path = write_textured_gltf(tmp_path / "b.glb", image=BAD_IMAGES[what], embed=True, glb=True)
    with pytest.raises(SceneLoadError) as info:
        load_scene(path)
    message = str(info.value)
    assert message.startswith(path) and "'img'" in message and "image 0" in message, message
    assert "\n" not in message
    if what == "too wide":
        assert "16384" in message


# ------------------------------------------------------------------------------------------------
# glTF TANGENT (read from the accessors: trimesh drops it)


def write_tangent_gltf(path, positions, normals, tangents, indices, uvs=None, *, container="gltf",
                       interleaved=False, tangent_type=5126, tangent_accessor=None, name="quad",
                       extra_primitives=()):
    """A one-mesh glTF with POSITION, NORMAL (unless None), TEXCOORD_0 (optional) and TANGENT
    (unless None). container: "gltf" (.bin beside it), "data-uri" (buffer embedded in the JSON)
    or "glb". `interleaved` stores all vertex attributes in one bufferView with a byteStride
    (with 4 bytes of padding per vertex); otherwise one tightly packed bufferView each.
    tangent_type: 5126 float, 5122 / 5120 normalized short / byte. `tangent_accessor` updates the
    TANGENT accessor's JSON. `extra_primitives`: (positions, normals, tangents, indices) tuples
    for more primitives of the same mesh, tightly packed. Returns the path."""
    import base64

    path = str(path)
    blob = bytearray()
    views, accessors = [], []

    def add_view(data, stride=None):
        blob.extend(b"\0" * (-len(blob) % 4))
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)})
        if stride:
            views[-1]["byteStride"] = stride
        blob.extend(data)
        return len(views) - 1

    def add_accessor(view, count, kind, type_, offset=0, **more):
        accessors.append({"bufferView": view, "componentType": kind, "count": count, "type": type_,
                          **({"byteOffset": offset} if offset else {}), **more})
        return len(accessors) - 1

    def tangent_bytes(t):
        t = np.asarray(t, dtype=np.float64)
        if tangent_type == 5126:
            return t.astype("<f4").tobytes(), {}
        scale, dt = {5122: (32767, "<i2"), 5120: (127, "<i1")}[tangent_type]
        return np.round(t * scale).astype(dt).tobytes(), {"normalized": True}

    def primitive(pos, nrm, tan, idx, uv, interleave):
        pos = np.asarray(pos, dtype="<f4")
        attrs = {}
        extras = {"min": pos.min(0).tolist(), "max": pos.max(0).tolist()}
        if interleave:
            columns = [("POSITION", pos.tobytes(), 12, 5126, "VEC3", extras)]
            if nrm is not None:
                columns.append(("NORMAL", np.asarray(nrm, "<f4").tobytes(), 12, 5126, "VEC3", {}))
            if uv is not None:
                columns.append(("TEXCOORD_0", np.asarray(uv, "<f4").tobytes(), 8, 5126, "VEC2", {}))
            if tan is not None:
                data, more = tangent_bytes(tan)
                columns.append(("TANGENT", data, len(data) // len(pos), tangent_type, "VEC4", more))
            stride = sum(c[2] for c in columns) + 4  # padding: the stride is not the element size
            stride += -stride % 4
            rows = bytearray()
            for i in range(len(pos)):
                for _, data, size, *_ in columns:
                    rows.extend(data[i * size:(i + 1) * size])
                rows.extend(b"\0" * (stride - sum(c[2] for c in columns)))
            view = add_view(bytes(rows), stride=stride)
            offset = 0
            for key, _, size, kind, type_, more in columns:
                attrs[key] = add_accessor(view, len(pos), kind, type_, offset, **more)
                offset += size
        else:
            attrs["POSITION"] = add_accessor(add_view(pos.tobytes()), len(pos), 5126, "VEC3", **extras)
            if nrm is not None:
                attrs["NORMAL"] = add_accessor(add_view(np.asarray(nrm, "<f4").tobytes()), len(pos),
                                               5126, "VEC3")
            if uv is not None:
                attrs["TEXCOORD_0"] = add_accessor(add_view(np.asarray(uv, "<f4").tobytes()), len(pos),
                                                   5126, "VEC2")
            if tan is not None:
                data, more = tangent_bytes(tan)
                attrs["TANGENT"] = add_accessor(add_view(data), len(tan), tangent_type, "VEC4", **more)
        idx = np.asarray(idx, dtype="<u4").reshape(-1)
        index = add_accessor(add_view(idx.tobytes()), len(idx), 5125, "SCALAR")
        return {"attributes": attrs, "indices": index, "mode": 4}

    prims = [primitive(positions, normals, tangents, indices, uvs, interleaved)]
    if tangent_accessor and "TANGENT" in prims[0]["attributes"]:
        accessors[prims[0]["attributes"]["TANGENT"]].update(tangent_accessor)
    for pos, nrm, tan, idx in extra_primitives:
        prims.append(primitive(pos, nrm, tan, idx, None, False))
    prims[0]["material"] = 0  # trimesh reads TEXCOORD_0 only for a primitive with a material
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
           "meshes": [{"name": name, "primitives": prims}], "accessors": accessors, "bufferViews": views,
           "materials": [{"name": "plain", "pbrMetallicRoughness": {"metallicFactor": 0.0}}]}
    blob = bytes(blob) + b"\0" * (-len(blob) % 4)
    if container == "data-uri":
        doc["buffers"] = [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64,"
                           + base64.b64encode(blob).decode()}]
        with open(path, "w") as fh:
            json.dump(doc, fh)
        return path
    return write_gltf_document(path, doc, blob, container == "glb")


def _tangent_quad():
    """Six vertices with distinct per-vertex tangents: a quad split in two triangles, vertex 4 a
    duplicate of vertex 0's position (with other tangents: a weld would lose them), vertex 5 used
    by no face; the indices do not visit the vertices in order."""
    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 0], [2, 2, 2]], np.float64)
    nrm = np.tile([0.0, 0.0, 1.0], (6, 1))
    angles = np.radians([0, 30, 60, 90, 135, 200])
    tan = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(6), [1, -1, 1, -1, -1, 1]])
    idx = [2, 3, 4, 1, 2, 0]
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [0.5, 0.5]], np.float64)
    return pos, nrm, tan, idx, uv


@pytest.mark.parametrize("interleaved", [False, True], ids=["packed", "interleaved"])
@pytest.mark.parametrize("container", ["gltf", "data-uri", "glb"])
def test_gltf_tangents_are_loaded_exactly_in_vertex_order(tmp_path, container, interleaved):
    pos, nrm, tan, idx, uv = _tangent_quad()
    ext = ".glb" if container == "glb" else ".gltf"
    path = write_tangent_gltf(tmp_path / f"t{ext}", pos, nrm, tan, idx, uv, container=container,
                              interleaved=interleaved)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SceneLoadWarning)
        mesh = load_scene(path).meshes[0][0]
    # trimesh (process=False, maintain_order=True) kept the file's vertices and their order ...
    np.testing.assert_array_equal(mesh.vertices, pos)
    np.testing.assert_array_equal(mesh.faces.reshape(-1), idx)
    np.testing.assert_array_equal(mesh.uvs, np.column_stack([uv[:, 0], 1 - uv[:, 1]]))  # V flipped
    # ... so the file's tangents line up with them, exactly
    assert mesh.tangents.dtype == np.float32 and mesh.tangents.shape == (6, 4)
    np.testing.assert_array_equal(mesh.tangents, tan.astype(np.float32))
    assert not mesh.tangents.flags.writeable


def test_gltf_tangents_per_primitive(tmp_path):
    pos, nrm, tan, idx, uv = _tangent_quad()
    tri = np.array([[0, 0, 1], [1, 0, 1], [0, 1, 1]], np.float64)
    tri_tan = [[0, 1, 0, -1], [0, 0.6, 0.8, 1], [0.8, 0.6, 0, -1]]
    path = write_tangent_gltf(tmp_path / "two.gltf", pos, nrm, tan, idx, uv,
                              extra_primitives=[(tri, np.tile([0, 0, 1.0], (3, 1)), tri_tan, [0, 1, 2]),
                                                (tri, np.tile([0, 0, 1.0], (3, 1)), None, [0, 1, 2])])
    scene = load_scene(path)
    meshes = [m for m, _ in scene.meshes]
    assert len(meshes) == 3
    by_count = {len(m.vertices): m for m in meshes}
    np.testing.assert_array_equal(by_count[6].tangents, tan.astype(np.float32))
    with_tangents = [m for m in meshes if len(m.vertices) == 3 and m.tangents is not None]
    assert len(with_tangents) == 1
    np.testing.assert_array_equal(with_tangents[0].tangents, np.asarray(tri_tan, np.float32))


@pytest.mark.parametrize("kind, scale", [(5122, 32767), (5120, 127)], ids=["short", "byte"])
def test_gltf_quantized_tangents_are_normalized(tmp_path, kind, scale):
    pos, nrm, tan, idx, uv = _tangent_quad()
    path = write_tangent_gltf(tmp_path / "q.glb", pos, nrm, tan, idx, uv, container="glb",
                              interleaved=True, tangent_type=kind)
    mesh = load_scene(path).meshes[0][0]
    expected = np.maximum(np.round(tan * scale) / scale, -1.0)
    np.testing.assert_allclose(mesh.tangents, expected, atol=1e-7)
    np.testing.assert_array_equal(mesh.tangents[:, 3], tan[:, 3])


def test_gltf_tangent_w_is_snapped_to_its_sign(tmp_path):
    pos, nrm, tan, idx, uv = _tangent_quad()
    tan[:, 3] = [0.999, -0.5, 1, -1, 0, 2]
    mesh = load_scene(write_tangent_gltf(tmp_path / "w.gltf", pos, nrm, tan, idx, uv)).meshes[0][0]
    np.testing.assert_array_equal(mesh.tangents[:, 3], [1, -1, 1, -1, 1, 1])
    np.testing.assert_array_equal(mesh.tangents[:, :3], tan[:, :3].astype(np.float32))


def test_gltf_without_tangents_has_none(tmp_path):
    pos, nrm, _, idx, uv = _tangent_quad()
    mesh = load_scene(write_tangent_gltf(tmp_path / "n.gltf", pos, nrm, None, idx, uv)).meshes[0][0]
    assert mesh.tangents is None


def test_gltf_tangents_without_normals_are_ignored_with_a_warning(tmp_path):
    pos, _, tan, idx, uv = _tangent_quad()
    path = write_tangent_gltf(tmp_path / "nn.gltf", pos, None, tan, idx, uv)
    with pytest.warns(SceneLoadWarning, match="TANGENT ignored.*no NORMAL"):
        mesh = load_scene(path).meshes[0][0]
    assert mesh.tangents is None


@pytest.mark.parametrize("accessor, fragment", [
    ({"count": 5}, "5 tangents for 6 vertices"),
    ({"type": "VEC3", "count": 8}, "not a 4-component type"),
    ({"componentType": 5125}, "componentType 5125"),
    ({"normalized": False}, "not normalized"),
    ({"sparse": {"count": 1}}, "sparse"),
])
def test_gltf_unusable_tangent_accessor_warns_and_loads_the_mesh(tmp_path, accessor, fragment):
    pos, nrm, tan, idx, uv = _tangent_quad()
    kind = 5122 if "normalized" in accessor else 5126
    path = write_tangent_gltf(tmp_path / "bad.gltf", pos, nrm, tan, idx, uv, tangent_type=kind,
                              tangent_accessor=accessor)
    with pytest.warns(SceneLoadWarning) as record:
        scene = load_scene(path)
    messages = [str(w.message) for w in record if issubclass(w.category, SceneLoadWarning)]
    assert any(fragment in m and "TANGENT ignored" in m and path in m for m in messages), messages
    assert all("\n" not in m for m in messages)
    mesh = scene.meshes[0][0]
    assert mesh.tangents is None
    np.testing.assert_array_equal(mesh.vertices, pos)


def test_gltf_non_finite_tangents_are_ignored_with_a_warning(tmp_path):
    pos, nrm, tan, idx, uv = _tangent_quad()
    tan[2, 0] = np.nan
    with pytest.warns(SceneLoadWarning, match="NaN or Inf"):
        mesh = load_scene(write_tangent_gltf(tmp_path / "nan.gltf", pos, nrm, tan, idx, uv)).meshes[0][0]
    assert mesh.tangents is None


def test_gltf_tangents_are_dropped_when_the_vertices_do_not_match_the_file(tmp_path):
    """The guard behind the alignment: a mesh whose vertices are not the file's POSITION values in
    order (as if trimesh had merged or reordered them) gets no tangents, with a warning."""
    from renderer.loading import gltf_attributes, gltf_buffers

    pos, nrm, tan, idx, uv = _tangent_quad()
    path = write_tangent_gltf(tmp_path / "order.gltf", pos, nrm, tan, idx, uv)
    with open(path) as fh:
        header = json.load(fh)
    with open(path, "rb") as fh:
        data = fh.read()
    buffers = gltf_buffers.GltfBuffers(header, data, False, str(tmp_path))
    primitive = header["meshes"][0]["primitives"][0]
    same = rd.Mesh(pos, np.reshape(idx, (-1, 3)), normals=nrm, name="quad")
    np.testing.assert_array_equal(gltf_attributes.gltf_tangents(path, same, primitive, buffers),
                                  tan.astype(np.float32))
    perm = np.array([1, 0, 2, 3, 4, 5])
    inv = np.argsort(perm)
    reordered = rd.Mesh(pos[perm], inv[np.reshape(idx, (-1, 3))], normals=nrm[perm], name="quad")
    with pytest.warns(SceneLoadWarning, match="not the file's POSITION values in file order"):
        assert gltf_attributes.gltf_tangents(path, reordered, primitive, buffers) is None
    welded = rd.Mesh(pos[:4], np.where(np.reshape(idx, (-1, 3)) == 4, 0, np.reshape(idx, (-1, 3))),
                     normals=nrm[:4], name="quad")
    with pytest.warns(SceneLoadWarning, match="not the file's POSITION values"):
        assert gltf_attributes.gltf_tangents(path, welded, primitive, buffers) is None


def test_gltf_missing_tangent_buffer_file_warns(tmp_path):
    """A TANGENT accessor in a second buffer whose file is missing after trimesh loaded: warned."""
    pos, nrm, tan, idx, uv = _tangent_quad()
    path = write_tangent_gltf(tmp_path / "buf.gltf", pos, nrm, tan, idx, uv)
    with open(path) as fh:
        doc = json.load(fh)
    doc["buffers"].append({"byteLength": 96, "uri": "gone.bin"})
    views = doc["bufferViews"]
    views.append({"buffer": 1, "byteOffset": 0, "byteLength": 96})
    doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["TANGENT"]]["bufferView"] = len(views) - 1
    from renderer.loading import gltf_attributes, gltf_buffers

    with open(path, "w") as fh:
        json.dump(doc, fh)
    buffers = gltf_buffers.GltfBuffers(doc, b"", False, str(tmp_path))
    mesh = rd.Mesh(pos, np.reshape(idx, (-1, 3)), normals=nrm, name="quad")
    with pytest.warns(SceneLoadWarning, match="TANGENT ignored.*gone.bin"):
        assert gltf_attributes.gltf_tangents(path, mesh, doc["meshes"][0]["primitives"][0], buffers) is None


def test_gltf_tangents_of_a_mesh_used_by_two_nodes(tmp_path):
    pos, nrm, tan, idx, uv = _tangent_quad()
    path = write_tangent_gltf(tmp_path / "inst.glb", pos, nrm, tan, idx, uv, container="glb")
    with open(path, "rb") as fh:
        data = fh.read()
    # rewrite the JSON chunk with two nodes using mesh 0
    js_len = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + js_len])
    doc["nodes"] = [{"mesh": 0}, {"mesh": 0, "translation": [3, 0, 0]}]
    doc["scenes"] = [{"nodes": [0, 1]}]
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    rest = data[20 + js_len:]
    with open(path, "wb") as fh:
        fh.write(struct.pack("<4sII", b"glTF", 2, 20 + len(js) + len(rest)) + struct.pack("<I4s", len(js), b"JSON")
                 + js + rest)
    scene = load_scene(path)
    assert len(scene.meshes) == 2 and scene.meshes[0][0] is scene.meshes[1][0]
    np.testing.assert_array_equal(scene.meshes[0][0].tangents, tan.astype(np.float32))


@pytest.mark.parametrize("accessor, fragment", [
    ({"count": 7}, "runs past the end of bufferView"),
    ({"byteOffset": 8}, "runs past the end of bufferView"),
    ({"bufferView": 99}, "no bufferView"),
])
def test_gltf_accessor_reader_checks_bounds(tmp_path, accessor, fragment):
    """trimesh itself rejects such files (a SceneLoadError); our reader says what is wrong too."""
    from renderer.loading import gltf_buffers

    pos, nrm, tan, idx, uv = _tangent_quad()
    path = write_tangent_gltf(tmp_path / "b.gltf", pos, nrm, tan, idx, uv, tangent_accessor=accessor)
    with open(path) as fh:
        doc = json.load(fh)
    index = doc["meshes"][0]["primitives"][0]["attributes"]["TANGENT"]
    buffers = gltf_buffers.GltfBuffers(doc, b"", False, str(tmp_path))
    with pytest.raises(ValueError, match=fragment):
        buffers.accessor(index, 4, normalize=True)
    if "bufferView" not in accessor:
        with pytest.raises(SceneLoadError):
            load_scene(path)


def test_gltf_accessor_reader_strides_and_offsets(tmp_path):
    """An interleaved view with padding: every attribute read back through its byteOffset and
    byteStride, whatever the alignment."""
    from renderer.loading import gltf_buffers

    pos, nrm, tan, idx, uv = _tangent_quad()
    path = write_tangent_gltf(tmp_path / "s.gltf", pos, nrm, tan, idx, uv, interleaved=True)
    with open(path) as fh:
        doc = json.load(fh)
    attrs = doc["meshes"][0]["primitives"][0]["attributes"]
    assert doc["bufferViews"][doc["accessors"][attrs["TANGENT"]]["bufferView"]]["byteStride"] > 48
    buffers = gltf_buffers.GltfBuffers(doc, b"", False, str(tmp_path))
    np.testing.assert_array_equal(buffers.accessor(attrs["POSITION"], 3, normalize=False), pos)
    np.testing.assert_array_equal(buffers.accessor(attrs["NORMAL"], 3, normalize=False), nrm)
    np.testing.assert_array_equal(buffers.accessor(attrs["TEXCOORD_0"], 2, normalize=False), uv)
    np.testing.assert_array_equal(buffers.accessor(attrs["TANGENT"], 4, normalize=True),
                                  tan.astype(np.float32))


# ------------------------------------------------------------------------------------------------
# surface detail maps


def test_obj_bump_and_normal_maps_are_linear_with_the_bump_scale(tmp_path):
    import imageio.v3 as iio

    codes = np.full((4, 4, 3), 128, np.uint8)
    for name in ("h.png", "n.png", "d.png", "kd.png"):
        iio.imwrite(tmp_path / name, codes)
    write_text(tmp_path / "m.mtl", "newmtl detailed\nmap_Kd kd.png\nmap_Bump -bm 0.25 h.png\n"
                                   "norm n.png\ndisp d.png\n")
    write_text(tmp_path / "m.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\n"
                                   "vt 0 1\nusemtl detailed\nf 1/1 2/2 3/3\n")
    mat = load_scene(str(tmp_path / "m.obj")).meshes[0][0].material
    assert mat.bump_scale == 0.25
    for tex in (mat.bump_texture, mat.normal_texture, mat.displacement_texture):
        assert tex is not None and tex.colorspace == "linear"
        np.testing.assert_allclose(tex.texels, 128 / 255, atol=1e-7)
    assert mat.diffuse_texture.colorspace == "srgb"


def test_obj_missing_bump_map_warns_and_renders_without_it(tmp_path):
    write_text(tmp_path / "m.mtl", "newmtl b\nbump gone.png\n")
    write_text(tmp_path / "m.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl b\nf 1 2 3\n")
    with pytest.warns(SceneLoadWarning, match=r"bump map 'gone\.png' not found"):
        mat = load_scene(str(tmp_path / "m.obj")).meshes[0][0].material
    assert mat.bump_texture is None


def test_gltf_normal_texture_and_scale(tmp_path):
    import imageio.v3 as iio

    iio.imwrite(tmp_path / "n.png", np.full((2, 2, 3), (128, 128, 255), np.uint8))
    extra = {"textures": [{"source": 0}], "images": [{"uri": "n.png"}]}
    mats = [{"name": "bumpy", "pbrMetallicRoughness": {"metallicFactor": 0},
             "normalTexture": {"index": 0, "scale": 0.5}}]
    path = write_gltf(tmp_path / "n.gltf", materials=mats, extra=extra)
    mat = load_scene(path).meshes[0][0].material
    assert mat.normal_scale == 0.5 and mat.normal_texture.colorspace == "linear"
    np.testing.assert_allclose(mat.normal_texture.texels[0, 0], [128 / 255, 128 / 255, 1.0], atol=1e-7)
