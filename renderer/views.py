"""View generators for datasets: lists of cameras around a target, on an orbit, spread evenly
over a sphere (Fibonacci) or at random, each able to fit a scene's bounds.

`rd.views.orbit(8, elevation=20, bounds=scene.bounds())` gives eight cameras that all see the
whole scene from the same distance; `rd.render_views(scene, cameras, width, height)` renders
them. Angles are in degrees, azimuth about +Y from +Z towards +X (`renderer.camera.view_direction`).
"""
from __future__ import annotations

import math

import numpy as np

from .camera import DEFAULT_YFOV, Camera, bounds_sphere, clip_planes

__all__ = ["orbit", "sphere", "random", "fit_distance"]

MARGIN = 1.05  # the fitted distance leaves this much room around the bounding sphere
_GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


def fit_distance(radius: float, yfov: float = DEFAULT_YFOV, aspect: float = 1.0,
                 margin: float = MARGIN) -> float:
    """The eye distance (float) from a sphere's centre at which a camera of vertical field of
    view `yfov` (radians) and `aspect` = width / height sees the whole sphere of `radius`, from
    any direction: radius / sin(half the smaller field of view), times `margin`."""
    half = min(yfov / 2.0, math.atan(math.tan(yfov / 2.0) * aspect))
    return float(radius) / math.sin(half) * margin


def _frame(bounds, target, radius, yfov, aspect):
    """(target (3,), eye distance, bounding radius or None) from the arguments of a generator."""
    if bounds is not None:
        if hasattr(bounds, "bounds") and callable(bounds.bounds):  # a Scene
            bounds = bounds.bounds()
        centre, sphere_radius = bounds_sphere(bounds)
        target = centre if target is None else np.asarray(target, dtype=np.float64)
        if radius is None:
            # the sphere around the bounds, seen from the target's distance to its far side
            reach = sphere_radius + float(np.linalg.norm(target - centre))
            radius = fit_distance(reach, yfov, aspect)
        return target, float(radius), sphere_radius
    if radius is None:
        raise ValueError("give radius (the eye's distance from target) or bounds to fit")
    target = np.zeros(3) if target is None else np.asarray(target, dtype=np.float64)
    return target, float(radius), None


def _cameras(directions, target, distance, sphere_radius, yfov, znear, zfar):
    if not (math.isfinite(distance) and distance > 0.0):
        raise ValueError(f"radius must be a positive distance, got {distance!r}")
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise ValueError("target must be three finite numbers")
    if sphere_radius is not None and (znear is None or zfar is None):
        near, far = clip_planes(distance, sphere_radius)
        znear = near if znear is None else znear
        zfar = far if zfar is None else zfar
    znear = 0.01 * distance if znear is None else znear
    zfar = 100.0 * distance if zfar is None else zfar
    cameras = []
    for d in directions:
        # +Y up, except looking straight down or up, where +Y is the view axis itself
        up = (0.0, 1.0, 0.0) if abs(d[1]) < 0.999 else (0.0, 0.0, -1.0 if d[1] > 0 else 1.0)
        cameras.append(Camera.look_at(target + d * distance, target, up, yfov=yfov,
                                      znear=znear, zfar=zfar))
    return cameras


def _check_count(n) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    return int(n)


def orbit(n: int, elevation: float = 20.0, radius: float | None = None, target=None, *,
          bounds=None, azimuth: float = 0.0, yfov: float = DEFAULT_YFOV, aspect: float = 1.0,
          znear: float | None = None, zfar: float | None = None) -> list:
    """`n` cameras on a circle around `target` at `elevation` degrees, the first at `azimuth`
    degrees, then every 360 / n degrees, all looking at `target` with +Y up.

    radius: the eyes' distance from target. bounds: a (2, 3) box or a Scene to fit: target
    defaults to its centre and radius to the distance at which every view sees the whole box
    (`fit_distance`), and znear / zfar follow `renderer.camera.clip_planes`. Without bounds,
    radius is required and target defaults to the origin. yfov in radians; aspect = width /
    height of the images. Returns a list of `Camera`."""
    n = _check_count(n)
    if not -90.0 < elevation < 90.0:
        raise ValueError(f"elevation must lie in (-90, 90) degrees, got {elevation!r}")
    target, distance, sphere_radius = _frame(bounds, target, radius, yfov, aspect)
    el = math.radians(elevation)
    directions = []
    for k in range(n):
        az = math.radians(azimuth + 360.0 * k / n)
        directions.append(np.array([math.sin(az) * math.cos(el), math.sin(el), math.cos(az) * math.cos(el)]))
    return _cameras(directions, target, distance, sphere_radius, yfov, znear, zfar)


def sphere(n: int, radius: float | None = None, target=None, *, bounds=None,
           yfov: float = DEFAULT_YFOV, aspect: float = 1.0, znear: float | None = None,
           zfar: float | None = None) -> list:
    """`n` cameras spread evenly over a sphere around `target` (the Fibonacci lattice: heights
    1 - (2k + 1) / n, azimuths k times the golden angle), looking at it. The other arguments
    as `orbit`'s."""
    n = _check_count(n)
    target, distance, sphere_radius = _frame(bounds, target, radius, yfov, aspect)
    directions = []
    for k in range(n):
        y = 1.0 - (2.0 * k + 1.0) / n
        ring = math.sqrt(max(0.0, 1.0 - y * y))
        phi = k * _GOLDEN_ANGLE
        directions.append(np.array([math.sin(phi) * ring, y, math.cos(phi) * ring]))
    return _cameras(directions, target, distance, sphere_radius, yfov, znear, zfar)


def random(n: int, seed: int = 0, radius: float | None = None, target=None, *, bounds=None,
           yfov: float = DEFAULT_YFOV, aspect: float = 1.0, znear: float | None = None,
           zfar: float | None = None) -> list:
    """`n` cameras at directions drawn uniformly over the sphere around `target` (normalised
    Gaussian vectors from numpy's default_rng(seed): the same views for the same seed), looking
    at it. The other arguments as `orbit`'s."""
    n = _check_count(n)
    target, distance, sphere_radius = _frame(bounds, target, radius, yfov, aspect)
    rng = np.random.default_rng(seed)
    directions = []
    while len(directions) < n:
        v = rng.standard_normal(3)
        length = float(np.linalg.norm(v))
        if length > 1e-9:
            directions.append(v / length)
    return _cameras(directions, target, distance, sphere_radius, yfov, znear, zfar)
