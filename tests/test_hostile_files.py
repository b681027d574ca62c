"""Hostile and unusual input (issue 12, points 9 and 10): files outside the scene, devices and
FIFOs, deep node trees, malformed extensions, numbers out of range, full disks, unclear
messages. Every bad case must give exit status 2, one `renderer: error:` line naming the file,
no output file and no traceback; the library raises SceneLoadError."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest
from PIL import Image

import renderer as rd
from renderer.cli import main
from renderer.loading import SceneLoadError, SceneLoadWarning, file_access, gltf_prepare, load_scene
from test_loading import TRIANGLE, write_gltf, write_text

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SIZE = "32x32"
QUAD = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]]


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def lines_of(err):
    # a kernel compiled on first use announces itself; that depends on the tests run before
    return [ln for ln in err.splitlines() if not ln.startswith(("renderer: compiling ", "renderer: compiled "))]


def assert_refused(tmp_path, capsys, scene, fragment, *extra):
    """The CLI refuses `scene`: status 2, one error line naming the file and `fragment`, no output."""
    out = tmp_path / "out.png"
    code, _, err = run(["render", scene, "-o", out, "--size", SIZE, *extra], capsys)
    lines = lines_of(err)
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("renderer: error: "), err
    assert os.path.basename(str(scene)) in lines[0], err
    assert fragment in lines[0], err
    assert "Traceback" not in err and not out.exists()
    return lines[0]


def assert_renders(tmp_path, capsys, scene, *extra):
    out = tmp_path / "out.png"
    code, _, err = run(["render", scene, "-o", out, "--size", SIZE, *extra], capsys)
    assert code == 0, err
    assert Image.open(out).size == (32, 32)
    return [ln for ln in lines_of(err) if ln.strip()]


def textured_gltf(path, uri, **kw):
    return write_gltf(path, materials=[{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
                      extra={"textures": [{"source": 0}], "images": [{"uri": uri}]}, **kw)


def red_png(path):
    Image.new("RGB", (4, 4), (255, 0, 0)).save(path)
    return str(path)


def edit_json(path, change):
    with open(path) as fh:
        doc = json.load(fh)
    change(doc)
    with open(path, "w") as fh:
        json.dump(doc, fh)
    return str(path)


def load_warnings(path, **kw):
    """The scene and its SceneLoadWarnings (but the one of the glTF helper's missing UVs)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = load_scene(path, **kw)
    return scene, [str(w.message) for w in caught if issubclass(w.category, SceneLoadWarning)
                   and "no texture coordinates" not in str(w.message)]


# ------------------------------------------------------------------------------------------------
# 1. files outside the scene, devices, FIFOs, size cap


def test_gltf_image_outside_the_folder_is_dropped_with_one_warning(tmp_path):
    red_png(tmp_path / "x.png")
    (tmp_path / "scene").mkdir()
    path = textured_gltf(tmp_path / "scene" / "s.gltf", "../x.png")
    scene, caught = load_warnings(path)
    assert scene.meshes[0][0].material.diffuse_texture is None
    assert len(caught) == 1 and "'../x.png'" in caught[0] and "outside the scene's folder" in caught[0]
    # opting in reads it
    scene, caught = load_warnings(path, allow_outside=True)
    assert scene.meshes[0][0].material.diffuse_texture is not None
    assert not any("outside the scene's folder" in c for c in caught)


def test_cli_allow_outside_files(tmp_path, capsys):
    red_png(tmp_path / "x.png")
    (tmp_path / "scene").mkdir()
    path = textured_gltf(tmp_path / "scene" / "s.gltf", "../x.png")
    code, out, err = run(["info", path], capsys)
    assert code == 0 and "outside the scene's folder" in err and "--allow-outside-files" in err
    code, out, err = run(["info", path, "--allow-outside-files"], capsys)
    assert code == 0 and "outside the scene's folder" not in err and "4x4" in out


@pytest.mark.parametrize("uri", ["/dev/zero", "/etc/passwd", "/proc/self/environ"])
def test_absolute_image_uris_are_refused(tmp_path, uri):
    scene, caught = load_warnings(textured_gltf(tmp_path / "s.gltf", uri))
    assert scene.meshes[0][0].material.diffuse_texture is None
    assert len(caught) == 1 and repr(uri) in caught[0] and "outside the scene's folder" in caught[0]


def test_dev_zero_is_not_read_even_when_outside_files_are_allowed(tmp_path):
    scene, caught = load_warnings(textured_gltf(tmp_path / "s.gltf", "/dev/zero"), allow_outside=True)
    assert scene.meshes[0][0].material.diffuse_texture is None
    assert len(caught) == 1 and "not a regular file" in caught[0]
    resolver = file_access.scene_resolver(str(tmp_path / "s.gltf"), allow_outside=True)
    with pytest.raises(file_access.RefusedFileError, match="not a regular file"):
        resolver.get("/dev/zero")  # what trimesh would call: refused before a byte is read


def test_fifo_image_does_not_hang(tmp_path):
    os.mkfifo(tmp_path / "pipe.png")
    textured_gltf(tmp_path / "s.gltf", "pipe.png")
    proc = subprocess.run([sys.executable, "-m", "renderer", "render", "s.gltf", "-o", "out.png",
                           "--size", SIZE], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    warned = [ln for ln in lines_of(proc.stderr) if ln.startswith("renderer: warning: ")]
    assert len(warned) == 1 and "pipe.png" in warned[0] and "not a regular file" in warned[0]
    assert (tmp_path / "out.png").exists()


def test_symlink_leading_outside_is_refused(tmp_path):
    red_png(tmp_path / "x.png")
    (tmp_path / "scene").mkdir()
    os.symlink(tmp_path / "x.png", tmp_path / "scene" / "link.png")
    scene, caught = load_warnings(textured_gltf(tmp_path / "scene" / "s.gltf", "link.png"))
    assert scene.meshes[0][0].material.diffuse_texture is None
    assert len(caught) == 1 and "outside the scene's folder" in caught[0]


def test_image_in_a_subfolder_is_read(tmp_path):
    (tmp_path / "tex").mkdir()
    red_png(tmp_path / "tex" / "x.png")
    scene, caught = load_warnings(textured_gltf(tmp_path / "s.gltf", "tex/x.png"))
    assert scene.meshes[0][0].material.diffuse_texture is not None and caught == []


def test_buffer_outside_the_folder_is_an_error(tmp_path, capsys):
    (tmp_path / "scene").mkdir()
    path = write_gltf(tmp_path / "scene" / "s.gltf")
    os.replace(tmp_path / "scene" / "s.bin", tmp_path / "s.bin")
    edit_json(path, lambda d: d["buffers"][0].update(uri="../s.bin"))
    with pytest.raises(SceneLoadError, match=r"s\.gltf: buffer 0 \('\.\./s\.bin'\) not read: .*outside"):
        load_scene(path)
    assert len(load_scene(path, allow_outside=True).meshes) == 1
    assert_refused(tmp_path, capsys, path, "outside the scene's folder")


def test_buffer_that_is_a_device_is_an_error(tmp_path, capsys):
    path = edit_json(write_gltf(tmp_path / "s.gltf"), lambda d: d["buffers"][0].update(uri="/dev/zero"))
    with pytest.raises(SceneLoadError, match="not a regular file"):
        load_scene(path, allow_outside=True)
    assert_refused(tmp_path, capsys, path, "buffer 0", "--allow-outside-files")


def test_size_cap(tmp_path, monkeypatch):
    path = write_gltf(tmp_path / "s.gltf")
    monkeypatch.setattr(file_access, "MAX_REFERENCED_BYTES", 16)
    with pytest.raises(SceneLoadError, match="more than the .* GiB a referenced file may have"):
        load_scene(path)


def test_obj_mtllib_and_maps_outside_the_folder(tmp_path, capsys):
    red_png(tmp_path / "x.png")
    write_text(tmp_path / "outside.mtl", "newmtl m\nKd 1 0 0\n")
    (tmp_path / "scene").mkdir()
    write_text(tmp_path / "scene" / "in.mtl", "newmtl m\nKd 0.5 0.5 0.5\nmap_Kd ../x.png\nnorm /etc/passwd\n")
    tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl m\nf 1/1 2/2 3/3\n"
    out_lib = write_text(tmp_path / "scene" / "a.obj", "mtllib ../outside.mtl\n" + tri)
    scene, caught = load_warnings(out_lib)
    assert len(caught) == 1 and "'../outside.mtl' not read" in caught[0]
    assert scene.meshes[0][0].material.name == "default"
    assert load_warnings(out_lib, allow_outside=True)[0].meshes[0][0].material.name == "m"
    maps = write_text(tmp_path / "scene" / "b.obj", "mtllib in.mtl\n" + tri)
    scene, caught = load_warnings(maps)
    material = scene.meshes[0][0].material
    assert material.diffuse_texture is None and material.normal_texture is None
    assert len(caught) == 2 and all("outside the scene's folder" in c for c in caught)
    assert any("texture '../x.png'" in c for c in caught) and any("normal map '/etc/passwd'" in c for c in caught)
    lines = assert_renders(tmp_path, capsys, maps)
    assert len(lines) == 2 and all(ln.startswith("renderer: warning: ") for ln in lines)


# ------------------------------------------------------------------------------------------------
# 2. deep node trees


@pytest.mark.parametrize("depth", [1000, 100_000])
def test_deep_node_chains_load(tmp_path, depth):
    nodes = [{"children": [i + 1], "translation": [0.0, 0.0, 1e-3]} for i in range(depth - 1)] + [{"mesh": 0}]
    scene = load_scene(write_gltf(tmp_path / "chain.gltf", nodes=nodes))
    (mesh, pose), = scene.meshes
    assert pose[2, 3] == pytest.approx((depth - 1) * 1e-3)


def test_deep_chain_in_a_subprocess_is_fast(tmp_path):
    nodes = [{"children": [i + 1]} for i in range(99_999)] + [{"mesh": 0}]
    write_gltf(tmp_path / "chain.gltf", nodes=nodes)
    # speed is measured, not asserted: the timeout only guards against the quadratic graph
    proc = subprocess.run([sys.executable, "-m", "renderer", "info", "chain.gltf"], capture_output=True,
                          text=True, timeout=60, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize("nodes, fragment", [
    ([{"children": [1]}, {"children": [0], "mesh": 0}], "cycle"),
    ([{"children": [1, 1]}, {"mesh": 0}], "more than one parent"),
    ([{"children": [1]}, {"children": [2]}, {"mesh": 0, "children": ["x"]}], "node 'x' does not exist"),
])
def test_bad_node_trees(tmp_path, capsys, nodes, fragment):
    path = write_gltf(tmp_path / "t.gltf", nodes=nodes)
    if fragment == "cycle":
        edit_json(path, lambda d: d["scenes"][0].update(nodes=[0]))
    with pytest.raises(SceneLoadError, match=fragment):
        load_scene(path)
    assert_refused(tmp_path, capsys, path, fragment)


def test_diamond_hierarchy_does_not_expand(tmp_path, capsys):
    nodes = [{"children": [i + 1, i + 1]} for i in range(60)] + [{"mesh": 0}]
    assert_refused(tmp_path, capsys, write_gltf(tmp_path / "d.gltf", nodes=nodes), "more than one parent")


# ------------------------------------------------------------------------------------------------
# 3. KHR_lights_punctual of the wrong shape


@pytest.mark.parametrize("lights", [[1, 2], {"lights": {"a": 1}}, {"lights": [3]}])
def test_malformed_lights_extension(tmp_path, capsys, lights):
    path = write_gltf(tmp_path / "l.gltf", extra={"extensions": {"KHR_lights_punctual": lights},
                                                  "extensionsUsed": ["KHR_lights_punctual"]})
    with pytest.raises(SceneLoadError, match="KHR_lights_punctual"):
        load_scene(path)
    assert_refused(tmp_path, capsys, path, "malformed glTF: KHR_lights_punctual")


def test_node_light_reference_of_the_wrong_shape(tmp_path, capsys):
    path = write_gltf(tmp_path / "l.gltf", nodes=[{"mesh": 0, "extensions": {"KHR_lights_punctual": [0]}}],
                      extra={"extensions": {"KHR_lights_punctual": {"lights": [{"type": "point"}]}}})
    assert_refused(tmp_path, capsys, path, "light [0] does not exist")


# ------------------------------------------------------------------------------------------------
# 4. tile size


def test_tile_size_out_of_range(tmp_path, capsys):
    path = write_gltf(tmp_path / "t.gltf")
    code, _, err = run(["render", path, "-o", tmp_path / "o.png", "--tile-size", "1000000000"], capsys)
    assert code == 2 and lines_of(err) == ["renderer: error: argument --tile-size: must lie in 1..1024, "
                                           "got '1000000000'"]
    scene = load_scene(path)
    with pytest.raises(ValueError, match=r"tile_size must lie in 1\.\.1024"):
        rd.render(scene, rd.Camera(), 8, 8, tile_size=10 ** 9)


# ------------------------------------------------------------------------------------------------
# 5. full disk: the error names the output and no file is left


CHILD = textwrap.dedent("""
    import resource, signal, sys
    from renderer.cli import main
    # compile (or load) the kernels first, without a limit: the kernel cache writes files too
    assert main(["render", sys.argv[1], "-o", sys.argv[2] + ".warm.png", "--size", "32x32"]) == 0
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit raises EFBIG instead
    resource.setrlimit(resource.RLIMIT_FSIZE, (100, 100))
    sys.exit(main(["render", sys.argv[1], "-o", sys.argv[2], "--size", "32x32"]))
""")


@pytest.mark.parametrize("ext", [".png", ".jpg"])
def test_output_on_a_full_disk(tmp_path, ext):
    scene = write_text(tmp_path / "t.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "out").mkdir()
    target = str(tmp_path / "out" / f"o{ext}")
    # no compile-ahead child: nothing may write the kernel cache once the limit is set (a cache
    # file truncated by the limit would be loaded by later processes)
    env = dict(os.environ, RENDERER_COMPILE_AHEAD="0")
    proc = subprocess.run([sys.executable, "-c", CHILD, scene, target], capture_output=True, text=True,
                          timeout=240, env=env)
    assert proc.returncode == 2, proc.stderr
    assert lines_of(proc.stderr) == [f"renderer: error: {target}: File too large"]
    assert sorted(os.listdir(tmp_path / "out")) == [f"o{ext}.warm.png"]  # no partial file, no temporary


# ------------------------------------------------------------------------------------------------
# 6. numbers out of range: one line, no numpy warnings


def test_huge_obj_vertex(tmp_path, capsys):
    path = write_text(tmp_path / "big.obj", "v 1e300 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # not even a RuntimeWarning on the way
        with pytest.raises(SceneLoadError, match=r"big\.obj: mesh 'big\.obj': its world coordinates reach 1e\+300"):
            load_scene(path)
    assert_refused(tmp_path, capsys, path, "beyond the ±1e+18 the renderer can draw")


@pytest.mark.parametrize("node", [
    {"mesh": 0, "matrix": [1e300, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]},
    {"mesh": 0, "scale": [1e300, 1e300, 1e300]},
])
def test_huge_node_matrix(tmp_path, capsys, node):
    path = write_gltf(tmp_path / "m.gltf", nodes=[node])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(SceneLoadError, match="its world coordinates reach 1e\\+300"):
            load_scene(path)
    assert_refused(tmp_path, capsys, path, "world coordinates")


def test_overflowing_node_chain(tmp_path, capsys):
    nodes = [{"children": [1], "scale": [1e200] * 3}, {"children": [2], "scale": [1e200] * 3}, {"mesh": 0}]
    path = write_gltf(tmp_path / "o.gltf", nodes=nodes)
    assert_refused(tmp_path, capsys, path, "node 1: its transform is not finite")


@pytest.mark.parametrize("option, value, fragment", [
    ("--yfov", "1e-300", "argument --yfov: must be a vertical field of view in degrees in [0.0001, 180)"),
    ("--displacement-scale", "inf", "argument --displacement-scale: must be a finite number"),
    ("--env-intensity", "inf", "argument --env-intensity: must be a finite number"),
])
def test_option_values_out_of_range(tmp_path, capsys, option, value, fragment):
    path = write_text(tmp_path / "t.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    code, _, err = run(["render", path, "-o", tmp_path / "o.png", option, value], capsys)
    assert code == 2 and len(lines_of(err)) == 1 and fragment in err, err
    assert not (tmp_path / "o.png").exists()


def test_huge_displacement_scale_is_an_error(tmp_path, capsys):
    spot = os.path.join(ROOT, "scenes", "spot", "spot.obj")
    height = os.path.join(ROOT, "scenes", "spot", "spot_texture.png")
    line = assert_refused(tmp_path, capsys, spot, "displacement_scale 1e+300 is beyond",
                          "--displacement-map", height, "--displacement-scale", "1e300")
    assert "spot.obj" in line


# ------------------------------------------------------------------------------------------------
# 7. valid files that were refused


def test_zero_scale_node_renders(tmp_path, capsys):
    path = write_gltf(tmp_path / "z.gltf", nodes=[{"mesh": 0, "scale": [0, 0, 0]}, {"mesh": 0}],
                      normals=[[0, 0, 1]] * 3)
    assert assert_renders(tmp_path, capsys, path) == []
    # a flattening scale keeps the normals of the flattened surface
    from renderer.normals import normal_matrix

    np.testing.assert_array_equal(normal_matrix(np.diag([0.0, 1.0, 1.0])) @ [0.3, 0.4, 0.5], [0.3, 0, 0])


def _primitive_mode(path, mode, indexed):
    def change(doc):
        prim = doc["meshes"][0]["primitives"][0]
        prim["mode"] = mode
        if not indexed:
            del prim["indices"]
    return edit_json(path, change)


@pytest.mark.parametrize("indexed", [True, False])
@pytest.mark.parametrize("mode, expected", [
    (5, [[0, 1, 2], [2, 1, 3], [2, 3, 4]]),  # TRIANGLE_STRIP: every other triangle turned
    (6, [[0, 1, 2], [0, 2, 3], [0, 3, 4]]),  # TRIANGLE_FAN: around vertex 0
])
def test_triangle_strips_and_fans(tmp_path, capsys, mode, expected, indexed):
    fan = QUAD + [[-1.0, 1.0, 0.0]]
    path = _primitive_mode(write_gltf(tmp_path / "f.gltf", positions=fan, indices=(0, 1, 2, 3, 4)), mode, indexed)
    (mesh, _), = load_scene(path).meshes
    # the same triangles with the same winding (each face's corners rotated to start at its least)
    faces = np.array([np.roll(f, -int(np.argmin(f))) for f in mesh.faces])
    np.testing.assert_array_equal(faces, [np.roll(f, -int(np.argmin(f))) for f in expected])
    assert [ln for ln in assert_renders(tmp_path, capsys, path) if "no texture coordinates" not in ln] == []


# ------------------------------------------------------------------------------------------------
# 8. extensions the renderer cannot honour


def test_unsupported_required_extension(tmp_path, capsys):
    path = write_gltf(tmp_path / "r.gltf", extra={"extensionsRequired": ["EXT_foo", "KHR_lights_punctual"],
                                                  "extensionsUsed": ["EXT_foo", "KHR_lights_punctual"]})
    with pytest.raises(SceneLoadError, match="requires the glTF extension EXT_foo, which this renderer does not support"):
        load_scene(path)
    assert_refused(tmp_path, capsys, path, "EXT_foo")
    # used but not required: the file still renders
    edit_json(path, lambda d: d.pop("extensionsRequired"))
    assert len(load_scene(path).meshes) == 1


def _draco_glb(path):
    pytest.importorskip("DracoPy")
    import trimesh
    from trimesh.exchange.gltf import export_glb

    box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    with open(path, "wb") as fh:
        fh.write(export_glb(trimesh.Scene(box), extension_draco=True))
    return str(path), box


def test_draco_is_decoded_when_dracopy_is_installed(tmp_path, capsys):
    path, box = _draco_glb(tmp_path / "d.glb")
    with open(path, "rb") as fh:
        assert b"KHR_draco_mesh_compression" in fh.read()
    (mesh, pose), = load_scene(path).meshes
    assert len(mesh.faces) == 12
    np.testing.assert_allclose(np.ptp(mesh.vertices, axis=0), [1.0, 2.0, 3.0], atol=1e-3)
    assert assert_renders(tmp_path, capsys, path) == []


def test_draco_without_dracopy_names_the_package(tmp_path, capsys, monkeypatch):
    path = write_gltf(tmp_path / "d.gltf", extra={"extensionsRequired": ["KHR_draco_mesh_compression"],
                                                  "extensionsUsed": ["KHR_draco_mesh_compression"]})
    monkeypatch.setitem(sys.modules, "DracoPy", None)  # import DracoPy now fails
    with pytest.raises(SceneLoadError, match="KHR_draco_mesh_compression, which needs the DracoPy package: pip install DracoPy"):
        load_scene(path)
    assert_refused(tmp_path, capsys, path, "pip install DracoPy")


# ------------------------------------------------------------------------------------------------
# 9. messages in words


def _set(path, key, index, **values):
    return edit_json(path, lambda d: d[key][index].update(values))


@pytest.mark.parametrize("change, fragment", [
    (lambda p: _set(p, "accessors", 0, type="VEC7"), "accessor 0 has type 'VEC7', which is not a glTF accessor type"),
    (lambda p: _set(p, "accessors", 0, bufferView=9999), "accessor 0 refers to bufferView 9999, which does not exist"),
    (lambda p: edit_json(p, lambda d: d["meshes"][0]["primitives"][0].update(indices=9999)),
     "indices refer to accessor 9999, which does not exist"),
    (lambda p: _set(p, "accessors", 0, count=10 ** 6), "accessor 0 (1000000 x VEC3) runs past the end of bufferView 0"),
    (lambda p: _set(p, "bufferViews", 0, byteLength=10 ** 6), "bufferView 0 runs past the end of buffer 0"),
    (lambda p: _set(p, "bufferViews", 0, byteStride=0), "bufferView 0 has byteStride 0"),
    (lambda p: _set(p, "accessors", 0, componentType=1), "accessor 0 has componentType 1"),
    (lambda p: _set(p, "nodes", 0, mesh=9999), "node 0 refers to mesh 9999, which does not exist"),
])
def test_malformed_gltf_messages_say_what_is_wrong(tmp_path, capsys, change, fragment):
    path = change(write_gltf(tmp_path / "bad.gltf"))
    with pytest.raises(SceneLoadError, match="bad.gltf: malformed glTF: "):
        load_scene(path)
    line = assert_refused(tmp_path, capsys, path, fragment)
    assert "AssertionError" not in line and "KeyError" not in line


def test_integer_with_thousands_of_digits(tmp_path, capsys):
    path = write_gltf(tmp_path / "digits.gltf")
    with open(path) as fh:
        text = fh.read()
    with open(path, "w") as fh:
        fh.write(text.replace('"count": 3', '"count": ' + "9" * 5000, 1))
    line = assert_refused(tmp_path, capsys, path, "malformed glTF JSON: a number with thousands of digits")
    assert "4300" not in line


def test_permission_denied_names_the_file_in_words(tmp_path, capsys, monkeypatch):
    # (the suite may run as root, for whom chmod 000 changes nothing: the refusal is simulated)
    path = write_gltf(tmp_path / "p.gltf")
    real_open = os.open

    def deny(name, *args, **kw):
        if str(name).endswith(".bin"):
            raise PermissionError(13, "Permission denied", name)
        return real_open(name, *args, **kw)

    monkeypatch.setattr(file_access.os, "open", deny)
    line = assert_refused(tmp_path, capsys, path, "p.bin: cannot read: permission denied")
    assert "Errno" not in line


def test_texture_permission_denied_in_words(tmp_path, capsys, monkeypatch):
    red_png(tmp_path / "x.png")
    path = textured_gltf(tmp_path / "t.gltf", "x.png")
    import PIL.Image

    def deny(name, *args, **kw):
        raise PermissionError(13, "Permission denied", name)

    monkeypatch.setattr(PIL.Image, "open", deny)
    line = assert_refused(tmp_path, capsys, path, "x.png: permission denied")
    assert "Errno" not in line


# ------------------------------------------------------------------------------------------------
# 10. many usemtl groups


def test_twenty_thousand_usemtl_groups(tmp_path):
    rows, mtl = [], []
    for i in range(20_000):
        rows += [f"v {i} 0 0", f"v {i + 1} 0 0", f"v {i} 1 0", f"usemtl m{i % 5000}", f"f {3 * i + 1} {3 * i + 2} {3 * i + 3}"]
    for i in range(5000):
        mtl += [f"newmtl m{i}", f"Kd {i % 7 / 7} 0.5 0.5"]
    write_text(tmp_path / "many.mtl", "\n".join(mtl) + "\n")
    write_text(tmp_path / "many.obj", "mtllib many.mtl\n" + "\n".join(rows) + "\n")
    # speed is measured (see the report in bench/), not asserted: the timeout guards the quadratic case
    proc = subprocess.run([sys.executable, "-c", "import renderer as rd; s = rd.Scene.load('many.obj'); "
                           "print(len(s.meshes), s.triangle_count, s.meshes[1][0].material.name)"],
                          capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["5000", "20000", "m1"]
    scene = load_scene(tmp_path / "many.obj")
    # each material's triangles in file order: m1 has triangles 1, 5001, 10001, 15001
    np.testing.assert_array_equal(scene.meshes[1][0].vertices[::3, 0], [1, 5001, 10001, 15001])
