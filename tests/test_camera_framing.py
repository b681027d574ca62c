"""Camera.framing against a perspective projection written here: the box's eight corners land in
the view, the nearest framing puts one of them on the view's edge, and `margin` moves the eye
back by exactly that factor, so every corner is strictly inside.
"""
import math

import numpy as np
import pytest

import renderer as rd

BOXES = {
    "unit cube": [(-1, -1, -1), (1, 1, 1)],
    "off-centre": [(10.0, -3.0, 4.0), (12.5, -1.0, 9.0)],
    "thin slab": [(-5.0, 0.0, -5.0), (5.0, 0.01, 5.0)],
    "needle": [(0.0, 0.0, 0.0), (0.1, 8.0, 0.1)],
    "flat": [(-2.0, -1.0, 3.0), (2.0, 1.0, 3.0)],
}
DIRECTIONS = [(0, 0, 1), (1, 0, 0), (1, 1, 1), (-0.3, -1.0, 0.2), (0.2, 0.5, -1.0)]
LENSES = [(math.radians(45), 1.0), (math.radians(90), 4 / 3), (math.radians(20), 0.5)]


def project(points, pose, yfov, aspect):
    """(n, 3) world points -> NDC x, y and the depth along the view (-z in camera space), with
    the camera looking down its local -Z, +Y up, +X right."""
    rot, eye = pose[:3, :3], pose[:3, 3]
    cam = (np.asarray(points, np.float64) - eye) @ rot  # = rot.T @ (p - eye) per row
    depth = -cam[:, 2]
    tan_y = math.tan(yfov / 2)
    return cam[:, 0] / (depth * tan_y * aspect), cam[:, 1] / (depth * tan_y), depth


def corners(bounds):
    lo, hi = np.asarray(bounds, np.float64)
    return np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]]
                     for i in (0, 1) for j in (0, 1) for k in (0, 1)])


def moved_to(pose, distance, centre):
    """The same camera, its eye moved along its line of sight to `distance` from `centre`."""
    out = pose.copy()
    out[:3, 3] = centre + pose[:3, 2] * distance
    return out


@pytest.mark.parametrize("box", sorted(BOXES))
@pytest.mark.parametrize("direction", DIRECTIONS)
@pytest.mark.parametrize("yfov, aspect", LENSES)
def test_box_corners_land_in_the_view(box, direction, yfov, aspect):
    for margin in (1.0, 1.05, 1.5):
        check_framing(BOXES[box], direction, yfov, aspect, margin)


def check_framing(bounds, direction, yfov, aspect, margin):
    cam = rd.Camera.framing(bounds, yfov=yfov, aspect=aspect, direction=direction, margin=margin)
    pose = cam.pose
    centre = np.mean(np.asarray(bounds, np.float64), axis=0)
    d = np.asarray(direction, np.float64) / np.linalg.norm(direction)
    # A rigid pose, the eye on the ray from the centre along `direction`, looking at the centre
    # with the world's +Y on the image's upper side.
    np.testing.assert_allclose(pose[:3, :3].T @ pose[:3, :3], np.eye(3), atol=1e-12)
    assert np.linalg.det(pose[:3, :3]) > 0
    eye_dir = pose[:3, 3] - centre
    distance = float(np.linalg.norm(eye_dir))
    np.testing.assert_allclose(eye_dir / distance, d, atol=1e-12)
    cx, cy, _ = project(centre[None], pose, yfov, aspect)
    np.testing.assert_allclose([cx[0], cy[0]], [0.0, 0.0], atol=1e-12)
    assert pose[:3, 1] @ np.array([0.0, 1.0, 0.0]) > 0
    assert abs(pose[:3, 0] @ np.array([0.0, 1.0, 0.0])) < 1e-12  # no roll

    # Every corner inside the view and between the clip planes.
    x, y, depth = project(corners(bounds), pose, yfov, aspect)
    reach = np.maximum(np.abs(x), np.abs(y))
    assert np.all(depth > cam.znear) and np.all(depth < cam.zfar)
    assert reach.max() <= 1.0 + 1e-12
    if margin > 1:
        assert reach.max() < 1.0
    # As close as it can be: at distance / margin one corner is exactly on the view's edge, so
    # any closer and a corner would leave the view.
    xt, yt, dt = project(corners(bounds), moved_to(pose, distance / margin, centre), yfov, aspect)
    assert np.all(dt > 0)
    np.testing.assert_allclose(np.maximum(np.abs(xt), np.abs(yt)).max(), 1.0, rtol=0, atol=1e-12)


def test_framing_a_sphere_of_points_keeps_them_in_view():
    # Points on a sphere inside the box are inside the view too (the box holds them).
    rng = np.random.default_rng(12)
    pts = rng.normal(size=(500, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    pts = pts * 2.0 + (3.0, -1.0, 0.5)
    bounds = np.stack([pts.min(axis=0), pts.max(axis=0)])
    for direction in DIRECTIONS:
        cam = rd.Camera.framing(bounds, yfov=math.radians(30), aspect=1.6, direction=direction)
        x, y, depth = project(pts, cam.pose, math.radians(30), 1.6)
        assert np.all(depth > cam.znear)
        assert np.all(np.abs(x) < 1) and np.all(np.abs(y) < 1)
