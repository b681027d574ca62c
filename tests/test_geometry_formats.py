"""PLY, STL and OFF files, written by trimesh's exporters, load as the triangles they hold;
files of points only, and broken files, get one clear line."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

from renderer.cli import main
from renderer.loading import SceneLoadError, load_scene

FORMATS = [("binary.ply", {"encoding": "binary"}), ("ascii.ply", {"encoding": "ascii"}),
           ("binary.stl", {}), ("ascii.stl", {"file_type": "stl_ascii"}), ("mesh.off", {})]


def triangles_of(vertices, faces):
    """The set of triangles as tuples of corner positions, each rotated to start at its least
    corner (the winding kept), so that vertex order and numbering do not matter."""
    out = set()
    for tri in np.asarray(vertices, np.float64)[np.asarray(faces)]:
        corners = [tuple(np.round(c, 6)) for c in tri]
        k = corners.index(min(corners))
        out.add(tuple(corners[k:] + corners[:k]))
    return out


@pytest.fixture(scope="module")
def source():
    mesh = trimesh.creation.icosphere(subdivisions=1)
    mesh.vertices = mesh.vertices * [1.0, 2.0, 0.5] + [3.0, 0.0, -1.0]
    return mesh


@pytest.mark.parametrize("name, options", FORMATS)
def test_file_holds_the_exported_triangles(tmp_path, source, name, options):
    path = tmp_path / name
    source.export(path, **options)
    scene = load_scene(path)
    assert len(scene.meshes) == 1
    mesh, pose = scene.meshes[0]
    np.testing.assert_array_equal(pose, np.eye(4))
    assert len(mesh.faces) == len(source.faces)
    assert triangles_of(mesh.vertices, mesh.faces) == triangles_of(source.vertices, source.faces)
    assert mesh.material.name == "default"


@pytest.mark.parametrize("name, options", FORMATS[:1] + FORMATS[2:3])
def test_info_describes_the_file(tmp_path, capsys, source, name, options):
    path = tmp_path / name
    source.export(path, **options)
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert f"{len(source.faces)} triangles" in out


def test_points_only_is_one_clear_line(tmp_path):
    path = tmp_path / "cloud.ply"
    trimesh.PointCloud(np.random.default_rng(0).random((20, 3))).export(path)
    with pytest.raises(SceneLoadError, match=r"cloud\.ply: no triangles found \(points or lines only\)"):
        load_scene(path)


@pytest.mark.parametrize("name, data", [("broken.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 99\n"),
                                        ("broken.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n"),
                                        ("empty.stl", b"solid x\nendsolid x\n")])
def test_broken_file_is_one_line_naming_it(tmp_path, capsys, name, data):
    path = tmp_path / name
    path.write_bytes(data)
    with pytest.raises(SceneLoadError) as info:
        load_scene(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)
    assert main(["render", str(path), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and not (tmp_path / "x.png").exists()
