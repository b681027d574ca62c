"""OBJ files as exporters write them: every accepted form gives the triangles a hand-written
expectation says, and the warnings name what was dropped or skipped."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from renderer.loading import SceneLoadError, SceneLoadWarning, load_scene
from renderer.loading.obj_reader import ear_clip, parse_obj

SQUARE = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"


def write(tmp_path, text, name="m.obj"):
    path = tmp_path / name
    path.write_text(text)
    return path


def load_quiet(path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # none of these forms deserves a warning
        return load_scene(path)


def corner_sets(mesh):
    """Each triangle as the set of its corner positions (tuples), in triangle order."""
    return [sorted(map(tuple, mesh.vertices[f].tolist())) for f in mesh.faces]


def signed_area_z(mesh):
    p = mesh.vertices[mesh.faces]
    e1 = p[:, 1] - p[:, 0]
    e2 = p[:, 2] - p[:, 0]
    return 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])


@pytest.mark.parametrize("faces", [
    "f 1 2 3\n",
    "f 1// 2// 3//\n",
    "f 1/1/ 2/2/ 3/3/\n",
    "f -4 -3 -2\n",
    "f 1/-3 2/-2 3/-1\n",
])
def test_face_forms_give_the_same_triangle(tmp_path, faces):
    text = SQUARE + "vt 0 0\nvt 1 0\nvt 1 1\n" + faces
    mesh = load_quiet(write(tmp_path, text)).meshes[0][0]
    assert corner_sets(mesh) == [[(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0)]]
    np.testing.assert_array_equal(mesh.vertices[mesh.faces[0]], [[0, 0, 0], [1, 0, 0], [1, 1, 0]])


def test_relative_indices_count_back_from_their_line(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 5 0 0\nv 5 1 0\nf -4 -2 -1\n"
    mesh = load_quiet(write(tmp_path, text)).meshes[0][0]
    np.testing.assert_array_equal(mesh.vertices[mesh.faces],
                                  [[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[1, 0, 0], [5, 0, 0], [5, 1, 0]]])


def test_uv_seam_keeps_each_corner_its_own_texcoord(tmp_path):
    # vertex 1 has texcoord 1 in the first face and texcoord 5 in the second
    text = SQUARE + "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\nf 3/3 4/4 1/1\nf 1/5 2/2 3/3\n"
    mesh = load_quiet(write(tmp_path, text)).meshes[0][0]
    assert len(mesh.vertices) == 5  # position 1 twice, with two texcoords
    np.testing.assert_array_equal(mesh.uvs[mesh.faces], [[[1, 1], [0, 1], [0, 0]], [[0.5, 0.5], [1, 0], [1, 1]]])
    np.testing.assert_array_equal(mesh.vertices[mesh.faces][:, 0], [[1, 1, 0], [0, 0, 0]])


def test_three_component_texcoords_and_vertex_colours(tmp_path):
    text = ("v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nvt 0.25 0.5 0\nvt 1 0 0\nvt 0 1 0\n"
            "f 1/1 2/2 3/3\n")
    lines = text.strip().split("\n")
    obj = parse_obj(lines)
    np.testing.assert_array_equal(obj.colors, np.eye(3))
    mesh = load_quiet(write(tmp_path, text)).meshes[0][0]
    np.testing.assert_array_equal(mesh.uvs[mesh.faces[0]], [[0.25, 0.5], [1, 0], [0, 1]])


def test_vertex_colours_need_every_vertex(tmp_path):
    obj = parse_obj("v 0 0 0 1 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3".split("\n"))
    assert obj.colors is None


def test_quads_split_inside_also_when_concave(tmp_path):
    # a dart: corner 2 (1-based 3) is reflex, so the 1-3 diagonal would lie outside
    text = "v 0 0 0\nv 2 0 0\nv 0.5 0.5 0\nv 0 2 0\nf 1 2 3 4\n"
    mesh = load_quiet(write(tmp_path, text)).meshes[0][0]
    area = signed_area_z(mesh)
    assert (area > 0).all()  # the winding kept, no triangle outside (which would flip)
    assert area.sum() == pytest.approx(1.0)  # the dart's area, exactly covered


def test_convex_quad_is_split_0_2(tmp_path):
    mesh = load_quiet(write(tmp_path, SQUARE + "f 1 2 3 4\n")).meshes[0][0]
    np.testing.assert_array_equal(mesh.vertices[mesh.faces],
                                  [[[0, 0, 0], [1, 0, 0], [1, 1, 0]], [[0, 0, 0], [1, 1, 0], [0, 1, 0]]])


def test_concave_ngon_is_ear_clipped(tmp_path):
    # an L of 6 corners, area 3, in the xz plane and reversed (to exercise the plane choice)
    ring = [(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]
    vs = "".join(f"v {x} 0 {y}\n" for x, y in ring)
    text = vs + "f 6 5 4 3 2 1\n"
    mesh = load_quiet(write(tmp_path, text)).meshes[0][0]
    assert len(mesh.faces) == 4
    p = mesh.vertices[mesh.faces]
    e1 = p[:, 1] - p[:, 0]
    e2 = p[:, 2] - p[:, 0]
    normal_y = e1[:, 2] * e2[:, 0] - e1[:, 0] * e2[:, 2]  # (cross product)_y
    # the reversed ring, seen down the y axis, turns one way: every triangle turns with it
    assert (np.sign(normal_y) == np.sign(normal_y[0])).all() and (normal_y != 0).all()
    assert np.abs(normal_y).sum() / 2 == pytest.approx(3.0)


def test_ear_clip_star():
    # a 5-pointed star (10 corners, 5 reflex): 8 triangles that tile it exactly
    k = np.arange(10)
    r = np.where(k % 2 == 0, 1.0, 0.4)
    a = np.pi / 2 + k * np.pi / 5
    pts = np.stack([r * np.cos(a), r * np.sin(a), np.zeros(10)], 1)
    tris = ear_clip(pts)
    assert tris.shape == (8, 3)
    p = pts[tris]
    area = 0.5 * ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
                  - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
    x, y = pts[:, 0], pts[:, 1]
    shoelace = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    assert (area > 0).all()
    assert area.sum() == pytest.approx(shoelace)


def test_groups_objects_and_smoothing_are_accepted(tmp_path):
    text = "o thing\ng part\ns 1\n" + SQUARE + "s off\nf 1 2 3\ng other\nf 1 3 4\n"
    scene = load_quiet(write(tmp_path, text))
    assert scene.triangle_count == 2


def test_undefined_texcoords_warn_once_and_are_dropped(tmp_path):
    text = SQUARE + "vt 0 0\nf 1/1 2/1 3/1\nf 1/2 3/3 4/1\n"
    with pytest.warns(SceneLoadWarning) as record:
        scene = load_scene(write(tmp_path, text))
    messages = [str(w.message) for w in record]
    assert len(messages) == 1 and "line 7" in messages[0] and "texture coordinates" in messages[0], messages
    mesh = scene.meshes[0][0]
    assert mesh.uvs is None and len(mesh.faces) == 2


def test_undefined_normals_warn_and_are_dropped(tmp_path):
    text = SQUARE + "vn 0 0 1\nf 1//1 2//1 3//2\n"
    with pytest.warns(SceneLoadWarning, match="normals") as record:
        scene = load_scene(write(tmp_path, text))
    assert len(record) == 1
    assert scene.meshes[0][0].normals is None


def test_unknown_statements_are_named_in_one_warning(tmp_path):
    text = SQUARE + "cstype bezier\ndeg 3\nvp 0.5\nf 1 2 3\ncurv 0 1 1 2\n"
    with pytest.warns(SceneLoadWarning) as record:
        load_scene(write(tmp_path, text))
    messages = [str(w.message) for w in record]
    assert len(messages) == 1, messages
    for key in ("cstype", "curv", "deg", "vp"):
        assert key in messages[0]


def test_lines_beside_faces_are_skipped_with_a_warning(tmp_path):
    with pytest.warns(SceneLoadWarning, match="1 line and point elements"):
        scene = load_scene(write(tmp_path, SQUARE + "f 1 2 3\nl 1 2\n"))
    assert scene.triangle_count == 1


@pytest.mark.parametrize("text, fragment", [
    (SQUARE + "f 1 2 9\n", "line 5: vertex index 9 is out of range (the file has 4 vertices)"),
    ("v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n", "line 2: vertex 2 has a NaN or Inf coordinate"),
    (SQUARE + "f -5 1 2\n", "line 5: relative vertex index -5 is out of range"),
    (SQUARE + "vt 0 nan\nf 1/1 2/1 3/1\n", "line 5: texture coordinate is NaN or Inf"),
    ("v 0 0 0\nv\nv 0 1 0\nf 1 2 3\n", "line 2: vertex with 0 coordinates"),
])
def test_unusable_data_names_the_line(tmp_path, text, fragment):
    path = write(tmp_path, text)
    with pytest.raises(SceneLoadError) as info:
        load_scene(path)
    assert str(path) in str(info.value) and fragment in str(info.value), str(info.value)


def test_regular_and_careful_reads_agree(tmp_path):
    # the same file, once regular (vectorised read) and once with a relative index in its
    # last face (statement by statement): the same meshes
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(30, 3))
    uv = rng.random((30, 2))
    faces = rng.integers(1, 31, size=(40, 3))
    head = ("".join(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in pts)
            + "".join(f"vt {u:.17g} {v:.17g}\n" for u, v in uv))
    body = "".join(f"f {a}/{a} {b}/{b} {c}/{c}\n" for a, b, c in faces[:-1])
    a, b, c = faces[-1]
    regular = load_quiet(write(tmp_path, head + body + f"f {a}/{a} {b}/{b} {c}/{c}\n", "r.obj")).meshes[0][0]
    careful = load_quiet(write(tmp_path, head + body + f"f {a - 31}/{a} {b}/{b} {c}/{c}\n", "c.obj")).meshes[0][0]
    np.testing.assert_array_equal(regular.vertices[regular.faces], careful.vertices[careful.faces])
    np.testing.assert_array_equal(regular.uvs[regular.faces], careful.uvs[careful.faces])


def test_corner_keys_too_large_for_int64_take_the_row_path(tmp_path, monkeypatch):
    # (v, vt, vn) corners are merged on one int64 key when the index ranges allow it; a file
    # whose ranges multiply past 2**62 merges rows of indices instead, with the same result
    from renderer.loading import obj as obj_loading

    text = (SQUARE + "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\nvn 0 0 1\nvn 0 0 -1\n"
            "f 3/3/1 4/4/1 1/1/1\nf 1/5/2 2/2/1 3/3/1\n")
    fast = load_quiet(write(tmp_path, text)).meshes[0][0]
    monkeypatch.setattr(obj_loading.math, "prod", lambda sizes: 2 ** 63)
    rows = load_quiet(write(tmp_path, text)).meshes[0][0]
    assert len(fast.vertices) == len(rows.vertices) == 5
    for attr in ("vertices", "uvs", "normals"):
        np.testing.assert_array_equal(getattr(fast, attr)[fast.faces], getattr(rows, attr)[rows.faces])
