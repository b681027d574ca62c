"""Instance and label AOVs: the index of the mesh instance seen and the user's label, exact (never
antialiased), agreeing with triangle_id on every pixel, and written by the CLI as 16-bit PNGs."""
from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

import renderer as rd
from reference_renderer import reference_render
from renderer.cli import main

W, H = 64, 48


def _scene():
    """Three instances of two meshes (one placed twice), labels 7, 0 (not given) and 3."""
    quad = rd.Mesh([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    tri = rd.Mesh([[-1, -1, 0], [1, -1, 0], [0, 1, 0]], [[0, 1, 2]])
    scene = rd.Scene(ambient=(0.2, 0.2, 0.2))
    scene.add(quad, pose=_at(-1.2, 0.0, -5.0), label=7)
    scene.add(tri, pose=_at(1.2, 0.0, -5.0))
    scene.add(quad, pose=_at(0.3, 0.4, -6.0), label=3)  # partly behind the others
    scene.add(rd.PointLight((0, 2, 0)))
    return scene


def _at(x, y, z):
    pose = np.eye(4)
    pose[:3, 3] = (x, y, z)
    return pose


def _instances_from_triangles(scene, tid):
    """Independent of the renderer: the instance whose face range holds each triangle id."""
    ends = np.cumsum([len(mesh.faces) for mesh, _ in scene.meshes])
    return np.where(tid >= 0, np.searchsorted(ends, tid, side="right"), -1)


CAMERA = rd.Camera(pose=np.eye(4), yfov=np.radians(60), znear=0.1)


@pytest.mark.parametrize("kwargs", [{}, {"msaa": 4}, {"ssaa": 2}])
def test_instances_and_labels_agree_with_triangle_ids(kwargs):
    scene = _scene()
    frame = rd.render(scene, CAMERA, W, H, aovs=("depth", "normal", "triangle_id", "instance", "label"),
                      **kwargs)
    assert frame.instance_id.dtype == np.int32 and frame.label.dtype == np.int32
    want = _instances_from_triangles(scene, frame.triangle_id)
    np.testing.assert_array_equal(frame.instance_id, want)
    np.testing.assert_array_equal(frame.label, np.array([7, 0, 3, 0])[want])  # [-1] -> 0
    assert set(np.unique(frame.instance_id)) == {-1, 0, 1, 2}


def test_instances_match_the_ray_caster():
    scene = _scene()
    frame = rd.render(scene, CAMERA, W, H, aovs=("instance",))
    assert frame.triangle_id is None and frame.label is None and frame.depth is None
    ref = reference_render(scene, CAMERA, W, H)
    want = _instances_from_triangles(scene, ref["triangle_id"])
    assert np.mean(frame.instance_id == want) >= 0.99  # edge ties aside


def test_labels_are_checked():
    scene = rd.Scene()
    mesh = rd.Mesh(np.zeros((3, 3)), [[0, 1, 2]])
    for bad in (-1, 65536, 1.5, True):
        with pytest.raises(ValueError, match="label must be an integer"):
            scene.add(mesh, label=bad)
    with pytest.raises(TypeError, match="meshes only"):
        scene.add(rd.PointLight(), label=2)
    scene.meshes.append((mesh, np.eye(4)))  # added by hand: its label counts as 0
    scene.add(mesh, label=5)
    assert scene.labels == [0, 5]


def test_cli_writes_16_bit_masks(tmp_path):
    """The CLI on a glTF of two instances: OUT.instance.png holds instance + 1 and OUT.label.png 0
    (files carry no labels), both 16-bit, equal to the library's buffers."""
    import trimesh

    tscene = trimesh.Scene()
    box = trimesh.creation.box()
    tscene.add_geometry(box, node_name="a", transform=trimesh.transformations.translation_matrix([-0.8, 0, 0]))
    tscene.add_geometry(box, node_name="b", transform=trimesh.transformations.translation_matrix([0.8, 0, 0]))
    path = tmp_path / "two.glb"
    tscene.export(path)
    out = tmp_path / "two.png"
    assert main(["render", str(path), "-o", str(out), "--size", "48x32", "--aov", "instance,label,id"]) == 0
    inst = Image.open(tmp_path / "two.instance.png")
    label = Image.open(tmp_path / "two.label.png")
    assert inst.mode.startswith("I;16") and label.mode.startswith("I;16")
    inst = np.asarray(inst)
    tid = np.load(tmp_path / "two.id.npy")
    scene = rd.Scene.load(path)
    np.testing.assert_array_equal(inst.astype(np.int64) - 1, _instances_from_triangles(scene, tid))
    assert set(np.unique(inst)) == {0, 1, 2}
    assert not np.asarray(label).any()
