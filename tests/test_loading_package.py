"""What `renderer.loading` reads from where: glTF materials from the file's JSON, tied to each
primitive by the primitive's own material index; images and buffer files read once; normals passed
on only when the file has them; and the package's public names."""
from __future__ import annotations

import copy as copy_module
import io
import math
import os

import numpy as np
import pytest
from PIL import Image

import renderer as rd
import renderer.loading
from renderer.loading import load_scene
from test_loading import write_gltf, write_gltf_document

# two triangles, A on the left and B on the right, 3 units in front of the default camera
TRI_A = np.array([[-1.6, -0.5, -3.0], [-0.4, -0.5, -3.0], [-1.0, 0.6, -3.0]], np.float32)
TRI_B = TRI_A + np.array([2.0, 0.0, 0.0], np.float32)
CAMERA = rd.Camera(pose=np.eye(4), yfov=math.radians(60), znear=0.1)


def gltf_doc(positions, meshes, materials, extra=None):
    """A glTF document and its buffer: accessor k is POSITION k of `positions` (each (n, 3)),
    `meshes` a list of (name or None, [(accessor, mode, material or None), ...])."""
    blob, accessors, views = b"", [], []
    for p in positions:
        p = np.asarray(p, np.float32)
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": p.nbytes})
        accessors.append({"bufferView": len(views) - 1, "componentType": 5126, "count": len(p),
                          "type": "VEC3", "min": p.min(0).tolist(), "max": p.max(0).tolist()})
        blob += p.tobytes()
    doc = {"asset": {"version": "2.0"}, "scene": 0, "accessors": accessors, "bufferViews": views,
           "materials": materials, "meshes": []}
    for name, prims in meshes:
        mesh = {"primitives": [dict({"attributes": {"POSITION": a}, "mode": mode},
                                    **({} if m is None else {"material": m})) for a, mode, m in prims]}
        if name is not None:
            mesh["name"] = name
        doc["meshes"].append(mesh)
    doc["nodes"] = [{"mesh": i} for i in range(len(meshes))]
    doc["scenes"] = [{"nodes": list(range(len(meshes)))}]
    doc.update(extra or {})
    return doc, blob


def twin_materials():
    """Two materials a name-and-colour match cannot tell apart: the same name, base colours that
    round to the same 8 bits (0.5 and 0.5001 -> 128), but not the same material."""
    return [{"name": "paint", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.2, 0.2, 1.0]},
             "extensions": {"KHR_materials_unlit": {}}},
            {"name": "paint", "pbrMetallicRoughness": {"baseColorFactor": [0.5001, 0.2, 0.2, 1.0]},
             "emissiveFactor": [0.0, 0.6, 0.0], "doubleSided": True,
             "extensions": {"KHR_materials_unlit": {}}}]


@pytest.mark.parametrize("glb", [False, True])
def test_each_primitive_gets_its_own_material_when_names_and_colours_agree(tmp_path, glb):
    # A LINE_STRIP primitive (which trimesh does not read) first: a reproduction of trimesh's
    # names that counts it would pair B with material 0 and A with material 1
    doc, blob = gltf_doc([TRI_B[:2], TRI_B, TRI_A],
                         [("paint", [(0, 3, 0), (1, 4, 1)]), ("paint", [(2, 4, 0)])], twin_materials())
    path = write_gltf_document(str(tmp_path / ("twins.glb" if glb else "twins.gltf")), doc, blob, glb)
    scene = load_scene(path)
    by_x = {round(float(m.vertices[:, 0].mean())): m for m, _ in scene.meshes}
    a, b = by_x[-1], by_x[1]
    assert a.material.name == b.material.name == "paint"
    np.testing.assert_array_equal(a.material.diffuse, [0.5, 0.2, 0.2])
    np.testing.assert_array_equal(b.material.diffuse, [0.5001, 0.2, 0.2])  # the file's float, not 128 / 255
    np.testing.assert_array_equal(a.material.emission, [0, 0, 0])
    np.testing.assert_array_equal(b.material.emission, [0, 0.6, 0])
    assert not a.material.double_sided and b.material.double_sided
    # and it shows: unlit, A is its base colour, B adds its green emission
    frame = rd.render(scene, CAMERA, 32, 32)
    ids = {id(m): k for k, (m, _) in enumerate(scene.meshes)}  # one triangle per mesh
    for mesh, green in ((a, 0.2), (b, 0.8)):
        pixels = frame.color[frame.triangle_id == ids[id(mesh)]]
        assert len(pixels) > 10
        np.testing.assert_allclose(np.median(pixels, axis=0), [0.5, green, 0.2], atol=2e-3)


def test_materials_without_a_name_are_told_apart_by_index(tmp_path):
    doc, blob = gltf_doc([TRI_A, TRI_B], [(None, [(0, 4, 0), (1, 4, 1)])],
                         [{"pbrMetallicRoughness": {"baseColorFactor": [0.1, 0.2, 0.3, 1.0]}},
                          {"pbrMetallicRoughness": {"baseColorFactor": [0.1, 0.2, 0.30001, 1.0]}}])
    scene = load_scene(write_gltf_document(str(tmp_path / "unnamed.gltf"), doc, blob, False))
    (a, _), (b, _) = scene.meshes
    assert (a.name, b.name) == ("GLTF", "GLTF_1")  # trimesh's names for an unnamed mesh's primitives
    assert (a.material.name, b.material.name) == ("material 0", "material 1")
    np.testing.assert_array_equal(b.material.diffuse, [0.1, 0.2, 0.30001])


def test_a_material_shared_by_primitives_is_one_material(tmp_path):
    doc, blob = gltf_doc([TRI_A, TRI_B], [("m", [(0, 4, 0)]), ("m", [(1, 4, 0)])], twin_materials()[:1])
    scene = load_scene(write_gltf_document(str(tmp_path / "shared.gltf"), doc, blob, False))
    (a, _), (b, _) = scene.meshes
    assert a is not b and a.material is b.material


def test_meshes_keep_their_order_last_node_first(tmp_path):
    """The order trimesh's reader gave (it walked the flattened nodes as a stack): mesh, instance
    and triangle ids depend on it."""
    doc, blob = gltf_doc([TRI_A, TRI_B], [("a", [(0, 4, None)]), ("b", [(1, 4, None), (0, 4, None)])], [])
    doc["nodes"].append({"mesh": 0, "translation": [0, 2, 0]})
    doc["scenes"] = [{"nodes": [0, 1, 2]}]
    scene = load_scene(write_gltf_document(str(tmp_path / "order.gltf"), doc, blob, False))
    assert [(m.name, float(pose[1, 3])) for m, pose in scene.meshes] == [
        ("a", 2.0), ("b", 0.0), ("b_1", 0.0), ("a", 0.0)]
    assert scene.meshes[0][0] is scene.meshes[3][0]


def _png(color):
    out = io.BytesIO()
    Image.new("RGB", (4, 4), color).save(out, format="PNG")
    return out.getvalue()


def test_images_are_read_once_and_only_by_the_loader(tmp_path, monkeypatch):
    """An embedded image used by two materials and a normal map is opened once; an image file is
    read by its Texture alone (trimesh is given no images: it used to read every one)."""
    from renderer.loading import gltf_buffers

    png = _png((200, 40, 40))
    Image.new("RGB", (2, 2), (10, 20, 30)).save(tmp_path / "file.png")
    doc, blob = gltf_doc([TRI_A, TRI_B, TRI_A + [0, 1, 0]], [("m", [(0, 4, 0), (1, 4, 1), (2, 4, 2)])],
                         [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
                          {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}},
                           "normalTexture": {"index": 0}},
                          {"pbrMetallicRoughness": {"baseColorTexture": {"index": 1}}}],
                         {"textures": [{"source": 0}, {"source": 1}],
                          "images": [{"bufferView": 3, "mimeType": "image/png"}, {"uri": "file.png"}]})
    doc["bufferViews"].append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(png)})
    path = write_gltf_document(str(tmp_path / "img.glb"), doc, blob + png, True)
    opened, read = [], []
    real_open, real_read = Image.open, gltf_buffers.read_referenced

    def counting_open(source, *args, **kwargs):
        if isinstance(source, io.BytesIO):
            opened.append(source)
        return real_open(source, *args, **kwargs)

    def counting_read(file_path, *args, **kwargs):  # trimesh's way to the files
        read.append(os.path.basename(file_path))
        return real_read(file_path, *args, **kwargs)

    monkeypatch.setattr(Image, "open", counting_open)
    monkeypatch.setattr(gltf_buffers, "read_referenced", counting_read)
    with pytest.warns(rd.loading.SceneLoadWarning, match="no texture coordinates"):
        scene = load_scene(path)
    (a, _), (b, _), (c, _) = scene.meshes
    assert len(opened) == 1 and read == []
    assert a.material.diffuse_texture is b.material.diffuse_texture
    assert b.material.normal_texture is not None and b.material.normal_texture.colorspace == "linear"
    assert os.path.basename(c.material.diffuse_texture.path) == "file.png"


def test_a_buffer_file_is_read_once(tmp_path, monkeypatch):
    """trimesh and the loader's own accessors (TANGENT here) share the .bin's bytes."""
    from renderer.loading import gltf_buffers
    from test_loading import _tangent_quad, write_tangent_gltf

    pos, nrm, tan, idx, uv = _tangent_quad()
    path = write_tangent_gltf(tmp_path / "t.gltf", pos, nrm, tan, idx, uv)
    reads = []
    real_read = gltf_buffers.read_referenced

    def counting_read(file_path, *args, **kwargs):
        reads.append(os.path.basename(file_path))
        return real_read(file_path, *args, **kwargs)

    monkeypatch.setattr(gltf_buffers, "read_referenced", counting_read)
    mesh = load_scene(path).meshes[0][0]
    np.testing.assert_array_equal(mesh.tangents, tan.astype(np.float32))
    assert reads == ["t.bin"]


# ------------------------------------------------------------------------------------------------
# normals: the file's, or None


NORMALS = [[0.0, 0.0, 1.0], [0.0, 0.6, 0.8], [0.6, 0.0, 0.8]]


def test_gltf_normals_are_the_files_or_none(tmp_path):
    with_normals = load_scene(write_gltf(tmp_path / "n.gltf", normals=NORMALS)).meshes[0][0]
    np.testing.assert_allclose(with_normals.normals, NORMALS, atol=1e-7)
    assert load_scene(write_gltf(tmp_path / "plain.gltf")).meshes[0][0].normals is None
    # a NORMAL accessor that is not one normal per vertex is no normals (trimesh drops it)
    assert load_scene(write_gltf(tmp_path / "short.gltf", normals=NORMALS[:2])).meshes[0][0].normals is None


def _ply(path, normals: bool, encoding: str):
    import trimesh

    mesh = trimesh.Trimesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float), [[0, 1, 2]],
                           vertex_normals=NORMALS if normals else None, process=False)
    with open(path, "wb") as fh:
        fh.write(trimesh.exchange.ply.export_ply(mesh, encoding=encoding, vertex_normal=normals))
    return str(path)


@pytest.mark.parametrize("encoding", ["ascii", "binary"])
def test_ply_normals_are_the_files_or_none(tmp_path, encoding):
    with_normals = load_scene(_ply(tmp_path / "n.ply", True, encoding)).meshes[0][0]
    np.testing.assert_allclose(with_normals.normals, NORMALS, atol=1e-6)
    without = load_scene(_ply(tmp_path / "plain.ply", False, encoding)).meshes[0][0]
    assert without.normals is None  # the renderer computes them, with the mesh's normal_weighting


def test_ply_header_normals():
    from renderer.loading.geometry_files import ply_vertex_normals

    head = "ply\nformat ascii 1.0\nelement vertex 7\nproperty float x\nproperty float y\nproperty float z\n"
    assert ply_vertex_normals((head + "property float nx\nproperty float ny\nproperty float nz\n"
                               "element face 1\nproperty list uchar int vertex_indices\nend_header\n").encode()) == 7
    assert ply_vertex_normals((head + "property float nx\nproperty float ny\nend_header\n").encode()) is None
    # nx, ny, nz of another element are not vertex normals
    assert ply_vertex_normals((head + "element face 1\nproperty float nx\nproperty float ny\n"
                               "property float nz\nend_header\n").encode()) is None
    assert ply_vertex_normals(b"ply\nformat ascii 1.0\nelement vertex x\nend_header\n") is None
    assert ply_vertex_normals(b"solid stl\n") is None


def test_stl_and_off_have_no_file_normals(tmp_path):
    import trimesh

    box = trimesh.creation.box()
    _ = box.vertex_normals  # computed by trimesh: not the file's
    for name, data in (("b.stl", trimesh.exchange.stl.export_stl(box)),
                       ("a.stl", trimesh.exchange.stl.export_stl_ascii(box)),
                       ("o.off", trimesh.exchange.off.export_off(box))):
        with open(tmp_path / name, "wb" if isinstance(data, bytes) else "w") as fh:
            fh.write(data)
        assert load_scene(str(tmp_path / name)).meshes[0][0].normals is None, name


def test_scene_from_trimesh_takes_the_objects_normals():
    import trimesh

    given = trimesh.Trimesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float), [[0, 1, 2]],
                            vertex_normals=NORMALS, process=False)
    np.testing.assert_allclose(rd.Scene.from_trimesh(given).meshes[0][0].normals, NORMALS)
    sphere = trimesh.creation.icosphere(subdivisions=1)
    np.testing.assert_allclose(rd.Scene.from_trimesh(sphere).meshes[0][0].normals, sphere.vertex_normals)


# ------------------------------------------------------------------------------------------------
# the package


def test_public_names_stay_importable_from_renderer_loading():
    from renderer.loading import (DEFAULT_MATERIAL, SUPPORTED_EXTENSIONS, SceneFileNotFoundError,  # noqa: F401
                                  SceneLoadError, SceneLoadWarning, load_scene, pbr_to_blinn_phong,
                                  scene_from_trimesh)

    assert issubclass(SceneLoadError, ValueError) and issubclass(SceneFileNotFoundError, FileNotFoundError)
    assert set(renderer.loading.__all__) == {
        "DEFAULT_MATERIAL", "SUPPORTED_EXTENSIONS", "SceneFileNotFoundError", "SceneLoadError",
        "SceneLoadWarning", "load_scene", "pbr_to_blinn_phong", "scene_from_trimesh"}
    assert set(SUPPORTED_EXTENSIONS) == {".obj", ".gltf", ".glb", ".ply", ".stl", ".off"}
    # the modules the package docstring lists
    import importlib

    for name in ("errors", "textures", "materials", "mtl", "obj", "obj_reader", "gltf", "gltf_prepare",
                 "gltf_buffers", "gltf_materials", "gltf_attributes", "gltf_nodes", "geometry_files",
                 "trimesh_scene", "scene_files", "file_access"):
        module = importlib.import_module(f"renderer.loading.{name}")
        assert f"`{name}`" in renderer.loading.__doc__ and module.__doc__, name


def test_the_trimesh_copy_is_one_tagged_mesh_per_primitive():
    from renderer.loading.gltf_prepare import PRIMITIVE_KEY, for_trimesh

    doc, _ = gltf_doc([TRI_A, TRI_B], [("m", [(0, 4, 1), (1, 3, 0)]), (None, [(1, 4, None)])],
                      twin_materials(), {"textures": [{"source": 0}], "images": [{"uri": "x.png"}],
                                         "samplers": [{}]})
    before = copy_module.deepcopy(doc)
    copy = for_trimesh(doc, read_indices=None)
    assert [m.get("name") for m in copy["meshes"]] == ["m", "m", None]
    assert [m["extras"][PRIMITIVE_KEY] for m in copy["meshes"]] == [[0, 0], [0, 1], [1, 0]]
    assert [p["material"] for m in copy["meshes"] for p in m["primitives"] if "material" in p] == [1, 0]
    assert copy["materials"] == [{}, {}] and not {"textures", "images", "samplers"} & set(copy)
    assert copy["nodes"] == [{"mesh": 0}, {"mesh": 1}, {"mesh": 2}]
    assert doc == before  # the file's document is left as it was
