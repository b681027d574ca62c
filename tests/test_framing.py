"""Framing a scene in the scene layer (renderer/camera.py, renderer/headlight.py): the one clip
plane rule, the view direction of --view AZ,EL, Camera.for_bounds, and the command line's
camera and headlight being these same functions. No frame is rendered here."""
import math

import numpy as np
import pytest

import renderer as rd
from renderer import cli
from renderer.camera import DEFAULT_YFOV, bounds_sphere, clip_planes, view_direction
from renderer.headlight import headlight
from test_loading import SPOT

BOUNDS = np.array([[-1.0, -0.5, 2.0], [3.0, 1.5, 2.5]])


def corners(bounds):
    lo, hi = np.asarray(bounds, np.float64)
    return np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]]
                     for i in (0, 1) for j in (0, 1) for k in (0, 1)])


def view_depths(camera, points):
    """Distances along the line of sight (-z in camera space) of (n, 3) world points."""
    return -((np.asarray(points) - camera.position) @ camera.pose[:3, 2])


# ------------------------------------------------------------------------------------------------
# clip_planes


@pytest.mark.parametrize("distance, radius", [(10.0, 1.0), (2.5, 1.0), (1.0, 1.0), (0.3, 1.0),
                                              (0.0, 2.0), (1e6, 1e-3), (1e-7, 1e-8)])
def test_clip_planes_hold_the_bounding_sphere(distance, radius):
    znear, zfar = clip_planes(distance, radius)
    assert 0.0 < znear < zfar
    if distance > radius:
        assert znear == pytest.approx((distance - radius) / 2)  # half way to the nearest point
    else:  # an eye inside the bounds: a near plane in proportion to the scene
        assert znear == pytest.approx((distance + radius) * 1e-4)
    assert zfar == pytest.approx(2 * (distance + radius))  # the sphere's far side, twice over


def test_a_given_znear_keeps_zfar_beyond_it():
    znear, zfar = clip_planes(10.0, 1.0, znear=100.0)
    assert znear == 100.0 and zfar == 400.0
    assert clip_planes(10.0, 1.0, znear=0.5) == (0.5, 22.0)


def test_clip_planes_refuse_a_sphere_of_no_size():
    with pytest.raises(ValueError):
        clip_planes(1.0, 0.0)
    with pytest.raises(ValueError):
        clip_planes(-1.0, 1.0)


def test_framing_uses_the_same_rule():
    for direction in [(0, 0, 1), (1, 2, -3)]:
        for yfov in (math.radians(20), math.radians(45), math.radians(120)):
            cam = rd.Camera.framing(BOUNDS, yfov, 1.5, direction=direction)
            centre, radius = bounds_sphere(BOUNDS)
            planes = clip_planes(np.linalg.norm(cam.position - centre), radius)
            np.testing.assert_allclose((cam.znear, cam.zfar), planes, rtol=1e-12)
            depth = view_depths(cam, corners(BOUNDS))
            assert np.all(depth > cam.znear) and np.all(depth < cam.zfar)


# ------------------------------------------------------------------------------------------------
# view_direction


def test_view_direction_angles():
    np.testing.assert_allclose(view_direction(0, 0), [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(view_direction(90, 0), [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(view_direction(180, 0), [0, 0, -1], atol=1e-15)
    s = math.sqrt(0.5)
    np.testing.assert_allclose(view_direction(0, 45), [0, s, s], atol=1e-15)
    az, el = math.radians(145), math.radians(20)
    d = view_direction(145, 20)
    np.testing.assert_allclose(np.linalg.norm(d), 1.0)
    np.testing.assert_allclose(d, [math.sin(az) * math.cos(el), math.sin(el), math.cos(az) * math.cos(el)])
    for el in (90, -90, 100):
        with pytest.raises(ValueError):
            view_direction(0, el)


# ------------------------------------------------------------------------------------------------
# Camera.for_bounds


def test_for_bounds_without_options_is_the_framing_camera():
    for direction in (None, view_direction(145, 20)):
        cam = rd.Camera.for_bounds(BOUNDS, 4 / 3, direction=direction)
        framing = rd.Camera.framing(BOUNDS, DEFAULT_YFOV, 4 / 3,
                                    direction=(0, 0, 1) if direction is None else direction)
        np.testing.assert_array_equal(cam.pose, framing.pose)
        assert (cam.yfov, cam.znear, cam.zfar) == (framing.yfov, framing.znear, framing.zfar)


def test_for_bounds_with_a_target_keeps_the_framing_offset():
    centre = BOUNDS.mean(axis=0)
    target = np.array([0.5, 0.0, 2.0])
    framing = rd.Camera.framing(BOUNDS, DEFAULT_YFOV, 1.0, direction=(1, 1, 1))
    cam = rd.Camera.for_bounds(BOUNDS, direction=(1, 1, 1), target=target)
    np.testing.assert_allclose(cam.position, framing.position - centre + target)
    np.testing.assert_allclose(-cam.pose[:3, 2], (target - cam.position) / np.linalg.norm(target - cam.position))
    planes = clip_planes(np.linalg.norm(cam.position - centre), bounds_sphere(BOUNDS)[1])
    np.testing.assert_allclose((cam.znear, cam.zfar), planes)


@pytest.mark.parametrize("eye", [(10.0, 4.0, -3.0), (1.0, 0.5, 2.2), (0.0, 0.0, 50.0)])
def test_for_bounds_from_an_eye_looks_at_the_centre(eye):
    centre, radius = bounds_sphere(BOUNDS)
    cam = rd.Camera.for_bounds(BOUNDS, eye=eye)
    np.testing.assert_allclose(cam.position, eye)
    np.testing.assert_allclose(-cam.pose[:3, 2], (centre - eye) / np.linalg.norm(centre - eye))
    np.testing.assert_allclose((cam.znear, cam.zfar), clip_planes(np.linalg.norm(centre - eye), radius))
    # every corner in front of the eye lies before the far plane, and beyond the near plane when
    # the eye is outside the bounding sphere
    depth = view_depths(cam, corners(BOUNDS))
    assert np.all(depth < cam.zfar)
    if np.linalg.norm(centre - eye) > radius:
        assert np.all(depth > cam.znear)


def test_for_bounds_planes_given_and_no_far_plane():
    cam = rd.Camera.for_bounds(BOUNDS, eye=(0, 0, 20), znear=0.25, zfar=math.inf)
    assert cam.znear == 0.25 and cam.zfar is None
    cam = rd.Camera.for_bounds(BOUNDS, znear=1.0, zfar=80.0)
    assert (cam.znear, cam.zfar) == (1.0, 80.0)


def test_for_bounds_refuses_an_eye_and_a_direction():
    with pytest.raises(ValueError):
        rd.Camera.for_bounds(BOUNDS, eye=(0, 0, 5), direction=(0, 0, 1))


def test_for_bounds_of_an_empty_scene_is_a_valid_camera():
    cam = rd.Camera.for_bounds(rd.Scene().bounds())
    assert 0 < cam.znear < cam.zfar


# ------------------------------------------------------------------------------------------------
# the command line frames with these


def _args(*argv):
    return cli.build_parser().parse_args(cli._glue_negative_values(["render", SPOT, "-o", "x.png", *argv]))


@pytest.mark.parametrize("argv, kwargs", [
    ((), {}),
    (("--view", "145,20"), {"direction": view_direction(145, 20)}),
    (("--view", "-40,10", "--yfov", "30"), {"direction": view_direction(-40, 10), "yfov": math.radians(30)}),
    (("--eye", "-3,1,-4", "--target", "0,0.5,0"), {"eye": (-3, 1, -4), "target": (0, 0.5, 0)}),
    (("--view", "145,20", "--znear", "0.5", "--zfar", "inf"),
     {"direction": view_direction(145, 20), "znear": 0.5, "zfar": math.inf}),
    (("--eye", "0.5,1.5,2", "--up", "0,0,1"), {"eye": (0.5, 1.5, 2), "up": (0, 0, 1)}),
])
def test_the_cli_camera_is_the_library_camera(argv, kwargs):
    scene = rd.Scene.load(SPOT)
    cam = cli._camera(_args(*argv), scene, 64, 48)
    expected = rd.Camera.for_bounds(scene.bounds(), 64 / 48, **kwargs)
    np.testing.assert_array_equal(cam.pose, expected.pose)
    assert (cam.yfov, cam.znear, cam.zfar) == (expected.yfov, expected.znear, expected.zfar)


def test_the_cli_headlight_is_the_library_headlight():
    scene = rd.Scene.load(SPOT)
    cam = cli._camera(_args("--view", "145,20"), scene, 64, 48)
    cli._apply_lighting(_args("--view", "145,20"), scene, cam)
    (light,) = scene.lights
    expected = headlight(cam, scene.bounds())
    np.testing.assert_array_equal(light.position, expected.position)
    np.testing.assert_array_equal(light.intensity, expected.intensity)


def test_headlight_for_an_eye_at_the_centre():
    cam = rd.Camera.look_at(BOUNDS.mean(axis=0), BOUNDS.mean(axis=0) + (0, 0, -1))
    light = headlight(cam, BOUNDS)
    diag = np.linalg.norm(BOUNDS[1] - BOUNDS[0])
    np.testing.assert_allclose(light.position - cam.position, diag * (0.3 * cam.pose[:3, 0] + 0.4 * cam.pose[:3, 1]))
    np.testing.assert_allclose(light.intensity, np.sum((light.position - BOUNDS.mean(axis=0)) ** 2))
