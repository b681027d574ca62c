"""A lat-long sky seen near its poles and across its seam, against a supersampled truth.

The truth of a pixel is the mean of the map's base level over the pixel: 8 x 8 rays through
its sub-pixel centres, each read bilinearly (plain numpy, float64, written here from the
conventions: u = 0.5 + atan2(x, -z) / 2π, v = 0.5 + asin(y) / π, the image's top row at the
north pole, u repeating and v clamped). The renderer reads a mip level chosen from the
footprint; near the poles the texture's own du grows without bound, and a level chosen from it
is the map's average instead of what the pixel sees.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import renderer as rd

W_MAP, H_MAP = 128, 64
CAP = 17.0  # degrees: the caps around the poles are one colour each
NORTH = np.array([1.0, 1.0, 1.0])
SOUTH = np.array([0.2, 0.4, 0.9])
SIZE = 24
SUB = 8


def _map() -> np.ndarray:
    """(H_MAP, W_MAP, 3) float32: a 4-texel checker of two colours between the caps."""
    j, i = np.mgrid[0:H_MAP, 0:W_MAP]
    latitude = 90.0 - (j + 0.5) * 180.0 / H_MAP  # row 0 at the top: the north pole
    checker = ((i // 4 + j // 4) % 2).astype(bool)
    img = np.where(checker[..., None], [0.9, 0.1, 0.1], [0.1, 0.8, 0.2])
    img[latitude > 90.0 - CAP] = NORTH
    img[latitude < -90.0 + CAP] = SOUTH
    return img.astype(np.float32)


def _bilinear(img, u, v):
    """Bilinear lookups of img at (u, v) arrays: u repeats, v clamps; v = 1 is the top row."""
    h, w = img.shape[:2]
    x = u * w - 0.5
    y = (1.0 - v) * h - 0.5
    x0 = np.floor(x).astype(int)
    y0 = np.floor(y).astype(int)
    fx = (x - x0)[..., None]
    fy = (y - y0)[..., None]
    xa, xb = x0 % w, (x0 + 1) % w
    ya, yb = np.clip(y0, 0, h - 1), np.clip(y0 + 1, 0, h - 1)
    img = img.astype(np.float64)
    return ((1 - fx) * (1 - fy) * img[ya, xa] + fx * (1 - fy) * img[ya, xb]
            + (1 - fx) * fy * img[yb, xa] + fx * fy * img[yb, xb])


def _truth(img, camera, size) -> np.ndarray:
    """(size, size, 3) float64: each pixel's mean over SUB x SUB rays through its sub-pixels."""
    t = math.tan(camera.yfov / 2)
    s = (np.arange(size * SUB) + 0.5) / (size * SUB)
    x_ndc, y_ndc = np.meshgrid(2 * s - 1, 1 - 2 * s)
    rays = np.stack([x_ndc * t, y_ndc * t, -np.ones_like(x_ndc)], axis=-1) @ camera.pose[:3, :3].T
    d = rays / np.linalg.norm(rays, axis=-1, keepdims=True)
    u = 0.5 + np.arctan2(d[..., 0], -d[..., 2]) / (2 * math.pi)
    v = 0.5 + np.arcsin(np.clip(d[..., 1], -1, 1)) / math.pi
    return _bilinear(img, u, v).reshape(size, SUB, size, SUB, 3).mean(axis=(1, 3))


def _sky(img):
    scene = rd.Scene()
    scene.environment = rd.Environment(img, format="latlong", colorspace="linear")
    return scene


def _looking(direction, up, yfov_degrees):
    return rd.Camera.look_at(eye=(0, 0, 0), target=direction, up=up, yfov=math.radians(yfov_degrees),
                             znear=0.1, zfar=10)


@pytest.mark.parametrize("direction, colour", [((0, 1, 0), NORTH), ((0, -1, 0), SOUTH)],
                         ids=["north", "south"])
def test_straight_at_a_pole_reads_the_cap(direction, colour):
    img = _map()
    camera = _looking(direction, (0, 0, -1), 5.0)
    frame = rd.render(_sky(img), camera, SIZE, SIZE)  # the default AOVs: a variant the suite shares
    truth = _truth(img, camera, SIZE)
    np.testing.assert_allclose(truth, np.broadcast_to(colour, truth.shape), atol=1e-12)  # the cap
    np.testing.assert_allclose(frame.color, truth, rtol=0, atol=1e-5)


@pytest.mark.parametrize("direction, up, yfov", [
    ((0.0, math.sin(math.radians(75)), -math.cos(math.radians(75))), (0, 1, 0), 40.0),  # the cap's edge
    ((0.0, -math.sin(math.radians(75)), math.cos(math.radians(75))), (0, 1, 0), 40.0),
    ((0.0, 0.0, 1.0), (0, 1, 0), 40.0),  # the seam, u = 0 = 1, runs down the middle
], ids=["north-edge", "south-edge", "seam"])
def test_near_the_poles_and_across_the_seam_the_frame_follows_the_truth(direction, up, yfov):
    img = _map()
    camera = _looking(direction, up, yfov)
    frame = rd.render(_sky(img), camera, SIZE, SIZE)
    error = np.abs(frame.color.astype(np.float64) - _truth(img, camera, SIZE)).max(axis=2)
    print(f"\n[lat-long {direction}] error vs truth: mean {error.mean():.4f}, max {error.max():.4f}")
    assert error.mean() < 0.05 and error.max() < 0.3
