"""Camera.from_intrinsics, camera.K, world_to_camera_cv and the OpenCV <-> OpenGL pose
conversions, against OpenCV's pinhole formula written here (docs/conventions.md#cameras-from-intrinsics):

    u = fx X / Z + cx,   v = fy Y / Z + cy,   (X, Y, Z) = R X_world + t  (+X right, +Y down, +Z forward)

with (0, 0) the centre of the top-left pixel. The raster's snapped vertex positions (setup,
1/256 pixel) and the first moment of an 8 x 8 supersampled triangle's coverage must land where
the formula says, with non-square pixels and an off-centre principal point.
"""
import math

import numpy as np
import pytest

import renderer as rd
from renderer.camera import cv_from_pose, pose_from_cv
from renderer.kernels import setup as ksetup
from renderer.kernels import vertex as kvertex
from renderer.render import clip_transform
from renderer.tile_threads import run_workers

SUB = 256  # setup's sub-pixel grid
FX, FY, CX, CY, W, H = 61.0, 47.5, 37.3, 20.6, 80, 48  # non-square pixels, principal point off centre


def random_pose(rng):
    """A random rigid camera-to-world pose (OpenGL convention)."""
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    pose = np.eye(4)
    pose[:3, :3] = q
    pose[:3, 3] = rng.uniform(-5, 5, 3)
    return pose


def cross2(a, b):
    """The z component of the cross product of 2-D vectors (..., 2)."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def cv_project(points_world, R, t, fx, fy, cx, cy):
    """OpenCV's pinhole projection: (N, 2) pixel coordinates and (N,) depths Z."""
    cam = points_world @ np.asarray(R).T + t
    return np.stack([fx * cam[:, 0] / cam[:, 2] + cx, fy * cam[:, 1] / cam[:, 2] + cy], axis=1), cam[:, 2]


def gl_to_cv_by_hand(pose):
    """OpenCV extrinsics of a GL camera-to-world pose, written from the frames' definitions: the
    GL camera's axes in world space are its pose's columns (right, up, back); OpenCV's camera
    axes are right, down (= -up), forward (= -back), and R's rows are those axes."""
    right, up, back, centre = pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3]
    R = np.stack([right, -up, -back])
    return R, -R @ centre


def points_in_view(rng, n, R, t, fx, fy, cx, cy, width, height, depth=(2.0, 9.0)):
    """n world points whose OpenCV pixel coordinates lie inside the image."""
    u = rng.uniform(-0.5, width - 0.5, n)
    v = rng.uniform(-0.5, height - 0.5, n)
    Z = rng.uniform(*depth, n)
    cam = np.stack([(u - cx) / fx * Z, (v - cy) / fy * Z, Z], axis=1)
    return (cam - t) @ R  # R orthonormal: X_world = R^T (X_cv - t)


# ----------------------------------------------------------------------------- K and the conversions

def test_K_of_an_intrinsics_camera_is_its_own_and_scales_with_the_image():
    cam = rd.Camera.from_intrinsics(FX, FY, CX, CY, W, H)
    np.testing.assert_array_equal(cam.K(W, H), [[FX, 0, CX], [0, FY, CY], [0, 0, 1]])
    # Twice the size: the same view, each pixel split in 2 x 2; the pixel whose centre is u
    # becomes the pixels around 2u + 0.5.
    K2 = cam.K(2 * W, 2 * H)
    np.testing.assert_allclose(K2, [[2 * FX, 0, 2 * CX + 0.5], [0, 2 * FY, 2 * CY + 0.5], [0, 0, 1]],
                               rtol=1e-15)
    with pytest.raises(ValueError, match="aspect ratio"):
        cam.K(W, H + 1)
    scene = rd.Scene()
    with pytest.raises(ValueError, match="80x48"):
        rd.render(scene, cam, 64, 64)


def test_K_of_a_yfov_camera():
    yfov = math.radians(50.0)
    K = rd.Camera(yfov=yfov).K(120, 90)
    f = 45.0 / math.tan(yfov / 2)  # half the height over tan(yfov / 2)
    np.testing.assert_allclose(K, [[f, 0, 59.5], [0, f, 44.5], [0, 0, 1]], rtol=1e-14)
    with pytest.raises(ValueError, match="orthographic"):
        rd.Camera.orthographic(1.0, 1.0).K(10, 10)


@pytest.mark.parametrize("seed", range(4))
def test_pose_conversions_round_trip_and_match_the_frames(seed):
    rng = np.random.default_rng(seed)
    pose = random_pose(rng)
    R, t = cv_from_pose(pose)
    R_ref, t_ref = gl_to_cv_by_hand(pose)
    np.testing.assert_allclose(R, R_ref, atol=1e-14)
    np.testing.assert_allclose(t, t_ref, atol=1e-13)
    np.testing.assert_allclose(pose_from_cv(R, t), pose, atol=1e-13)
    # And the other way round from OpenCV extrinsics.
    R2 = random_pose(rng)[:3, :3]
    t2 = rng.uniform(-3, 3, 3)
    back = cv_from_pose(pose_from_cv(R2, t2))
    np.testing.assert_allclose(back[0], R2, atol=1e-14)
    np.testing.assert_allclose(back[1], t2, atol=1e-13)
    # world_to_camera_cv: a (3, 4) [R | t] that maps world points to OpenCV camera coordinates,
    # which are the GL eye coordinates with y and z negated.
    cam = rd.Camera(pose=pose)
    Rt = cam.world_to_camera_cv()
    assert Rt.shape == (3, 4) and Rt.dtype == np.float64
    X = rng.normal(size=(10, 3))
    eye = (np.linalg.inv(pose) @ np.c_[X, np.ones(10)].T).T[:, :3]
    np.testing.assert_allclose(X @ Rt[:, :3].T + Rt[:, 3], eye * [1, -1, -1], atol=1e-12)


# ----------------------------------------------------------------------------- where vertices land

def snapped_corners(camera, points_world, width, height):
    """The raster's snapped vertex positions, in pixels (y down) from the image's corner, of the
    triangles (points_world in threes), through the renderer's own clip transform, vertex stage
    and setup (renderer/render.py, kernels/vertex.py, kernels/setup.py), as setup stores them
    (oriented, so each triangle's corners come back as a set); and the unsnapped positions
    x / w, y / w of the same clip coordinates."""
    n = len(points_world)
    positions = np.ascontiguousarray(points_world, np.float64)
    rel = np.zeros((n, 3), np.float32)
    clip = np.zeros((n, 4))
    run_workers(kvertex.project_vertices, 1, positions, camera.position,
                clip_transform(camera, width, height), rel, clip)
    faces = np.arange(n, dtype=np.int32).reshape(-1, 3)
    k = len(faces)
    corners = np.zeros((k, 3, 2), np.int32)
    run_workers(ksetup.setup_triangles, 1, clip, faces, np.arange(k, dtype=np.int32),
                np.full(k, -1, np.int32), np.zeros((0, 3, 4)), np.zeros((0, 3, 3)), width, height,
                np.zeros(k, np.uint8), 0, corners, np.zeros((k, 4), np.int32), np.zeros((k, 4, 3)))
    exact = np.stack([(clip[:, 0] / clip[:, 3] + 1) * 0.5 * width,
                      (1 - clip[:, 1] / clip[:, 3]) * 0.5 * height], axis=1)
    return corners / SUB, exact


def match_corners(corners, expected):
    """For each triangle, the largest distance from an expected position (3, 2) to the nearest
    corner of the snapped triangle (its corners are reordered by setup)."""
    d = np.abs(corners[:, :, None, :] - expected[:, None, :, :]).max(axis=-1)  # (k, corner, expected)
    return d.min(axis=1).max(axis=1)


@pytest.mark.parametrize("seed", range(3))
def test_snapped_vertices_land_where_opencv_projects_them(seed, record_property):
    rng = np.random.default_rng(seed)
    R, t = random_pose(rng)[:3, :3], rng.uniform(-2, 2, 3)
    cam = rd.Camera.from_intrinsics(FX, FY, CX, CY, W, H, pose=pose_from_cv(R, t), znear=0.5,
                                    zfar=50.0)
    # Random points: the unsnapped position is the formula's (+ 0.5: pixel centres are at
    # integers in OpenCV's convention, at i + 0.5 on the raster's screen), and the snapped one
    # is the formula's rounded to the 1/256 grid.
    X = points_in_view(rng, 300, R, t, FX, FY, CX, CY, W, H)
    uv, _ = cv_project(X, R, t, FX, FY, CX, CY)
    snapped, exact = snapped_corners(cam, X, W, H)
    err_exact = np.abs(exact - (uv + 0.5)).max()
    assert err_exact < 1e-9
    # Grid-aligned targets: the snapped position must be the formula's, to rounding.
    uv_grid = np.round((uv + 0.5) * SUB) / SUB - 0.5
    Z = (X @ R.T + t)[:, 2]
    cam_pts = np.stack([(uv_grid[:, 0] - CX) / FX * Z, (uv_grid[:, 1] - CY) / FY * Z, Z], axis=1)
    Xg = (cam_pts - t) @ R
    snapped_g, _ = snapped_corners(cam, Xg, W, H)
    ok = np.abs(cross2(uv_grid[1::3] - uv_grid[0::3], uv_grid[2::3] - uv_grid[0::3])) > 1e-3
    err_grid = match_corners(snapped_g, (uv_grid + 0.5).reshape(-1, 3, 2))[ok].max()
    record_property("max_snapped_error_px_on_grid", float(err_grid))
    assert err_grid < 1e-3
    # Off the grid: within half a sub-pixel step (setup's rounding) of the formula.
    ok = np.abs(cross2(uv[1::3] - uv[0::3], uv[2::3] - uv[0::3])) > 1e-3
    err = match_corners(snapped, (uv + 0.5).reshape(-1, 3, 2))[ok].max()
    record_property("max_snapped_error_px", float(err))
    assert err <= 0.5 / SUB + 1e-9


def test_a_yfov_camera_projects_with_its_K():
    rng = np.random.default_rng(7)
    pose = random_pose(rng)
    cam = rd.Camera(pose=pose, yfov=math.radians(40), znear=0.5, zfar=50.0)
    K = cam.K(70, 50)
    R, t = cv_from_pose(pose)
    X = points_in_view(rng, 99, R, t, K[0, 0], K[1, 1], K[0, 2], K[1, 2], 70, 50)
    uv, _ = cv_project(X, R, t, K[0, 0], K[1, 1], K[0, 2], K[1, 2])
    _, exact = snapped_corners(cam, X, 70, 50)
    assert np.abs(exact - (uv + 0.5)).max() < 1e-9


# ----------------------------------------------------------------------------- coverage moments

def coverage_scene(world_triangle):
    """One triangle of constant colour 1 (ambient only, Ia = 1) on black: a pixel's resolved
    value is the share of its samples the triangle covers."""
    material = rd.Material(ambient=(1, 1, 1), diffuse=(0, 0, 0), specular=(0, 0, 0), shininess=1.0)
    scene = rd.Scene(ambient=(1, 1, 1), background=(0, 0, 0))
    scene.add(rd.Mesh(world_triangle, [(0, 1, 2)], material=material))
    return scene


@pytest.mark.parametrize("seed", range(4))
def test_the_first_moment_of_supersampled_coverage_is_the_projected_centroid(seed, record_property):
    rng = np.random.default_rng(100 + seed)
    R, t = random_pose(rng)[:3, :3], rng.uniform(-1, 1, 3)
    cam = rd.Camera.from_intrinsics(FX, FY, CX, CY, W, H, pose=pose_from_cv(R, t), znear=0.5,
                                    zfar=50.0)
    # A small triangle (sides of about 4-9 pixels) somewhere inside the image, off the centre.
    centre = rng.uniform([12, 10], [W - 12, H - 10])
    angles = rng.uniform(0, 2 * np.pi) + np.array([0.0, 2.1, 4.2]) + rng.uniform(-0.3, 0.3, 3)
    uv = centre + rng.uniform(3.0, 6.0, (3, 1)) * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    Z = rng.uniform(2.0, 6.0, 3)
    cam_pts = np.stack([(uv[:, 0] - CX) / FX * Z, (uv[:, 1] - CY) / FY * Z, Z], axis=1)
    world = (cam_pts - t) @ R
    frame = rd.render(coverage_scene(world), cam, ssaa=8, aovs=())
    cov = frame.color[..., 0].astype(np.float64)
    assert 8.0 < cov.sum() < 80.0, cov.sum()
    jj, ii = np.mgrid[0:H, 0:W]  # OpenCV: the centre of pixel (i, j) is (i, j)
    moment = np.array([(cov * ii).sum(), (cov * jj).sum()]) / cov.sum()
    truth = cv_project(world, R, t, FX, FY, CX, CY)[0].mean(axis=0)  # area centroid = vertex mean
    err = np.abs(moment - truth).max()
    record_property("centroid_error_px", float(err))
    assert err < 0.05
    # The coverage is where the triangle is: its area in pixels as well.
    area = 0.5 * abs(cross2(uv[1] - uv[0], uv[2] - uv[0]))
    assert abs(cov.sum() - area) < 0.02 * area


def test_a_yfov_camera_and_its_intrinsics_render_the_same_image():
    rng = np.random.default_rng(3)
    pose = random_pose(rng)
    cam = rd.Camera(pose=pose, yfov=math.radians(55), znear=0.5, zfar=50.0)
    K = cam.K(64, 40)
    twin = rd.Camera.from_intrinsics(K[0, 0], K[1, 1], K[0, 2], K[1, 2], 64, 40, pose=pose,
                                     znear=0.5, zfar=50.0)
    R, t = cv_from_pose(pose)
    world = points_in_view(rng, 3, R, t, K[0, 0], K[1, 1], K[0, 2], K[1, 2], 64, 40)
    scene = coverage_scene(world)
    scene.add(rd.PointLight(pose[:3, 3], (5, 5, 5)))
    a = rd.render(scene, cam, 64, 40, aovs=("depth",))
    b = rd.render(scene, twin, aovs=("depth",))  # the camera's own size by default
    assert a.color.shape == b.color.shape == (40, 64, 3)
    np.testing.assert_allclose(b.color, a.color, rtol=0, atol=1e-6)
    np.testing.assert_allclose(b.depth, a.depth, rtol=1e-6)
    assert (a.depth > 0).sum() > 20
