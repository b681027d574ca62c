"""The headlight: the light a scene without lights is rendered with (by the command line, and by
any library user who wants the same picture).
"""
from __future__ import annotations

import numpy as np

from .scene import PointLight

# (right, up) in units of the eye-to-centre distance: off the line of sight, so that the
# shading shows the shape instead of lighting every surface head-on.
HEADLIGHT_OFFSET = (0.3, 0.4)


def headlight(camera, bounds) -> PointLight:
    """A white point light up and to the right of `camera`'s eye, for the box `bounds` ((2, 3)
    float64 min and max, e.g. `Scene.bounds()`).

    It stands at eye + d (0.3 right + 0.4 up) in the camera's axes, d = the distance from the
    eye to the centre of `bounds` (or the box's diagonal, at least 1, when the eye is at the
    centre), with intensity |light - centre|² in each channel, so that the irradiance I / r² is
    1 at the centre. Returns a `PointLight` (position (3,) float64, intensity (3,) float64).
    """
    bounds = np.asarray(bounds, dtype=np.float64)
    centre = bounds.mean(axis=0)
    eye = camera.position
    d = float(np.linalg.norm(eye - centre))
    if d == 0.0:
        d = max(float(np.linalg.norm(np.ptp(bounds, axis=0))), 1.0)
    right, up = camera.pose[:3, 0], camera.pose[:3, 1]
    position = eye + d * (HEADLIGHT_OFFSET[0] * right + HEADLIGHT_OFFSET[1] * up)
    r2 = float(np.sum((position - centre) ** 2))
    return PointLight(position, (r2, r2, r2))
