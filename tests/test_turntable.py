"""Turntables (renderer/turntable.py, renderer/turntable_output.py, `renderer turntable`): every
frame's camera sees the whole scene, the frames are those of separate renders, and the GIF, MP4
and PNG-folder writers give back what they were given, atomically, with one-line errors.

Renders are tiny (32 x 32, a few frames) and use the command line's default options (colour
only, Phong, trilinear), so they share their compiled kernels with tests/test_cli.py.
"""
from __future__ import annotations

import math
import os
import sys

import imageio.v3 as iio
import numpy as np
import pytest

import renderer as rd
from renderer import batch_progress, cli, turntable_output
from renderer.headlight import headlight
from renderer.image_output import encode_8bit
from renderer.turntable import iter_turntable, turntable_cameras
from renderer.turntable_output import MissingExtra, save_turntable
from test_cli import assert_one_error_line, run
from test_loading import SPOT

turntable_module = sys.modules["renderer.turntable"]  # `renderer.turntable` is the function
N = 4
SIZE = "32x32"


def _corners(bounds):
    b = np.asarray(bounds, dtype=np.float64)
    return np.array([[b[i][0], b[j][1], b[k][2]] for i in (0, 1) for j in (0, 1) for k in (0, 1)])


def _pixels_of(camera, points, width, height):
    """(x_s, y_s, eye depth) of `points` in a width x height image (docs/conventions.md#pixels-and-pixel-centres)."""
    clip = np.c_[points, np.ones(len(points))] @ (camera.projection_matrix(width / height) @ camera.view_matrix()).T
    ndc = clip[:, :2] / clip[:, 3:4]
    return (ndc[:, 0] + 1.0) * width / 2.0, (1.0 - ndc[:, 1]) * height / 2.0, clip[:, 3]


def _inside(camera, bounds, width, height) -> bool:
    x, y, d = _pixels_of(camera, _corners(bounds), width, height)
    far = np.inf if camera.zfar is None else camera.zfar
    return bool(np.all((x > 0) & (x < width) & (y > 0) & (y < height) & (d > camera.znear) & (d < far)))


def _spot():
    """Spot as the command line lights her by default (its ambient; the headlight comes per frame)."""
    scene = rd.Scene.load(SPOT)
    scene.ambient = np.full(3, cli.DEFAULT_AMBIENT)
    return scene


# A box long along Z, seen end-on from +Z at azimuth 0 and side-on at 90; far from the origin.
LONG_BOX = np.array([[10.0, 4.0, -13.0], [11.0, 4.5, -7.0]])


# ------------------------------------------------------------------------------------------------
# framing


@pytest.mark.parametrize("width, height", [(32, 32), (64, 24), (24, 64)])
@pytest.mark.parametrize("elevation", [-60.0, 0.0, 20.0, 75.0])
def test_every_frame_sees_all_eight_corners(width, height, elevation):
    spot = rd.Scene.load(SPOT).bounds()
    for bounds in (spot, LONG_BOX):
        cameras = turntable_cameras(bounds, 36, elevation, azimuth=145.0, width=width, height=height)
        assert len(cameras) == 36
        centre = np.mean(bounds, axis=0)
        distances = [np.linalg.norm(c.position - centre) for c in cameras]
        np.testing.assert_allclose(distances, distances[0], rtol=1e-12)  # one circle
        for camera in cameras:
            assert _inside(camera, bounds, width, height), (bounds, camera)
        # the fit is the bounding sphere's: as close as the sphere allows, not a speck
        radius = np.linalg.norm(np.ptp(bounds, axis=0)) / 2.0
        assert distances[0] == pytest.approx(rd.views.fit_distance(radius, aspect=width / height))


def test_the_first_frames_box_fit_would_cut_later_frames():
    """Why the turntable fits the bounding sphere: Camera.framing's fit of the first view, kept
    at that distance for the other azimuths, loses corners of a long box (so the test above
    would catch a turntable that fitted only its first frame)."""
    first = rd.Camera.framing(LONG_BOX, aspect=1.0, direction=(0.0, 0.0, 1.0))
    centre = LONG_BOX.mean(axis=0)
    distance = np.linalg.norm(first.position - centre)
    cut = 0
    for camera in turntable_cameras(LONG_BOX, 8, 0.0, width=32, height=32):
        moved = rd.Camera.look_at(centre + (camera.position - centre) / np.linalg.norm(camera.position - centre) * distance,
                                  centre, znear=camera.znear * 1e-3, zfar=camera.zfar)
        cut += not _inside(moved, LONG_BOX, 32, 32)
    assert cut >= 2


def test_cameras_turn_from_the_start_azimuth_towards_plus_x():
    cameras = turntable_cameras(np.array([[-1.0, -1, -1], [1, 1, 1]]), 8, 20.0, azimuth=145.0)
    for k, camera in enumerate(cameras):
        d = camera.position / np.linalg.norm(camera.position)
        np.testing.assert_allclose(d, rd.camera.view_direction(145.0 + 45.0 * k, 20.0), atol=1e-12)
        assert camera.pose[1, 1] > 0  # +Y up in the image


@pytest.mark.parametrize("kwargs, fragment", [({"frames": 0}, "frames"), ({"frames": -2}, "frames"),
                                              ({"frames": 2.5}, "frames"), ({"elevation": 90}, "elevation"),
                                              ({"azimuth": math.nan}, "azimuth"), ({"width": 0}, "width")])
def test_library_bad_arguments(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        rd.turntable(rd.Scene(), **kwargs)


# ------------------------------------------------------------------------------------------------
# frames


def test_turntable_frames_are_the_renders_of_its_cameras():
    scene = _spot()
    frames = rd.turntable(scene, frames=N, width=32, height=32, azimuth=145.0)
    assert isinstance(frames, list) and len(frames) == N
    assert all(f.width == 32 and f.height == 32 for f in frames)
    assert scene.lights == []  # the headlight went on a copy
    for frame in frames:
        drawn = frame.color.max(axis=2) > 0
        assert 0.05 < drawn.mean() < 0.8
        # the whole of Spot is inside: nothing drawn on the image's border
        assert not (drawn[0].any() or drawn[-1].any() or drawn[:, 0].any() or drawn[:, -1].any())
    assert not np.array_equal(frames[0].color, frames[1].color)
    cameras = turntable_cameras(scene, N, azimuth=145.0, width=32, height=32)
    lit = rd.Scene.load(SPOT)
    lit.ambient = scene.ambient
    lit.add(headlight(cameras[2], scene.bounds()))
    alone = rd.render(lit, cameras[2], 32, 32, aovs=())
    np.testing.assert_array_equal(frames[2].color, alone.color)


def test_iter_turntable_is_lazy_and_checks_its_arguments_at_once():
    scene = _spot()
    with pytest.raises(ValueError, match="frames"):
        iter_turntable(scene, frames=0)
    frames = iter_turntable(scene, frames=3, width=32, height=32)
    assert not isinstance(frames, list)
    assert sum(1 for _ in frames) == 3


def test_a_scene_with_lights_keeps_them():
    scene = _spot()
    scene.add(rd.DirectionalLight((0.0, -1.0, 0.0), (2.0, 2.0, 2.0)))
    lights = list(scene.lights)
    frames = rd.turntable(scene, frames=2, width=32, height=32)
    assert scene.lights == lights and len(frames) == 2


# ------------------------------------------------------------------------------------------------
# the command line and the writers


def test_gif_loops_forever_at_the_asked_rate(tmp_path, capsys):
    out = tmp_path / "spin.gif"
    code, stdout, err = run(["turntable", SPOT, "-o", out, "--frames", N, "--fps", 25, "--size", SIZE,
                             "--azimuth", 145], capsys)
    assert code == 0, err
    assert stdout == "" and "error" not in err
    frames = iio.imread(out, plugin="pillow")
    assert frames.shape == (N, 32, 32, 3)
    meta = iio.immeta(out, plugin="pillow")
    assert meta["loop"] == 0  # forever
    assert [iio.immeta(out, index=k, plugin="pillow")["duration"] for k in range(N)] == [40] * N
    # the frames are the library's, through a 256-colour palette
    want = [encode_8bit(f.color) for f in rd.turntable(_spot(), N, width=32, height=32, azimuth=145.0)]
    for got, expected in zip(frames, want):
        diff = np.abs(got.astype(int) - expected.astype(int))
        assert diff.mean() < 2.0 and np.percentile(diff, 99) < 24
    assert sorted(os.listdir(tmp_path)) == ["spin.gif"]  # no temporary file left


def test_gif_delay_is_the_nearest_hundredth_of_a_second():
    assert [turntable_output._gif_delay_ms(f) for f in (30, 24, 25, 50, 10, 0.5)] == [30, 40, 40, 20, 100, 2000]


def test_frames_folder_holds_the_library_frames(tmp_path, capsys):
    want = [encode_8bit(f.color) for f in rd.turntable(_spot(), N, width=32, height=32)]
    for out in (f"{tmp_path / 'new'}/", tmp_path / "existing"):
        if not str(out).endswith("/"):
            os.mkdir(out)
        code, _, err = run(["turntable", SPOT, "-o", out, "--frames", N, "--size", SIZE], capsys)
        assert code == 0, err
        names = sorted(os.listdir(out))
        assert names == [f"{k:04d}.png" for k in range(N)]
        for name, expected in zip(names, want):
            np.testing.assert_array_equal(iio.imread(os.path.join(out, name)), expected)


def test_frames_folder_warns_about_older_frames(tmp_path, capsys):
    (tmp_path / "frames").mkdir()
    (tmp_path / "frames" / "0009.png").write_bytes(b"old")
    code, _, err = run(["turntable", SPOT, "-o", tmp_path / "frames", "--frames", 2, "--size", SIZE], capsys)
    assert code == 0, err
    warning = [line for line in err.splitlines() if line.startswith("renderer: warning: ")]
    assert len(warning) == 1 and "0009.png" in warning[0]
    assert (tmp_path / "frames" / "0009.png").read_bytes() == b"old"  # not the turntable's to delete


def test_mp4_frames_read_back(tmp_path, capsys):
    pytest.importorskip("imageio_ffmpeg")
    import imageio.v2 as iio2

    out = tmp_path / "spin.mp4"
    code, _, err = run(["turntable", SPOT, "-o", out, "--frames", 6, "--size", SIZE], capsys)
    assert code == 0, err
    reader = iio2.get_reader(out, format="FFMPEG")
    try:
        assert reader.count_frames() == 6
        meta = reader.get_meta_data()
        assert meta["size"] == (32, 32) and meta["fps"] == 30
        assert meta["codec"] == "h264"
    finally:
        reader.close()
    assert sorted(os.listdir(tmp_path)) == ["spin.mp4"]


def test_missing_video_extra_is_one_line_saying_what_to_install(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # `import imageio_ffmpeg` now fails
    code, stdout, err = run(["turntable", SPOT, "-o", tmp_path / "spin.mp4", "--frames", 2, "--size", SIZE],
                            capsys)
    assert code == 2
    assert_one_error_line(err)
    assert "imageio-ffmpeg" in err and "pip install 'renderer[video]'" in err
    assert stdout == "" and os.listdir(tmp_path) == []
    with pytest.raises(MissingExtra, match=r"renderer\[video\]"):
        save_turntable([], tmp_path / "spin.mp4")
    assert os.listdir(tmp_path) == []


def test_progress_bar_counts_the_frames_on_a_terminal(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(batch_progress, "_isatty", lambda stream: True)
    code, _, err = run(["turntable", SPOT, "-o", tmp_path / "spin.gif", "--frames", N, "--size", SIZE], capsys)
    assert code == 0, err
    assert "renderer: turntable" in err and f"{N}/{N}" in err and "frame" in err


def test_quiet_when_stderr_is_not_a_terminal(tmp_path, capsys):
    code, stdout, err = run(["turntable", SPOT, "-o", tmp_path / "spin.gif", "--frames", N, "--size", SIZE],
                            capsys)
    assert code == 0
    lines = [ln for ln in err.splitlines() if not ln.startswith(("renderer: compiling ", "renderer: compiled "))]
    assert stdout == "" and lines == []


def test_save_turntable_from_the_library(tmp_path):
    frames = rd.turntable(_spot(), 2, width=32, height=32)
    assert save_turntable(frames, tmp_path / "spin.gif", fps=10) == 2
    assert iio.imread(tmp_path / "spin.gif", plugin="pillow").shape == (2, 32, 32, 3)
    assert rd.save_turntable(frames, f"{tmp_path / 'frames'}/") == 2
    assert sorted(os.listdir(tmp_path / "frames")) == ["0000.png", "0001.png"]
    with pytest.raises(ValueError, match="no frames"):
        save_turntable([], tmp_path / "empty.gif")
    with pytest.raises(ValueError, match="carry none"):
        save_turntable(frames, tmp_path / "alpha.gif", alpha=True)
    with pytest.raises(ValueError, match="unsupported"):
        save_turntable(frames, tmp_path / "spin.webm")
    assert sorted(os.listdir(tmp_path)) == ["frames", "spin.gif"]


# ------------------------------------------------------------------------------------------------
# RGBA (coverage alpha)


def _plain_box(tmp_path) -> str:
    """An untextured box as an OBJ (its RGBA frames share the coverage tests' kernel variant)."""
    import trimesh

    path = tmp_path / "box.obj"
    trimesh.creation.box((1.0, 0.6, 0.4)).export(path)
    return str(path)


def _box_scene(path):
    scene = rd.Scene.load(path)
    scene.ambient = np.full(3, cli.DEFAULT_AMBIENT)
    return scene


def test_rgba_gif_is_transparent_where_alpha_is_below_one_half(tmp_path, capsys):
    box = _plain_box(tmp_path)
    out = tmp_path / "spin.gif"
    code, _, err = run(["turntable", box, "-o", out, "--frames", N, "--size", SIZE, "--rgba"], capsys)
    assert code == 0, err
    back = iio.imread(out, plugin="pillow", mode="RGBA")
    assert back.shape == (N, 32, 32, 4)
    frames = rd.turntable(_box_scene(box), N, width=32, height=32, rgba=True)
    for got, frame in zip(back, frames):
        assert set(np.unique(got[..., 3])) <= {0, 255}  # 1-bit transparency
        np.testing.assert_array_equal(got[..., 3] == 255, frame.alpha >= 0.5)
        assert got[0, 0, 3] == 0 and (got[..., 3] == 255).mean() > 0.05


def test_rgba_frames_folder_keeps_the_whole_alpha(tmp_path, capsys):
    box = _plain_box(tmp_path)
    code, _, err = run(["turntable", box, "-o", f"{tmp_path / 'frames'}/", "--frames", 2, "--size", SIZE,
                        "--rgba"], capsys)
    assert code == 0, err
    frames = rd.turntable(_box_scene(box), 2, width=32, height=32, rgba=True)
    for k, frame in enumerate(frames):
        png = iio.imread(tmp_path / "frames" / f"{k:04d}.png")
        assert png.shape == (32, 32, 4)
        np.testing.assert_array_equal(png[..., 3], np.round(frame.alpha * 255).astype(np.uint8))


# ------------------------------------------------------------------------------------------------
# bad input and failures: one line, status 2, nothing left behind


BAD_ARGS = {
    "missing_scene": (["{d}/nothing.obj", "-o", "{d}/spin.gif"], "not found"),
    "zero_frames": ([SPOT, "-o", "{d}/spin.gif", "--frames", "0"], "--frames"),
    "negative_frames": ([SPOT, "-o", "{d}/spin.gif", "--frames", "-5"], "--frames"),
    "fractional_frames": ([SPOT, "-o", "{d}/spin.gif", "--frames", "2.5"], "--frames"),
    "zero_size": ([SPOT, "-o", "{d}/spin.gif", "--size", "0x32"], "--size"),
    "malformed_size": ([SPOT, "-o", "{d}/spin.gif", "--size", "32by32"], "--size"),
    "unknown_extension": ([SPOT, "-o", "{d}/spin.avi"], "unsupported turntable output format '.avi'"),
    "no_extension": ([SPOT, "-o", "{d}/spin"], "a path ending in /"),
    "output_folder_missing": ([SPOT, "-o", "{d}/no/such/spin.gif"], "folder does not exist"),
    "frames_folder_parent_missing": ([SPOT, "-o", "{d}/no/such/frames/"], "folder does not exist"),
    "zero_fps": ([SPOT, "-o", "{d}/spin.gif", "--fps", "0"], "--fps"),
    "gif_too_fast": ([SPOT, "-o", "{d}/spin.gif", "--fps", "60"], "at most 50"),
    "bad_elevation": ([SPOT, "-o", "{d}/spin.gif", "--elevation", "90"], "--elevation"),
    "nan_azimuth": ([SPOT, "-o", "{d}/spin.gif", "--azimuth", "nan"], "--azimuth"),
    "rgba_mp4": ([SPOT, "-o", "{d}/spin.mp4", "--rgba"], "no alpha"),
    "odd_mp4": ([SPOT, "-o", "{d}/spin.mp4", "--size", "33x32"], "even width and height"),
    "bad_shading": ([SPOT, "-o", "{d}/spin.gif", "--shading", "toon"], "--shading"),
    "bad_msaa": ([SPOT, "-o", "{d}/spin.gif", "--msaa", "3"], "--msaa"),
    "view_is_not_an_option": ([SPOT, "-o", "{d}/spin.gif", "--view", "145,20"], "unrecognized"),
    "no_output": ([SPOT], "-o/--output"),
}


@pytest.mark.parametrize("name", sorted(BAD_ARGS))
def test_bad_input(tmp_path, capsys, name):
    argv, fragment = BAD_ARGS[name]
    code, stdout, err = run(["turntable"] + [a.format(d=tmp_path) for a in argv], capsys)
    assert code == 2, (code, err)
    assert_one_error_line(err)
    assert fragment in err, err
    assert stdout == "" and os.listdir(tmp_path) == []


def _failing_after(monkeypatch, frames: int, error: BaseException):
    real = turntable_module.render
    calls = []

    def render(*args, **kwargs):
        calls.append(1)
        if len(calls) > frames:
            raise error
        return real(*args, **kwargs)

    monkeypatch.setattr(turntable_module, "render", render)


@pytest.mark.parametrize("out", ["spin.gif", "spin.mp4", "frames/"])
def test_a_failure_part_way_leaves_nothing(tmp_path, capsys, monkeypatch, out):
    if out.endswith(".mp4"):
        pytest.importorskip("imageio_ffmpeg")
    _failing_after(monkeypatch, 2, OSError(28, "No space left on device"))
    code, _, err = run(["turntable", SPOT, "-o", f"{tmp_path}/{out}", "--frames", N, "--size", SIZE], capsys)
    assert code == 2
    assert_one_error_line(err)
    assert "No space left on device" in err
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("out", ["spin.gif", "frames/"])
def test_ctrl_c_part_way_exits_130_and_leaves_nothing(tmp_path, capsys, monkeypatch, out):
    _failing_after(monkeypatch, 1, KeyboardInterrupt())
    code, stdout, err = run(["turntable", SPOT, "-o", f"{tmp_path}/{out}", "--frames", N, "--size", SIZE], capsys)
    assert code == 130 and stdout == ""
    assert os.listdir(tmp_path) == []


def test_a_failed_gif_keeps_the_previous_file(tmp_path, capsys, monkeypatch):
    out = tmp_path / "spin.gif"
    out.write_bytes(b"previous")
    _failing_after(monkeypatch, 1, OSError(5, "Input/output error"))
    code, _, err = run(["turntable", SPOT, "-o", out, "--frames", N, "--size", SIZE], capsys)
    assert code == 2 and "Input/output error" in err
    assert out.read_bytes() == b"previous" and os.listdir(tmp_path) == ["spin.gif"]
