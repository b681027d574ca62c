"""Vertex colours from files: glTF COLOR_0 (float and normalized integers, decoded as glTF says),
PLY vertex and face colours and OBJ `v x y z r g b`, written by trimesh's exporters or by hand,
and drawn: a coloured file no longer renders white."""
from __future__ import annotations

import base64
import json

import numpy as np
import pytest
import trimesh

import renderer as rd
from renderer.cli import main
from renderer.colorspace import srgb_to_linear
from renderer.loading import load_scene

TRIANGLE = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], np.float32)


def _gltf_with_colors(path, colors: np.ndarray, component: int, normalized: bool):
    """A one-triangle glTF whose COLOR_0 holds `colors` ((3, 3|4), in the componentType's own
    numbers), in an embedded buffer."""
    dtype = {5126: np.float32, 5121: np.uint8, 5123: np.uint16}[component]
    pos = TRIANGLE.tobytes()
    col = np.asarray(colors, dtype).tobytes()
    pad = (-len(col)) % 4
    blob = pos + col + b"\0" * pad
    gltf = {
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}], "scene": 0, "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "COLOR_0": 1}}]}],
        "buffers": [{"byteLength": len(blob),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(pos)},
                        {"buffer": 0, "byteOffset": len(pos), "byteLength": len(col)}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": component, "count": 3,
             "type": "VEC4" if np.shape(colors)[1] == 4 else "VEC3", "normalized": normalized},
        ],
    }
    path.write_text(json.dumps(gltf))
    return path


def test_gltf_float_colors_are_linear(tmp_path):
    colors = np.array([[1.0, 0.0, 0.0], [0.0, 0.5, 0.0], [0.25, 0.0, 1.0]], np.float32)
    scene = load_scene(_gltf_with_colors(tmp_path / "f.gltf", colors, 5126, False))
    mesh = scene.meshes[0][0]
    np.testing.assert_array_equal(mesh.colors[:, :3], colors.astype(np.float64))
    np.testing.assert_array_equal(mesh.colors[:, 3], 1.0)


@pytest.mark.parametrize("component, top", [(5121, 255), (5123, 65535)])
def test_gltf_normalized_integer_colors(tmp_path, component, top):
    raw = np.array([[top, 0, 0, top], [0, top // 2, 0, top], [0, 0, 1, 0]])
    scene = load_scene(_gltf_with_colors(tmp_path / "n.gltf", raw, component, True))
    # glTF 2.0, 3.11: unsigned normalized c decodes to c / (2^n - 1)
    np.testing.assert_array_equal(scene.meshes[0][0].colors, raw / top)


def test_gltf_colors_reach_the_frame(tmp_path):
    """A white-lit triangle with red, green and blue corners: the pixel at each corner takes its
    corner's colour (COLOR_0 multiplies the base colour), where it used to be white."""
    colors = np.eye(3, dtype=np.float32)
    scene = load_scene(_gltf_with_colors(tmp_path / "rgb.gltf", colors, 5126, False))
    mesh = scene.meshes[0][0]
    unlit = rd.Scene(ambient=(1.0, 1.0, 1.0))
    unlit.add(rd.Mesh(mesh.vertices, mesh.faces, colors=mesh.colors,
                      material=rd.Material(ambient=(0.0,) * 3, diffuse=(1.0,) * 3, specular=(0.0,) * 3)))
    unlit.add(rd.DirectionalLight(direction=(0.0, 0.0, -1.0)))
    cam = rd.Camera.look_at(eye=(0.3, 0.3, 3.0), target=(0.3, 0.3, 0.0), yfov=np.radians(30))
    frame = rd.render(unlit, cam, 96, 96, aovs=())
    ys, xs = np.nonzero(frame.color.sum(axis=2) > 0.05)
    # the most red, green and blue pixels are near the corners (0,0), (1,0), (0,1)
    red = frame.color[..., 0] - frame.color[..., 1] - frame.color[..., 2]
    y, x = np.unravel_index(np.argmax(red), red.shape)
    assert frame.color[y, x, 0] > 0.8 and x < xs.mean() and y > ys.mean()
    green = frame.color[..., 1] - frame.color[..., 0] - frame.color[..., 2]
    y, x = np.unravel_index(np.argmax(green), green.shape)
    assert frame.color[y, x, 1] > 0.8 and x > xs.mean()
    blue = frame.color[..., 2] - frame.color[..., 0] - frame.color[..., 1]
    y, x = np.unravel_index(np.argmax(blue), blue.shape)
    assert frame.color[y, x, 2] > 0.8 and y < ys.mean()


@pytest.fixture(scope="module")
def colored_box():
    box = trimesh.creation.box()
    rgba = np.tile(np.array([200, 30, 10, 255], np.uint8), (len(box.vertices), 1))
    rgba[:4] = [10, 180, 40, 128]
    box.visual.vertex_colors = rgba
    return box


@pytest.mark.parametrize("name, options", [("binary.ply", {"encoding": "binary"}),
                                           ("ascii.ply", {"encoding": "ascii"}),
                                           ("box.glb", {}), ("box.obj", {})])
def test_exported_vertex_colors_load(tmp_path, colored_box, name, options):
    path = tmp_path / name
    colored_box.export(path, **options)
    mesh = load_scene(path).meshes[0][0]
    rgba = np.asarray(colored_box.visual.vertex_colors, np.float64)
    # match vertices by position: exporters may reorder or split them
    for v, c in zip(mesh.vertices, mesh.colors):
        k = int(np.argmin(np.linalg.norm(colored_box.vertices - v, axis=1)))
        if name.endswith(".glb"):  # glTF: COLOR_0 is linear, c / 255
            want = rgba[k] / 255.0
        else:  # PLY and OBJ colours are display (sRGB) values
            want = np.r_[srgb_to_linear(rgba[k, :3] / 255.0), rgba[k, 3] / 255.0]
        if name.endswith(".obj"):  # trimesh's OBJ writes RGB only, in 8 decimals
            want[3] = 1.0
            np.testing.assert_allclose(c, want, atol=1e-7)
        else:
            np.testing.assert_allclose(c, want, rtol=0, atol=1e-12)


def test_ply_face_colors_split_the_corners(tmp_path):
    box = trimesh.creation.box()
    face_rgba = np.zeros((len(box.faces), 4), np.uint8)
    face_rgba[:, 3] = 255
    face_rgba[:, 0] = np.arange(len(box.faces)) * 20
    box.visual.face_colors = face_rgba
    path = tmp_path / "faces.ply"
    box.export(path)
    mesh = load_scene(path).meshes[0][0]
    assert len(mesh.vertices) == 3 * len(mesh.faces)
    corner = mesh.colors[mesh.faces]  # (m, 3, 4): one colour per face, on all its corners
    np.testing.assert_array_equal(corner[:, 0], corner[:, 1])
    np.testing.assert_array_equal(corner[:, 0], corner[:, 2])
    want = srgb_to_linear(np.arange(len(box.faces)) * 20 / 255.0)
    np.testing.assert_allclose(np.sort(corner[:, 0, 0]), np.sort(want), atol=1e-12)


def test_obj_vertex_colors(tmp_path):
    path = tmp_path / "c.obj"
    path.write_text("v 0 0 0 1 0 0\nv 1 0 0 0 0.5 0\nv 0 1 0 0 0 1\nf 1 2 3\n")
    mesh = load_scene(path).meshes[0][0]
    np.testing.assert_allclose(mesh.colors[:, :3], srgb_to_linear(np.array(
        [[1, 0, 0], [0, 0.5, 0], [0, 0, 1]])), atol=1e-15)


def test_cli_renders_a_colored_ply(tmp_path, colored_box):
    path = tmp_path / "box.ply"
    colored_box.export(path)
    out = tmp_path / "box.png"
    assert main(["render", str(path), "-o", str(out), "--size", "64x64"]) == 0
    import imageio.v3 as iio

    img = iio.imread(out)
    lit = img[img.sum(axis=2) > 30]
    # the box is (200, 30, 10) and (10, 180, 40) under grey ambient light and a white highlight:
    # most pixels are far from grey (the same box without colours is grey everywhere)
    assert len(lit) > 100
    spread = lit.max(axis=1).astype(int) - lit.min(axis=1).astype(int)
    assert np.median(spread) > 30
