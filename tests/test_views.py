"""rd.views (orbit, Fibonacci sphere, random) and rd.render_views: the views are where their
formulas put them, fit the scene's bounds, and render as separate render() calls do, with the
camera-independent work done once."""
from __future__ import annotations

import math

import numpy as np
import pytest

import renderer as rd
import renderer.flatten as flatten


def _eye_directions(cameras, target):
    d = np.array([c.position - target for c in cameras])
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def test_orbit_positions():
    cams = rd.views.orbit(6, elevation=30, radius=2.0, target=(1.0, 0.0, -1.0))
    target = np.array([1.0, 0.0, -1.0])
    for k, cam in enumerate(cams):
        az, el = math.radians(60 * k), math.radians(30)
        want = target + 2.0 * np.array([math.sin(az) * math.cos(el), math.sin(el), math.cos(az) * math.cos(el)])
        np.testing.assert_allclose(cam.position, want, atol=1e-12)
        # looking at the target: -Z of the pose points from the eye to it
        np.testing.assert_allclose(-cam.pose[:3, 2], (target - want) / 2.0, atol=1e-12)
        assert cam.pose[1, 1] > 0  # +Y up in the image


def test_sphere_is_the_fibonacci_lattice():
    n = 50
    d = _eye_directions(rd.views.sphere(n, radius=1.0), np.zeros(3))
    np.testing.assert_allclose(d[:, 1], 1.0 - (2.0 * np.arange(n) + 1.0) / n, atol=1e-12)
    # evenly spread: every direction's nearest neighbour is about as far as the others'
    gaps = np.sort(np.arccos(np.clip(d @ d.T, -1, 1)), axis=1)[:, 1]
    assert gaps.max() / gaps.min() < 2.0
    assert np.linalg.norm(d.mean(axis=0)) < 0.05


def test_random_is_seeded_and_uniform():
    a = [c.position for c in rd.views.random(200, seed=3, radius=1.0)]
    b = [c.position for c in rd.views.random(200, seed=3, radius=1.0)]
    np.testing.assert_array_equal(a, b)
    c = [c.position for c in rd.views.random(200, seed=4, radius=1.0)]
    assert not np.allclose(a, c)
    assert np.linalg.norm(np.mean(a, axis=0)) < 0.15  # no side preferred


@pytest.mark.parametrize("make", [lambda b: rd.views.orbit(8, 20, bounds=b),
                                  lambda b: rd.views.sphere(12, bounds=b),
                                  lambda b: rd.views.random(12, seed=1, bounds=b)])
def test_fitted_views_see_the_whole_box(make):
    bounds = np.array([[-1.0, -0.5, -2.0], [3.0, 0.5, 0.0]])
    corners = np.array([[bounds[i][0], bounds[j][1], bounds[k][2]] for i in (0, 1) for j in (0, 1)
                        for k in (0, 1)])
    for cam in make(bounds):
        view = np.linalg.inv(cam.pose)
        local = corners @ view[:3, :3].T + view[:3, 3]
        depth = -local[:, 2]
        assert np.all(depth > cam.znear) and np.all(depth < cam.zfar)
        t = math.tan(cam.yfov / 2)
        assert np.all(np.abs(local[:, 0]) <= t * depth) and np.all(np.abs(local[:, 1]) <= t * depth)


def test_views_check_their_arguments():
    with pytest.raises(ValueError, match="radius"):
        rd.views.orbit(4)
    with pytest.raises(ValueError, match="positive integer"):
        rd.views.sphere(0, radius=1)
    with pytest.raises(ValueError, match="elevation"):
        rd.views.orbit(4, elevation=90, radius=1)


def _scene():
    tex = rd.Texture(np.random.default_rng(5).random((16, 16, 3)).astype(np.float32), colorspace="linear")
    mesh = rd.Mesh([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], [[0, 1, 2], [0, 2, 3]],
                   uvs=[[0, 0], [1, 0], [1, 1], [0, 1]], material=rd.Material(diffuse_texture=tex))
    scene = rd.Scene(ambient=(0.2, 0.2, 0.2))
    scene.add(mesh)
    scene.add(rd.DirectionalLight((0, 0, -1)))
    return scene


def test_render_views_equals_render_and_shares_the_flatten_work(monkeypatch):
    scene = _scene()
    cams = rd.views.orbit(3, elevation=10, bounds=scene)
    calls = []
    original = flatten._mesh_world

    def counting(mesh, pose):
        calls.append(1)
        return original(mesh, pose)

    rd.clear_caches()
    monkeypatch.setattr(flatten, "_mesh_world", counting)
    aovs = ("depth", "normal", "triangle_id", "instance")  # the default variant's AOVs, and masks
    frames = list(rd.render_views(scene, cams, 32, 32, aovs=aovs))
    assert len(calls) == 1  # world geometry made once, for the first view
    monkeypatch.undo()
    assert len(frames) == 3
    for cam, frame in zip(cams, frames):
        alone = rd.render(scene, cam, 32, 32, aovs=aovs)
        np.testing.assert_array_equal(frame.color, alone.color)
        np.testing.assert_array_equal(frame.depth, alone.depth)
        np.testing.assert_array_equal(frame.instance_id, alone.instance_id)
    # every view sees the quad, and the kept frames are distinct arrays
    assert all((f.instance_id == 0).any() for f in frames)
    assert frames[0].color is not frames[1].color and not np.array_equal(frames[0].color, frames[1].color)


def test_render_views_wants_cameras():
    with pytest.raises(TypeError, match=r"cameras\[0\]"):
        next(rd.render_views(_scene(), [np.eye(4)], 8, 8))
