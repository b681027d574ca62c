"""The command line (renderer.cli): in-process through main([...]), plus a few real subprocesses."""
from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys

import imageio.v3 as iio
import numpy as np
import pytest

import renderer as rd
from renderer import cli
from renderer.cli import main
from renderer.colorspace import linear_to_srgb
from renderer.headlight import headlight
from test_loading import BOX_GLB, SPOT, TWO_CAMERAS, write_gltf, write_text

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SIZE = "64x48"


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_error_line(err):
    # a kernel compiled on first use announces itself first; whether it does depends on which
    # tests ran before in this process
    lines = [ln for ln in err.splitlines() if not ln.startswith(("renderer: compiling ", "renderer: compiled "))]
    assert len(lines) == 1, err
    assert lines[0].startswith("renderer: error: "), err
    assert "Traceback" not in err


# ------------------------------------------------------------------------------------------------
# info


def test_info_spot(capsys):
    code, out, err = run(["info", SPOT], capsys)
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert lines[0] == f"scene: {SPOT}"
    assert "total: 3225 vertices, 5856 triangles" in lines
    assert "  'spot': ka 0.005, kd 1, ks 0.7937, shininess 150, diffuse texture 1024x1024" in lines


def test_info_reports_a_missing_texture_as_a_warning(tmp_path, capsys):
    write_text(tmp_path / "m.mtl", "newmtl painted\nKd 0.2 0.4 0.6\nmap_Kd nowhere.png\n")
    path = write_text(tmp_path / "m.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl painted\nf 1 2 3\n")
    code, out, err = run(["info", path], capsys)
    assert code == 0
    warning = [l for l in err.splitlines() if l.startswith("renderer: warning: ")]
    assert len(warning) == 1 and "m.mtl" in warning[0] and "'painted'" in warning[0]
    assert "nowhere.png" in warning[0]
    # and a render goes on with the flat colour
    code, _, err = run(["render", path, "-o", tmp_path / "flat.png", "--size", "16x16"], capsys)
    assert code == 0 and "renderer: warning: " in err and "error" not in err
    assert os.path.exists(tmp_path / "flat.png")


# ------------------------------------------------------------------------------------------------
# render


def test_render_spot_default_camera_and_light(tmp_path, capsys):
    out = tmp_path / "spot.png"
    code, _, err = run(["render", SPOT, "-o", out, "--size", SIZE], capsys)
    assert code == 0, err
    img = iio.imread(out)
    assert img.shape == (48, 64, 3) and img.dtype == np.uint8
    assert np.all(img[0, 0] == 0)  # black background
    covered = img.max(axis=2) > 0
    assert 0.05 < covered.mean() < 0.6  # Spot is framed, not cut and not a speck
    # lit by the headlight: the brightest pixels come close to white (kd 1 * white texture)
    assert img.max() >= 200
    assert oct(os.stat(out).st_mode & 0o777) != oct(0o600)  # the usual permissions, not mkstemp's


def test_render_options_in_any_order_and_aovs(tmp_path, capsys):
    out = tmp_path / "box.png"
    argv = ["render", "--aov", "depth,normal,id", BOX_GLB, "--shading", "gouraud", "--size", SIZE,
            "-o", out, "--filter", "bilinear", "--ssaa", "2", "--threads", "1", "--cull", "back"]
    code, _, err = run(argv, capsys)
    assert code == 0, err
    color = iio.imread(out)
    depth_png = iio.imread(tmp_path / "box.depth.png")
    depth = np.load(tmp_path / "box.depth.npy")
    normal = iio.imread(tmp_path / "box.normal.png")
    ids = np.load(tmp_path / "box.id.npy")
    assert color.shape == (48, 64, 3) and normal.shape == (48, 64, 3)
    assert depth.dtype == np.float32 and depth.shape == (48, 64)
    assert depth_png.dtype == np.uint16 and depth_png.shape == (48, 64)
    assert ids.dtype == np.int32 and ids.shape == (48, 64)
    drawn = ids >= 0
    assert drawn.any() and (~drawn).any()
    assert np.all(depth[drawn] > 0) and np.all(depth[~drawn] == 0)
    assert ids.max() < 12  # BoxTextured has 12 triangles
    # the 16-bit PNG is the depth scaled so that its maximum is 65535
    np.testing.assert_array_equal(depth_png, np.round(depth / depth.max() * 65535).astype(np.uint16))


def spot_as_the_cli_sees_it(argv, path=SPOT):
    """(parsed args, Spot (or the file at `path`) loaded, the CLI's default camera) with the
    CLI's default lighting applied, for comparing a CLI render with the library's at 64x48."""
    args = cli.build_parser().parse_args(cli._glue_negative_values([str(a) for a in argv]))
    scene = rd.Scene.load(path)
    camera = cli._camera(args, scene, 64, 48)
    cli._apply_lighting(args, scene, camera)
    return args, scene, camera


@pytest.mark.parametrize("texture_filter, anisotropy", [("nearest", None), ("bicubic", None),
                                                        ("trilinear", None), ("anisotropic", 4),
                                                        ("ewa", None)])
def test_filter_options_match_the_library(tmp_path, capsys, texture_filter, anisotropy):
    out = tmp_path / "spot.png"
    argv = ["render", SPOT, "-o", out, "--size", SIZE, "--filter", texture_filter, "--linear"]
    if anisotropy is not None:
        argv += ["--anisotropy", anisotropy]
    code, _, err = run(argv, capsys)
    assert code == 0, err
    # The same frame through the library, with the CLI's own default camera and headlight.
    args, scene, camera = spot_as_the_cli_sees_it(argv)
    kwargs = {"texture_filter": texture_filter}
    if anisotropy is not None:
        kwargs["anisotropy"] = anisotropy
    frame = rd.render(scene, camera, 64, 48, aovs=(), **kwargs)
    expected = np.round(np.clip(frame.color, 0, 1) * 255).astype(np.uint8)
    np.testing.assert_array_equal(iio.imread(out), expected)


@pytest.mark.parametrize("options, kwargs", [
    (["--msaa", "4"], {"msaa": 4}),
    (["--ssaa", "2", "--ssaa-filter", "tent"], {"ssaa": 2, "ssaa_filter": "tent"}),
    (["--quality", "reference", "--ssaa", "2"], {"quality": "reference", "ssaa": 2}),
])
def test_antialiasing_options_match_the_library(tmp_path, capsys, options, kwargs):
    out = tmp_path / "spot.png"
    argv = ["render", SPOT, "-o", out, "--size", SIZE, "--linear"] + options
    code, _, err = run(argv, capsys)
    assert code == 0, err
    args, scene, camera = spot_as_the_cli_sees_it(argv)
    frame = rd.render(scene, camera, 64, 48, aovs=(), **kwargs)
    expected = np.round(np.clip(frame.color, 0, 1) * 255).astype(np.uint8)
    np.testing.assert_array_equal(iio.imread(out), expected)
    plain = rd.render(scene, camera, 64, 48, aovs=())
    assert np.abs(frame.color - plain.color).max() > 0.05  # the edges really changed


@pytest.mark.parametrize("option, field", [("--bump-map", "bump_texture"),
                                           ("--normal-map", "normal_texture"),
                                           ("--displacement-map", "displacement_texture")])
def test_map_options_match_the_library(tmp_path, capsys, option, field):
    rng = np.random.default_rng(4)
    iio.imwrite(tmp_path / "map.png", rng.integers(0, 256, (16, 16, 3), dtype=np.uint8))
    out = tmp_path / "spot.png"
    scale = {"bump_texture": "--bump-scale", "normal_texture": "--normal-scale",
             "displacement_texture": "--displacement-scale"}[field]
    # The default filter and the library's default AOVs: with a normal map, the gather of the
    # fuzz and cache tests (textured Spot) and the tile kernel of the Toksvig tests.
    argv = ["render", SPOT, "-o", out, "--size", SIZE, "--linear", option, tmp_path / "map.png",
            scale, "-0.5", "--aov", "depth,normal,id"]
    code, _, err = run(argv, capsys)
    assert code == 0, err
    args, scene, camera = spot_as_the_cli_sees_it(argv)
    for mesh, _ in scene.meshes:
        setattr(mesh.material, field, rd.Texture(tmp_path / "map.png", colorspace="linear"))
        setattr(mesh.material, field.replace("texture", "scale"), -0.5)
    frame = rd.render(scene, camera, 64, 48)
    expected = np.round(np.clip(frame.color, 0, 1) * 255).astype(np.uint8)
    np.testing.assert_array_equal(iio.imread(out), expected)
    np.testing.assert_array_equal(np.load(tmp_path / "spot.depth.npy"), frame.depth)
    plain_scene = rd.Scene.load(SPOT)
    cli._apply_lighting(args, plain_scene, camera)
    plain = rd.render(plain_scene, camera, 64, 48)
    assert np.abs(plain.color - frame.color).max() > 0.01  # the map made a difference


def test_env_and_reflectivity_match_the_library(tmp_path, capsys):
    rng = np.random.default_rng(5)
    iio.imwrite(tmp_path / "sky.png", rng.integers(0, 256, (16, 32, 3), dtype=np.uint8))
    # Spot's shape without her material (so the variant of the environment tests' mirrors,
    # untextured): the reflection is what this compares.
    shape = tmp_path / "spot_shape.obj"
    shape.write_text("".join(line for line in open(SPOT).read().splitlines(keepends=True)
                             if not line.startswith(("mtllib", "usemtl"))))
    out = tmp_path / "spot.png"
    argv = ["render", shape, "-o", out, "--size", SIZE, "--linear", "--env", tmp_path / "sky.png",
            "--env-rotate", "30", "--env-intensity", "0.5", "--reflectivity", "0.4"]
    code, _, err = run(argv, capsys)
    assert code == 0, err
    args, scene, camera = spot_as_the_cli_sees_it(argv, shape)
    scene.environment = rd.Environment(str(tmp_path / "sky.png"), rotation=30, intensity=0.5)
    for mesh, _ in scene.meshes:
        mesh.material.reflectivity = 0.4
    frame = rd.render(scene, camera, 64, 48, aovs=())
    expected = np.round(np.clip(frame.color, 0, 1) * 255).astype(np.uint8)
    np.testing.assert_array_equal(iio.imread(out), expected)
    assert (frame.color[0, 0] > 0).any()  # a corner shows the skybox, not the black background


def test_linear_output(tmp_path, capsys):
    a, b = tmp_path / "srgb.png", tmp_path / "lin.png"
    base = ["render", BOX_GLB, "--size", SIZE, "--view", "30,20"]
    assert run(base + ["-o", a], capsys)[0] == 0
    assert run(base + ["-o", b, "--linear"], capsys)[0] == 0
    srgb, lin = iio.imread(a).astype(float), iio.imread(b).astype(float)
    assert not np.array_equal(srgb, lin)
    # sRGB-encoding the linear image gives the sRGB image (to 8-bit rounding of the linear one)
    approx = np.round(linear_to_srgb(lin / 255.0) * 255.0)
    mid = (lin > 20) & (lin < 235)
    assert mid.sum() > 100
    assert np.abs(approx - srgb)[mid].max() <= 6


def test_background_ambient_and_lights(tmp_path, capsys):
    out = tmp_path / "bg.png"
    # no light at all (a black directional light, zero ambient): only the background remains
    code, _, err = run(["render", SPOT, "-o", out, "--size", SIZE, "--background", "1,0,0",
                        "--ambient", "0,0,0", "--light", "dir:0,0,-1:0,0,0"], capsys)
    assert code == 0, err
    img = iio.imread(out)
    assert np.all(img[0, 0] == [255, 0, 0])
    ids = None
    fg = ~np.all(img == [255, 0, 0], axis=2)
    assert fg.any() and np.all(img[fg] == 0)
    # a pure ambient light: Ia * ka = 100 * 0.005 = 0.5 everywhere on Spot (ka is not textured)
    code, _, err = run(["render", SPOT, "-o", out, "--size", SIZE, "--ambient", "100",
                        "--light", "point:0,0,10:0,0,0", "--linear"], capsys)
    assert code == 0, err
    img = iio.imread(out)
    values = np.unique(img[img.max(axis=2) > 0])
    assert values.tolist() == [128]  # round(0.5 * 255)


def test_camera_from_the_file_equals_the_same_camera_given_by_hand(tmp_path, capsys):
    scene_path = write_gltf(tmp_path / "cams.gltf", **TWO_CAMERAS)
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    light = ["--light", "point:0,1,5:25,25,25"]
    assert run(["render", scene_path, "-o", a, "--size", SIZE, "--camera", "0"] + light, capsys)[0] == 0
    # camera 0: at (0, 1, 5), looking down -Z, yfov 0.8 rad, znear 0.1, zfar 100
    code, _, err = run(["render", scene_path, "-o", b, "--size", SIZE, "--eye", "0,1,5", "--target", "0,1,0",
                        "--yfov", str(math.degrees(0.8)), "--znear", "0.1", "--zfar", "100"] + light, capsys)
    assert code == 0, err
    img_a, img_b = iio.imread(a), iio.imread(b)
    assert img_a.max() > 0
    np.testing.assert_array_equal(img_a, img_b)
    # camera 1 looks along -X, edge-on to the triangle (the plane z = -2): a different image
    assert run(["render", scene_path, "-o", b, "--size", SIZE, "--camera", "1"] + light, capsys)[0] == 0
    assert not np.array_equal(iio.imread(b), img_a)


def test_negative_numbers_as_option_values(tmp_path, capsys):
    out = tmp_path / "neg.png"
    code, _, err = run(["render", SPOT, "-o", out, "--size", SIZE, "--eye", "-3,1,-4",
                        "--light", "dir:-1,-1,-1:1,1,1"], capsys)
    assert code == 0, err
    assert iio.imread(out).max() > 0


def test_stats(tmp_path, capsys):
    code, _, err = run(["render", BOX_GLB, "-o", tmp_path / "s.png", "--size", SIZE, "--stats"], capsys)
    assert code == 0
    lines = err.splitlines()
    assert all(l.startswith("renderer: stats: ") for l in lines)
    names = [l.split()[2] for l in lines]
    for name in ("load", "render", "write", "total"):
        assert name in names
    assert len(names) > 4  # and the renderer's own stages (frame.stats) between them
    assert names[0] == "load" and names.index("render") < names.index("write") < names.index("total")
    assert all(l.endswith(" ms") for l in lines if l.split()[2] in ("load", "render", "write", "total"))
    # The kernels' compile and cache-load time come last, apart from the stages they are not.
    assert names[-2:] == ["compile", "cache"]
    assert all(l.endswith("(kernels, once per process)") for l in lines[-2:])


def test_help_and_version(capsys):
    assert run(["--help"], capsys)[0] == 0
    assert run(["render", "--help"], capsys)[0] == 0
    code, out, _ = run(["--version"], capsys)
    assert code == 0 and out.startswith("renderer ")


def test_no_arguments_prints_a_usage(tmp_path, capsys):
    """A bare `renderer` names the commands on stderr, instead of one line about a missing
    command, and exits with status 2; also as a real process, where argv comes from sys.argv."""
    code, out, err = run([], capsys)
    assert code == 2 and out == ""
    lines = err.splitlines()
    assert lines[0] == "usage: renderer COMMAND [options]"
    for command in ("render", "info", "warmup"):
        assert any(line.split()[:1] == [command] for line in lines[1:]), err
    assert "--help" in err and "Traceback" not in err
    proc = _subprocess([sys.executable, "-m", "renderer"], tmp_path)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == err


# ------------------------------------------------------------------------------------------------
# the defaults, checked directly


def _args(*argv):
    return cli.build_parser().parse_args(cli._glue_negative_values(["render", SPOT, "-o", "x.png", *argv]))


def test_default_camera_frames_the_scene():
    scene = rd.Scene.load(SPOT)
    cam = cli._camera(_args(), scene, 64, 48)
    expected = rd.Camera.framing(scene.bounds(), math.radians(45.0), 64 / 48)
    np.testing.assert_allclose(cam.pose, expected.pose)
    assert cam.yfov == pytest.approx(math.radians(45.0))


def test_eye_without_target_looks_at_the_bounds_centre():
    scene = rd.Scene.load(SPOT)
    cam = cli._camera(_args("--eye", "3,2,1"), scene, 64, 64)
    centre = scene.bounds().mean(axis=0)
    forward = -cam.pose[:3, 2]
    np.testing.assert_allclose(cam.position, [3, 2, 1])
    np.testing.assert_allclose(forward, (centre - [3, 2, 1]) / np.linalg.norm(centre - [3, 2, 1]))
    assert cam.znear > 0 and cam.zfar > np.linalg.norm(centre - [3, 2, 1])


def test_headlight_gives_unit_irradiance_at_the_centre():
    scene = rd.Scene.load(SPOT)
    cam = cli._camera(_args(), scene, 64, 64)
    light = headlight(cam, scene.bounds())
    centre = scene.bounds().mean(axis=0)
    r2 = np.sum((light.position - centre) ** 2)
    np.testing.assert_allclose(light.intensity / r2, [1, 1, 1])
    local = np.linalg.inv(cam.pose) @ np.append(light.position, 1.0)
    assert local[0] > 0 and local[1] > 0 and abs(local[2]) < 1e-9  # up and to the right of the eye
    args = _args()
    cli._apply_lighting(args, scene, cam)
    assert len(scene.lights) == 1 and scene.ambient.tolist() == [cli.DEFAULT_AMBIENT] * 3


def test_file_lights_are_kept_unless_light_is_given(tmp_path):
    extra = {"extensions": {"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": 3.0}]}}}
    nodes = [{"mesh": 0}, {"translation": [0, 0, 2], "extensions": {"KHR_lights_punctual": {"light": 0}}}]
    path = write_gltf(tmp_path / "lit.gltf", nodes=nodes, extra=extra)
    scene = rd.Scene.load(path)
    args = cli.build_parser().parse_args(["render", path, "-o", "x.png"])
    cli._apply_lighting(args, scene, cli._camera(args, scene, 8, 8))
    assert len(scene.lights) == 1 and scene.lights[0].intensity.tolist() == [3, 3, 3]
    args = cli.build_parser().parse_args(["render", path, "-o", "x.png", "--light", "dir:0,-1,0:2,2,2",
                                          "--light", "point:1,2,3:4,5,6"])
    cli._apply_lighting(args, scene, cli._camera(args, scene, 8, 8))
    kinds = [type(l).__name__ for l in scene.lights]
    assert kinds == ["DirectionalLight", "PointLight"]
    np.testing.assert_allclose(scene.lights[1].position, [1, 2, 3])


# ------------------------------------------------------------------------------------------------
# bad input: one line on stderr, exit status 2, no output file


def _bad_files(tmp_path):
    write_text(tmp_path / "empty.obj", "")
    write_text(tmp_path / "noface.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    write_text(tmp_path / "oor.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n")
    write_text(tmp_path / "nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")
    write_text(tmp_path / "junk.obj", "v 0 0 0\nv one 0 0\nv 0 1 0\nf 1 2 3\n")
    write_text(tmp_path / "bad.gltf", '{"asset": {"version": "2.0"}, "meshes": [')
    write_text(tmp_path / "scene.3ds", "solid\nendsolid\n")
    write_gltf(tmp_path / "inf.glb", positions=[[0, 0, 0], [np.inf, 0, 0], [0, 1, 0]], glb=True)
    write_gltf(tmp_path / "cams.gltf", **TWO_CAMERAS)
    iio.imwrite(tmp_path / "sky.png", np.full((30, 70, 3), 128, np.uint8))


BAD_ARGS = {
    "missing_scene": (["render", "{d}/nothing.obj", "-o", "{out}"], "not found"),
    "unknown_extension": (["render", "{d}/scene.3ds", "-o", "{out}"], "unsupported file type"),
    "empty_obj": (["render", "{d}/empty.obj", "-o", "{out}"], "empty"),
    "no_faces": (["render", "{d}/noface.obj", "-o", "{out}"], "no triangles"),
    "index_out_of_range": (["render", "{d}/oor.obj", "-o", "{out}"], "out of range"),
    "nan_vertex": (["render", "{d}/nan.obj", "-o", "{out}"], "NaN"),
    "malformed_obj": (["render", "{d}/junk.obj", "-o", "{out}"], "line 2"),
    "malformed_gltf": (["render", "{d}/bad.gltf", "-o", "{out}"], "malformed"),
    "inf_glb": (["render", "{d}/inf.glb", "-o", "{out}"], "NaN or Inf"),
    "zero_size": (["render", SPOT, "-o", "{out}", "--size", "0x64"], "--size"),
    "negative_size": (["render", SPOT, "-o", "{out}", "--size", "-64x64"], "--size"),
    "malformed_size": (["render", SPOT, "-o", "{out}", "--size", "64by64"], "--size"),
    "unknown_option": (["render", SPOT, "-o", "{out}", "--shiny"], "unrecognized"),
    "unknown_command": (["draw", SPOT], "invalid choice"),
    "no_output": (["render", SPOT], "-o/--output"),
    "bad_shading": (["render", SPOT, "-o", "{out}", "--shading", "toon"], "--shading"),
    "bad_eye": (["render", SPOT, "-o", "{out}", "--eye", "1,2"], "--eye"),
    "bad_eye_number": (["render", SPOT, "-o", "{out}", "--eye", "1,x,2"], "--eye"),
    "nan_eye": (["render", SPOT, "-o", "{out}", "--eye", "nan,0,1"], "--eye"),
    "bad_yfov": (["render", SPOT, "-o", "{out}", "--yfov", "180"], "--yfov"),
    "bad_znear": (["render", SPOT, "-o", "{out}", "--znear", "0"], "--znear"),
    "zfar_before_znear": (["render", SPOT, "-o", "{out}", "--znear", "2", "--zfar", "1"], "zfar"),
    "bad_light": (["render", SPOT, "-o", "{out}", "--light", "spot:0,0,0:1,1,1"], "--light"),
    "zero_direction": (["render", SPOT, "-o", "{out}", "--light", "dir:0,0,0:1,1,1"], "--light"),
    "bad_ambient": (["render", SPOT, "-o", "{out}", "--ambient", "1,1"], "--ambient"),
    "bad_aov": (["render", SPOT, "-o", "{out}", "--aov", "depth,albedo"], "--aov"),
    "bad_ssaa": (["render", SPOT, "-o", "{out}", "--ssaa", "0"], "--ssaa"),
    "bad_filter": (["render", SPOT, "-o", "{out}", "--filter", "cubic"], "--filter"),
    "bad_msaa": (["render", SPOT, "-o", "{out}", "--msaa", "3"], "--msaa"),
    "bad_quality": (["render", SPOT, "-o", "{out}", "--quality", "best"], "--quality"),
    "missing_env": (["render", SPOT, "-o", "{out}", "--env", "{d}/nothing.hdr"], "--env"),
    "bad_env_cross": (["render", SPOT, "-o", "{out}", "--env", "{d}/sky.png", "--env-format", "cross"], "cross"),
    "bad_reflectivity": (["render", SPOT, "-o", "{out}", "--reflectivity", "2"], "--reflectivity"),
    "missing_bump_map": (["render", SPOT, "-o", "{out}", "--bump-map", "{d}/nothing.png"], "--bump-map"),
    "bad_bump_scale": (["render", SPOT, "-o", "{out}", "--bump-scale", "lots"], "--bump-scale"),
    "bad_anisotropy": (["render", SPOT, "-o", "{out}", "--anisotropy", "0"], "--anisotropy"),
    "anisotropy_too_large": (["render", SPOT, "-o", "{out}", "--anisotropy", "1000"], "anisotropy"),
    "bad_threads": (["render", SPOT, "-o", "{out}", "--threads", "two"], "--threads"),
    "too_many_threads": (["render", SPOT, "-o", "{out}", "--threads", "100000"], "threads"),
    "camera_out_of_range": (["render", "{d}/cams.gltf", "-o", "{out}", "--camera", "2"], "out of range"),
    "camera_in_obj": (["render", SPOT, "-o", "{out}", "--camera", "0"], "no cameras"),
    "camera_and_eye": (["render", "{d}/cams.gltf", "-o", "{out}", "--camera", "0", "--eye", "1,1,1"], "--camera"),
    "up_parallel": (["render", SPOT, "-o", "{out}", "--up", "0,0,1"], "parallel"),
    "output_extension": (["render", SPOT, "-o", "{d}/out.bmp"], "unsupported output format"),
    "output_no_extension": (["render", SPOT, "-o", "{d}/out"], "unsupported output format"),
    "output_folder_missing": (["render", SPOT, "-o", "{d}/no/such/folder/out.png"], "folder does not exist"),
    "output_is_folder": (["render", SPOT, "-o", "{d}/dir.png"], "folder"),
    "info_missing": (["info", "{d}/nothing.glb"], "not found"),
}


@pytest.mark.parametrize("name", sorted(BAD_ARGS))
def test_bad_input(tmp_path, capsys, name):
    _bad_files(tmp_path)
    (tmp_path / "dir.png").mkdir()
    argv, fragment = BAD_ARGS[name]
    out = tmp_path / "out.png"
    before = set(os.listdir(tmp_path))
    code, stdout, err = run([a.format(d=tmp_path, out=out) for a in argv], capsys)
    assert code == 2, (code, err)
    assert_one_error_line(err)
    assert fragment in err, err
    assert stdout == ""
    assert set(os.listdir(tmp_path)) == before  # no output file, no temporary file left behind


def test_keyboard_interrupt_exits_130_quietly(tmp_path, capsys, monkeypatch):
    def interrupt(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_load", interrupt)
    code, out, err = run(["render", SPOT, "-o", tmp_path / "x.png"], capsys)
    assert code == 130 and out == "" and err == ""
    assert os.listdir(tmp_path) == []


def test_failure_while_writing_removes_every_output(tmp_path, capsys, monkeypatch):
    from renderer import image_output

    def broken(path, *a, **k):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(image_output, "write_color_image", broken)
    code, _, err = run(["render", BOX_GLB, "-o", tmp_path / "x.png", "--size", "16x16",
                        "--aov", "depth,normal,id"], capsys)
    assert code == 2
    assert_one_error_line(err)
    assert "No space left on device" in err
    assert os.listdir(tmp_path) == []


def test_internal_error_is_one_line_with_status_1(tmp_path, capsys, monkeypatch):
    render_module = sys.modules["renderer.render"]  # `renderer.render` the attribute is the function

    def bug(*a, **k):
        raise RuntimeError("kernel exploded\nsecond line")

    monkeypatch.setattr(render_module, "render", bug)
    code, _, err = run(["render", BOX_GLB, "-o", tmp_path / "x.png", "--size", "16x16"], capsys)
    assert code == 1
    assert_one_error_line(err)
    assert "RuntimeError: kernel exploded second line" in err
    assert os.listdir(tmp_path) == []


# ------------------------------------------------------------------------------------------------
# real processes: `python -m renderer` and the installed `renderer` script


def _subprocess(cmd, tmp_path):
    env = dict(os.environ)
    env.pop("RENDERER_DEBUG", None)
    return subprocess.run(cmd, capture_output=True, text=True, timeout=240, cwd=tmp_path, env=env)


def test_python_m_renderer_bad_input(tmp_path):
    write_text(tmp_path / "oor.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n")
    proc = _subprocess([sys.executable, "-m", "renderer", "render", "oor.obj", "-o", "out.png",
                        "--size", "32x32"], tmp_path)
    assert proc.returncode == 2
    assert_one_error_line(proc.stderr)
    assert "oor.obj: line 4: vertex index 7 is out of range" in proc.stderr
    assert proc.stdout == ""
    assert sorted(os.listdir(tmp_path)) == ["oor.obj"]


def test_renderer_script(tmp_path):
    script = shutil.which("renderer") or os.path.join(os.path.dirname(sys.executable), "renderer")
    if not os.path.exists(script):
        pytest.skip("the `renderer` console script is not installed")
    proc = _subprocess([script, "render", SPOT, "-o", "out.png", "--size", "0x10"], tmp_path)
    assert proc.returncode == 2
    assert_one_error_line(proc.stderr)
    assert os.listdir(tmp_path) == []
    # (the library's default AOVs: the suite compiles that variant anyway)
    proc = _subprocess([script, "render", SPOT, "-o", "out.png", "--size", "32x24",
                        "--aov", "depth,normal,id"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert sorted(os.listdir(tmp_path)) == ["out.depth.npy", "out.depth.png", "out.id.npy",
                                            "out.normal.png", "out.png"]
    assert iio.imread(tmp_path / "out.png").shape == (24, 32, 3)


def test_encoding_in_row_chunks_equals_the_formula_on_the_whole_image():
    """encode_8bit works ENCODE_ROWS rows at a time (bounded memory at any size); the result is
    the sRGB formula applied to the whole image, with NaN -> 0 and +Inf -> 255."""
    from renderer import image_output
    from renderer.colorspace import linear_to_srgb

    rng = np.random.default_rng(3)
    h = 2 * image_output.ENCODE_ROWS + 7
    color = rng.uniform(-0.2, 1.3, size=(h, 5, 3)).astype(np.float32)
    color[0, 0] = [np.nan, np.inf, -np.inf]
    expected = np.round(linear_to_srgb(np.nan_to_num(color.astype(np.float64), nan=0.0, posinf=1.0,
                                                     neginf=0.0)) * 255.0).astype(np.uint8)
    np.testing.assert_array_equal(image_output.encode_8bit(color), expected)
    assert list(image_output.encode_8bit(color)[0, 0]) == [0, 255, 0]
    linear = np.round(np.clip(np.nan_to_num(color.astype(np.float64), nan=0.0, posinf=1.0,
                                            neginf=0.0), 0, 1) * 255.0).astype(np.uint8)
    np.testing.assert_array_equal(image_output.encode_8bit(color, linear=True), linear)
