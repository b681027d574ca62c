"""Sparse accessors, KHR_mesh_quantization, and EXT_meshopt_compression / KHR_meshopt_compression,
on files glTF Transform's command line wrote (tests/data/gltf_compressed/README.md says how).

Every file is the scene of source.glb stored another way. A lossless form (sparse, meshopt
decoded against meshoptimizer's own decoder) must load to the same arrays and the same frame,
bit for bit; a quantized one to the source's world-space geometry within half a quantization
step (the node transform dequantizing the positions), and to its frame within a few thousandths
(a few hundredths with 8-bit UVs) wherever the same triangle is drawn.
What cannot be read is one line that names the file; `renderer render` exits 2 without a
traceback. The frames use one kernel variant, the one tests/test_vertex_colors.py compiles
(Phong, a bilinear diffuse texture, vertex colours, the triangle id AOV).
"""
from __future__ import annotations

import json
import math
import shutil
import struct
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import renderer as rd
from renderer.cli import main as cli_main
from renderer.loading import SceneLoadError, SceneLoadWarning
from renderer.loading.gltf_buffers import GltfBuffers

DATA = Path(__file__).parent / "data" / "gltf_compressed"
CAMERA = rd.Camera.look_at(eye=(0.0, 0.0, 2.8), target=(0.0, 0.0, 0.0), yfov=math.radians(45))
MESHOPT_FILES = ["meshopt.glb", "meshopt_khr.gltf"]


def _load(path):
    """The scene of `path` and the SceneLoadWarnings its loading gave."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = rd.Scene.load(path)
    return scene, [str(w.message) for w in caught if issubclass(w.category, SceneLoadWarning)]


def _frame(scene):
    scene.ambient = np.array([0.1, 0.1, 0.1])
    scene.add(rd.PointLight((1.0, 2.0, 3.0), (8.0, 8.0, 8.0)))
    return rd.render(scene, CAMERA, 48, 48, texture_filter="bilinear", aovs=("triangle_id",))


def _document(path):
    """(JSON document, BIN chunk) of a GLB file, or (document, b"") of a .gltf."""
    data = Path(path).read_bytes()
    if data[:4] != b"glTF":
        return json.loads(data), b""
    length = struct.unpack_from("<I", data, 12)[0]
    offset = 20 + length
    bin_length = struct.unpack_from("<I", data, offset)[0]
    return json.loads(data[20:20 + length]), data[offset + 8:offset + 8 + bin_length]


def _write_glb(path, doc, blob):
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    blob = blob + b"\0" * (-len(blob) % 4)
    body = struct.pack("<I4s", len(js), b"JSON") + js + struct.pack("<I4s", len(blob), b"BIN\0") + blob
    Path(path).write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body)
    return str(path)


def _assert_refused(capsys, path, tmp_path, fragment):
    """`renderer render path` exits 2 with one error line naming the file and `fragment`, no
    traceback and no image."""
    capsys.readouterr()
    status = cli_main(["render", str(path), "-o", str(tmp_path / "out.png"), "--size", "16x16"])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert status == 2 and len(lines) == 1 and lines[0].startswith("renderer: error: "), err
    assert str(path) in lines[0] and fragment in lines[0] and "Traceback" not in err
    assert not (tmp_path / "out.png").exists()


@pytest.fixture(scope="module")
def source():
    scene, messages = _load(DATA / "source.glb")
    assert not messages
    return scene, _frame(_load(DATA / "source.glb")[0])


def _assert_frames_agree(frame, reference, bound, ids=None):
    """Colours within `bound` wherever both frames show the same triangle (`ids` maps the
    reference's triangle ids to the frame's; the same ids when None). An edge the quantization
    moved may hand a pixel to the neighbouring triangle (across a UV seam, or the silhouette's
    background), on at most 1 % of the pixels."""
    expected = reference.triangle_id if ids is None else \
        np.where(reference.triangle_id >= 0, ids[np.maximum(reference.triangle_id, 0)], -1)
    same = frame.triangle_id == expected
    assert same.mean() > 0.99, (~same).sum()
    assert (expected >= 0).mean() > 0.3  # (the frame shows the scene, not the background)
    error = np.abs(frame.color - reference.color).max(axis=2)[same]
    assert error.max() < bound, error.max()


def _assert_same_meshes(a, b):
    """Scenes `a` and `b` place the same meshes with the same poses, array for array."""
    assert [m.name for m, _ in a.meshes] == [m.name for m, _ in b.meshes]
    for (ma, pa), (mb, pb) in zip(a.meshes, b.meshes):
        np.testing.assert_array_equal(pa, pb)
        for attr in ("vertices", "faces", "normals", "uvs", "tangents", "colors"):
            x, y = getattr(ma, attr), getattr(mb, attr)
            assert (x is None) == (y is None), (ma.name, attr)
            if x is not None:
                np.testing.assert_array_equal(x, y, err_msg=f"{ma.name}.{attr}")


# ------------------------------------------------------------------------------------------------
# sparse accessors


@pytest.mark.parametrize("name", ["sparse.glb", "sparse_all.glb"])
def test_sparse_files_load_and_render_as_the_source(source, name):
    doc, _ = _document(DATA / name)
    sparse = [a["name"] for a in doc["accessors"] if "sparse" in a]
    if name == "sparse.glb":  # the one accessor gltf-transform found mostly zero
        assert sparse == ["ribbon_color"]
    else:  # positions, normals, tangents, UVs, colours, indices: everything trimesh and we read
        assert len(sparse) == len(doc["accessors"]) and not any("bufferView" in a for a in doc["accessors"])
    scene, messages = _load(DATA / name)
    assert not messages
    _assert_same_meshes(source[0], scene)
    assert scene.meshes[0][0].colors[:, :3].any()  # the ribbon's colours came through, not zeros
    np.testing.assert_array_equal(_frame(scene).color, source[1].color)


def _quad_with_sparse_base(tmp_path, sparse_edit=None):
    """A .gltf quad (two triangles) whose POSITION, NORMAL, TEXCOORD_0, COLOR_0 and indices
    accessors have a base bufferView and sparse substitutions over it; returns (path, the values
    the substitutions give: positions, normals, uvs (glTF's), colours, faces)."""
    base_pos = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
    base_nrm = np.tile(np.float32([0, 0, 1]), (4, 1))
    base_uv = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)
    base_col = np.ones((4, 3), np.float32)
    base_idx = np.array([0, 1, 2, 0, 2, 3], np.uint16)
    subs = [  # (accessor, indices, values): vertex 2 moved up, its normal tilted, the second triangle turned
        (0, np.uint8([2]), np.float32([[1.0, 1.5, 0.25]])),
        (1, np.uint16([2]), np.float32([[0, 0.6, 0.8]])),
        (2, np.uint32([0, 3]), np.float32([[0.25, 0.75], [0.5, 0.5]])),
        (3, np.uint8([1, 2]), np.float32([[1, 0, 0], [0, 0, 1]])),
        (4, np.uint16([4, 5]), np.uint16([3, 2])),
    ]
    blob, views = b"", []

    def put(arr):
        nonlocal blob
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": arr.nbytes})
        blob += arr.tobytes() + b"\0" * (-arr.nbytes % 4)
        return len(views) - 1

    accessors = []
    for arr, kind in ((base_pos, "VEC3"), (base_nrm, "VEC3"), (base_uv, "VEC2"), (base_col, "VEC3"),
                      (base_idx, "SCALAR")):
        accessors.append({"bufferView": put(arr), "componentType": 5123 if arr.dtype == np.uint16 else 5126,
                          "count": len(arr), "type": kind})
    for a, at, values in subs:
        accessors[a]["sparse"] = {"count": len(at),
                                  "indices": {"bufferView": put(at), "componentType":
                                              {1: 5121, 2: 5123, 4: 5125}[at.itemsize]},
                                  "values": {"bufferView": put(values)}}
    accessors[0].update(min=[0, 0, 0], max=[1, 1.5, 0.25])
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
           "meshes": [{"name": "quad", "primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1,
                                                                       "TEXCOORD_0": 2, "COLOR_0": 3},
                                                        "indices": 4, "material": 0}]}],
           "materials": [{}], "accessors": accessors, "bufferViews": views,
           "buffers": [{"uri": "quad.bin", "byteLength": len(blob)}]}
    if sparse_edit:
        sparse_edit(doc)
    (tmp_path / "quad.bin").write_bytes(blob)
    (tmp_path / "quad.gltf").write_text(json.dumps(doc))
    pos, nrm, uv, col, idx = base_pos.copy(), base_nrm.copy(), base_uv.copy(), base_col.copy(), base_idx.copy()
    for target, (a, at, values) in zip((pos, nrm, uv, col, idx), subs):
        target[at] = values
    return str(tmp_path / "quad.gltf"), (pos, nrm, uv, col, idx.reshape(-1, 3))


def test_sparse_substitutions_over_a_base_buffer_view(tmp_path):
    path, (pos, nrm, uv, col, faces) = _quad_with_sparse_base(tmp_path)
    scene, messages = _load(path)
    assert not messages
    mesh = scene.meshes[0][0]
    np.testing.assert_array_equal(mesh.vertices, pos)
    np.testing.assert_array_equal(mesh.faces, faces)
    assert faces[1].tolist() == [0, 3, 2]  # (the substituted triangle, not the base's [0, 2, 3])
    np.testing.assert_allclose(mesh.normals, nrm, rtol=0, atol=1e-7)
    np.testing.assert_array_equal(mesh.uvs, np.column_stack([uv[:, 0], 1.0 - uv[:, 1]]))
    np.testing.assert_array_equal(mesh.colors[:, :3], col)


@pytest.mark.parametrize("edit, fragment", [
    (lambda d: d["accessors"][0]["sparse"].update(count=5), "sparse count 5 is not 1 to the accessor's count 4"),
    (lambda d: d["accessors"][1]["sparse"]["indices"].update(componentType=5126), "componentType 5126"),
    (lambda d: d["accessors"][0]["sparse"].pop("values"), "needs 'indices' and 'values'"),
    (lambda d: d["accessors"][4]["sparse"]["indices"].update(byteOffset=400), "runs past the end"),
    (lambda d: d["accessors"][2]["sparse"]["values"].update(bufferView=99), "no bufferView 99"),
])
def test_malformed_sparse_geometry_is_one_line_naming_the_file(tmp_path, capsys, edit, fragment):
    path, _ = _quad_with_sparse_base(tmp_path, edit)
    with pytest.raises(SceneLoadError) as info:
        rd.Scene.load(path)
    message = str(info.value)
    assert message.startswith(path) and fragment in message and "\n" not in message
    _assert_refused(capsys, path, tmp_path, fragment)


def test_sparse_indices_must_increase_and_stay_in_range(tmp_path):
    path, _ = _quad_with_sparse_base(tmp_path)
    doc = json.loads(Path(path).read_text())
    blob = bytearray((tmp_path / "quad.bin").read_bytes())
    sparse = doc["accessors"][2]["sparse"]  # TEXCOORD_0's, indices [0, 3] as uint32
    start = doc["bufferViews"][sparse["indices"]["bufferView"]]["byteOffset"]
    for at, fragment in (([3, 0], "do not strictly increase"), ([0, 4], "index 4 is past")):
        blob[start:start + 8] = np.uint32(at).tobytes()
        (tmp_path / "quad.bin").write_bytes(bytes(blob))
        buffers = GltfBuffers(doc, b"", False, str(tmp_path))
        with pytest.raises(ValueError, match=fragment):
            buffers.accessor(2, 2, normalize=False)


# ------------------------------------------------------------------------------------------------
# KHR_mesh_quantization


def _world(mesh, pose):
    """World-space vertices and unit normals of a placed mesh, (n, 3) float64 each."""
    vertices = mesh.vertices @ pose[:3, :3].T + pose[:3, 3]
    normals = mesh.normals @ np.linalg.inv(pose[:3, :3])
    return vertices, normals / np.linalg.norm(normals, axis=1, keepdims=True)


@pytest.mark.parametrize("name, bits", [
    ("quantized.glb", {"position": 14, "normal": 10, "texcoord": 12, "color": 8}),
    ("quantized8.glb", {"position": 8, "normal": 8, "texcoord": 8, "color": 8}),
])
def test_quantized_files_are_the_source_within_half_a_step(source, name, bits):
    doc, _ = _document(DATA / name)
    assert "KHR_mesh_quantization" in doc["extensionsRequired"]
    kinds = {a["name"]: (a["componentType"], a.get("normalized")) for a in doc["accessors"]}
    assert all(kinds[f"sphere_{k}"][0] in (5120, 5121, 5122, 5123) and kinds[f"sphere_{k}"][1]
               for k in ("position", "tangent", "uv", "color"))
    scene, messages = _load(DATA / name)
    assert not messages

    def half_step(b, signed=True):  # of a normalized integer of b bits, glTF's c / (2^(b-1) - 1)
        return 0.5 / ((1 << (b - 1 if signed else b)) - 1) * 1.001

    reference = source[0]
    for (ma, pa), (mb, pb) in zip(reference.meshes, scene.meshes):
        assert ma.name == mb.name
        np.testing.assert_array_equal(mb.faces, ma.faces)
        if ma.name == "sphere":  # stored in [-1, 1]: the node's scale brings the radius back
            assert np.abs(mb.vertices).max() > 0.99 and not np.allclose(pa, pb)
        va, na = _world(ma, pa)
        vb, nb = _world(mb, pb)
        # every mesh of this scene lies within a unit radius and no node enlarges it, so a
        # world-space error vector is at most sqrt(3) half steps of the normalized grid
        assert np.linalg.norm(va - vb, axis=1).max() <= math.sqrt(3) * half_step(bits["position"])
        # normals: unit length after decoding, within a step of direction
        np.testing.assert_allclose(np.linalg.norm(mb.normals, axis=1), 1.0, rtol=0, atol=1e-6)
        angle = np.arccos(np.clip((na * nb).sum(axis=1), -1.0, 1.0))
        assert angle.max() <= math.sqrt(3) * half_step(bits["normal"])
        assert np.abs(mb.colors - ma.colors).max() <= half_step(bits["color"], signed=False)
        if ma.uvs is not None:  # 12 bits stored as 16 round twice: a whole step
            assert np.abs(mb.uvs - ma.uvs).max() <= 2 * half_step(bits["texcoord"], signed=False)
            assert np.abs(mb.tangents[:, :3] - ma.tangents[:, :3]).max() <= half_step(bits["normal"])
            np.testing.assert_array_equal(mb.tangents[:, 3], ma.tangents[:, 3])
    # 8-bit UVs move the checker's edges by a hundredth of a texel
    _assert_frames_agree(_frame(scene), source[1], 3e-3 if bits["texcoord"] > 8 else 0.03)


def _quantized_quad(tmp_path, component, normalized):
    """A quad whose POSITION and TEXCOORD_0 are integers of `component` (normalized or not),
    dequantized as KHR_mesh_quantization says: by its node's matrix, and by a texture transform;
    its NORMAL normalized bytes not quite of unit length. Returns (path, world vertices, UVs in
    the renderer's convention)."""
    top = {5120: 127, 5121: 255, 5122: 32767, 5123: 65535}[component]
    dtype = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16}[component]
    q = np.array([[0, 0, 0], [top, 0, 0], [top, top, 0], [0, top, 0]])
    positions = q.astype(dtype)
    uvs = q[:, :2].astype(dtype)
    normals = np.tile(np.int8([3, -2, 120]), (4, 1))
    blob, views = b"", []
    for arr in (positions, normals, uvs, np.array([0, 1, 2, 0, 2, 3], np.uint16)):
        view = {"buffer": 0, "byteOffset": len(blob)}
        if arr.ndim == 2:  # vertex data: each element padded to 4 bytes, as the extension asks
            stride = -(-arr.shape[1] * arr.itemsize // 4) * 4
            arr = np.concatenate([arr, np.zeros((len(arr), stride // arr.itemsize - arr.shape[1]), arr.dtype)], 1)
            view["byteStride"] = stride
        view["byteLength"] = arr.nbytes
        views.append(view)
        blob += arr.tobytes() + b"\0" * (-arr.nbytes % 4)
    scale = 1.0 if normalized else 1.0 / top  # the values in [0, 1] either way, then the node's
    matrix = np.diag([2.0 * scale, 2.0 * scale, 2.0 * scale, 1.0])
    matrix[:3, 3] = [-1.0, -1.0, -3.0]
    flag = {"normalized": True} if normalized else {}
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"mesh": 0, "matrix": matrix.T.reshape(-1).tolist()}],
           "extensionsUsed": ["KHR_mesh_quantization", "KHR_texture_transform"],
           "extensionsRequired": ["KHR_mesh_quantization", "KHR_texture_transform"],
           "meshes": [{"name": "quad", "primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2},
                                                        "indices": 3, "material": 0}]}],
           "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {
               "index": 0, "extensions": {"KHR_texture_transform": {"scale": [scale, scale]}}}}}],
           "textures": [{"source": 0}], "images": [{"uri": "t.png"}],
           "accessors": [dict({"bufferView": 0, "componentType": component, "count": 4, "type": "VEC3",
                               "min": q.min(0).tolist(), "max": q.max(0).tolist()}, **flag),
                         {"bufferView": 1, "componentType": 5120, "normalized": True, "count": 4, "type": "VEC3"},
                         dict({"bufferView": 2, "componentType": component, "count": 4, "type": "VEC2"}, **flag),
                         {"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"}],
           "bufferViews": views, "buffers": [{"uri": "q.bin", "byteLength": len(blob)}]}
    from PIL import Image

    Image.new("RGB", (2, 2), (200, 100, 50)).save(tmp_path / "t.png")
    (tmp_path / "q.bin").write_bytes(blob)
    (tmp_path / "q.gltf").write_text(json.dumps(doc))
    unit = q / top
    world = 2.0 * unit + [-1.0, -1.0, -3.0]
    return str(tmp_path / "q.gltf"), world, np.column_stack([unit[:, 0], 1.0 - unit[:, 1]])


@pytest.mark.parametrize("normalized", [True, False], ids=["normalized", "integers"])
@pytest.mark.parametrize("component", [5120, 5121, 5122, 5123], ids=["byte", "ubyte", "short", "ushort"])
def test_every_quantized_type_the_extension_allows(tmp_path, component, normalized):
    path, world, uvs = _quantized_quad(tmp_path, component, normalized)
    scene, messages = _load(path)
    assert not messages
    (mesh, pose), = scene.meshes
    np.testing.assert_allclose(mesh.vertices @ pose[:3, :3].T + pose[:3, 3], world, rtol=0, atol=1e-6)
    # taken as stored without normalized; the texture transform (applied at load) dequantizes
    np.testing.assert_allclose(mesh.uvs, uvs, rtol=0, atol=1e-6)
    np.testing.assert_allclose(mesh.normals, np.tile(np.array([3, -2, 120]) / np.linalg.norm([3, -2, 120]), (4, 1)),
                               rtol=0, atol=1e-6)


# ------------------------------------------------------------------------------------------------
# EXT_meshopt_compression, KHR_meshopt_compression


@pytest.mark.parametrize("name", MESHOPT_FILES)
def test_meshopt_decodes_as_meshoptimizer_does(name):
    """Bit for bit what meshoptimizer's own decoder gives (meshopt_decoded.glb), the geometry,
    the frame and the animation data the loader does not use, through every filter."""
    pytest.importorskip("meshopt")
    doc, _ = _document(DATA / name)
    extension = "EXT_meshopt_compression" if name.endswith(".glb") else "KHR_meshopt_compression"
    used = {(e["mode"], e.get("filter", "NONE")) for v in doc["bufferViews"]
            for e in [v.get("extensions", {}).get(extension)] if e}
    assert used == {("ATTRIBUTES", "NONE"), ("ATTRIBUTES", "OCTAHEDRAL"), ("ATTRIBUTES", "QUATERNION"),
                    ("ATTRIBUTES", "EXPONENTIAL"), ("TRIANGLES", "NONE"), ("INDICES", "NONE")}
    # required, and with no uncompressed data: the placeholder fallback buffer has no uri
    assert extension in doc["extensionsRequired"] and "uri" not in doc["buffers"][1]
    scene, messages = _load(DATA / name)
    assert not messages
    reference, _ = _load(DATA / "meshopt_decoded.glb")
    _assert_same_meshes(reference, scene)
    np.testing.assert_array_equal(_frame(scene).color, _frame(reference).color)
    ref_doc, _ = _document(DATA / "meshopt_decoded.glb")
    ours = GltfBuffers(doc, (DATA / name).read_bytes(), name.endswith(".glb"), str(DATA))
    theirs = GltfBuffers(ref_doc, (DATA / "meshopt_decoded.glb").read_bytes(), True, str(DATA))
    by_name = {a["name"]: i for i, a in enumerate(ref_doc["accessors"])}
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
    for i, acc in enumerate(doc["accessors"]):
        np.testing.assert_array_equal(ours.accessor(i, width[acc["type"]], normalize=None),
                                      theirs.accessor(by_name[acc["name"]], width[acc["type"]], normalize=None),
                                      err_msg=acc["name"])


def _triangles(scene):
    """Per mesh name (first placement), the world-space corners of its triangles and their
    normals, UVs and colours: a dict of (m, 3, k) float64 arrays."""
    out = {}
    for mesh, pose in scene.meshes:
        if mesh.name in out:
            continue
        vertices, normals = _world(mesh, pose)
        corners = {"position": vertices, "normal": normals, "color": mesh.colors}
        if mesh.uvs is not None:
            corners["uv"] = mesh.uvs
        out[mesh.name] = {k: v[mesh.faces] for k, v in corners.items()}
    return out


@pytest.mark.parametrize("name", MESHOPT_FILES)
def test_meshopt_files_are_the_source_triangle_for_triangle(source, name):
    """The codec reorders vertices and triangles (and may rotate a triangle's corners): each
    source triangle is found by its centroid and compared corner by corner, within the steps of
    the quantization meshopt applies first (14-bit positions, 8-bit octahedral normals, 12-bit
    UVs, 8-bit colours)."""
    pytest.importorskip("meshopt")
    scene, messages = _load(DATA / name)
    assert not messages
    ours, theirs = _triangles(scene), _triangles(source[0])
    assert ours.keys() == theirs.keys()
    matches = {}
    for mesh_name, expected in theirs.items():
        got = ours[mesh_name]
        assert len(got["position"]) == len(expected["position"])
        centres_a, centres_b = expected["position"].mean(axis=1), got["position"].mean(axis=1)
        match = np.argmin(np.linalg.norm(centres_a[:, None] - centres_b[None], axis=2), axis=1)
        assert len(set(match.tolist())) == len(match)  # one to one
        matches[mesh_name] = match
        for t, u in enumerate(match):
            shifts = [np.linalg.norm(expected["position"][t] - np.roll(got["position"][u], s, axis=0), axis=1).max()
                      for s in range(3)]
            s = int(np.argmin(shifts))
            assert shifts[s] < 1.1e-4, (mesh_name, t, shifts)
            for key, tolerance in (("normal", 0.02), ("uv", 2.5e-4), ("color", 2e-3)):
                if key in expected:
                    difference = np.abs(expected[key][t] - np.roll(got[key][u], s, axis=0)).max()
                    assert difference < tolerance, (mesh_name, key, difference)
    # the triangle ids of the frame, numbered in scene order, follow the codec's order
    ids = np.concatenate([matches[mesh.name] + sum(len(m.faces) for m, _ in scene.meshes[:k])
                          for k, (mesh, _) in enumerate(scene.meshes)])
    _assert_frames_agree(_frame(scene), source[1], 3e-3, ids)


@pytest.mark.parametrize("name, extension", [("meshopt.glb", "EXT_meshopt_compression"),
                                             ("meshopt_khr.gltf", "KHR_meshopt_compression")])
def test_meshopt_without_the_package_names_the_extension_and_the_package(tmp_path, capsys, monkeypatch,
                                                                         name, extension):
    monkeypatch.setitem(sys.modules, "meshopt", None)  # import meshopt now fails
    expected = f"compressed with {extension}, which needs the meshopt package: pip install meshopt"
    with pytest.raises(SceneLoadError, match=expected) as info:
        rd.Scene.load(DATA / name)
    assert str(info.value).startswith(str(DATA / name)) and "\n" not in str(info.value)
    _assert_refused(capsys, DATA / name, tmp_path, expected)
    # not required, but no fallback data to fall back on: refused all the same
    doc, blob = _document(DATA / "meshopt.glb")
    doc["extensionsRequired"].remove("EXT_meshopt_compression")
    with pytest.raises(SceneLoadError, match="EXT_meshopt_compression, which needs the meshopt package"):
        rd.Scene.load(_write_glb(tmp_path / "optional.glb", doc, blob))


def _with_fallback(tmp_path):
    """meshopt.glb as a .gltf whose fallback buffer holds the decoded views (as the extension's
    encoders are told to write it) and which does not require the extension."""
    doc, blob = _document(DATA / "meshopt.glb")
    buffers = GltfBuffers(doc, (DATA / "meshopt.glb").read_bytes(), True, str(DATA))
    fallback = bytearray(doc["buffers"][1]["byteLength"])
    for i, view in enumerate(doc["bufferViews"]):
        if view["buffer"] == 1:
            fallback[view["byteOffset"]:view["byteOffset"] + view["byteLength"]] = buffers.view(i)
    doc["buffers"] = [{"uri": "c.bin", "byteLength": len(blob)}, {"uri": "f.bin", "byteLength": len(fallback)}]
    doc["extensionsRequired"].remove("EXT_meshopt_compression")
    (tmp_path / "c.bin").write_bytes(blob)
    (tmp_path / "f.bin").write_bytes(bytes(fallback))
    (tmp_path / "fallback.gltf").write_text(json.dumps(doc))
    return str(tmp_path / "fallback.gltf"), doc


def test_without_the_package_an_optional_extension_reads_the_fallback(tmp_path, monkeypatch):
    pytest.importorskip("meshopt")
    path, doc = _with_fallback(tmp_path)
    decoded, _ = _load(DATA / "meshopt.glb")
    with_package, messages = _load(path)
    assert not messages
    _assert_same_meshes(decoded, with_package)
    monkeypatch.setitem(sys.modules, "meshopt", None)
    without, messages = _load(path)
    assert not messages
    _assert_same_meshes(decoded, without)
    # required, the extension is refused without its decoder even with the fallback there
    doc["extensionsRequired"].append("EXT_meshopt_compression")
    Path(path).write_text(json.dumps(doc))
    with pytest.raises(SceneLoadError, match="needs the meshopt package"):
        rd.Scene.load(path)


def _broken_meshopt(tmp_path, change):
    shutil.copy(DATA / "meshopt_khr.bin", tmp_path / "meshopt_khr.bin")
    doc = json.loads((DATA / "meshopt_khr.gltf").read_text())
    change(doc, tmp_path / "meshopt_khr.bin")
    (tmp_path / "m.gltf").write_text(json.dumps(doc))
    return str(tmp_path / "m.gltf")


def _corrupt(doc, bin_path):
    ext = doc["bufferViews"][9]["extensions"]["KHR_meshopt_compression"]  # the sphere's positions
    data = bytearray(bin_path.read_bytes())
    data[ext["byteOffset"]:ext["byteOffset"] + ext["byteLength"]] = b"\xff" * ext["byteLength"]
    bin_path.write_bytes(bytes(data))


def _ext(view, **values):
    return lambda doc, _: doc["bufferViews"][view]["extensions"]["KHR_meshopt_compression"].update(values)


@pytest.mark.parametrize("change, fragment", [
    (_corrupt, "bufferView 9 (KHR_meshopt_compression): the compressed data cannot be decoded"),
    (_ext(9, mode="VERTICES"), "mode 'VERTICES' is not one of ATTRIBUTES, TRIANGLES, INDICES"),
    (_ext(9, count=74), "74 elements of 8 bytes, but the view's byteLength is 600"),
    (_ext(4, byteStride=3, count=200), "byteStride 3 is not allowed for mode TRIANGLES"),
    (_ext(5, filter="QUATERNION"), "byteStride 4 is not allowed for mode ATTRIBUTES with filter QUATERNION"),
    (_ext(9, byteOffset=5000), "run past the end of buffer 0"),
])
def test_broken_meshopt_data_is_one_line_naming_the_file(tmp_path, capsys, change, fragment):
    pytest.importorskip("meshopt")
    path = _broken_meshopt(tmp_path, change)
    with pytest.raises(SceneLoadError) as info:
        rd.Scene.load(path)
    assert str(info.value).startswith(path) and fragment in str(info.value) and "\n" not in str(info.value)
    _assert_refused(capsys, path, tmp_path, fragment)
