"""Turntables: a scene seen from cameras evenly spaced on a circle around it, each fitted so that
the whole scene is in view, rendered one frame per camera.

The fit is that of the bounding sphere of the scene's bounds (`rd.views.orbit` with `bounds=`):
a sphere looks the same from every azimuth, so one distance keeps the scene inside the image in
every frame, where `Camera.framing`'s tighter box fit of the first view could cut a corner off a
later one. The frames are 360 / n degrees apart, so frame n would be frame 0 again: the spin
loops without a repeated frame.

`rd.turntable(scene)` returns the list of Frames; `iter_turntable` yields them one at a time (the
command line streams a spin to its file with it, whatever its length);
`renderer.turntable_output.save_turntable` (also `rd.save_turntable`) writes them to a GIF, an
MP4 or a folder of PNGs.
"""
from __future__ import annotations

import copy
import math

import numpy as np

from . import views
from .camera import DEFAULT_YFOV
from .headlight import headlight as _headlight
from .render import render
from .scene import Scene

__all__ = ["turntable", "iter_turntable", "turntable_cameras", "DEFAULT_FRAMES", "DEFAULT_ELEVATION",
           "DEFAULT_SIZE"]

DEFAULT_FRAMES = 60
DEFAULT_ELEVATION = 20.0
# Smaller than a single render's 700 x 700: a turntable puts 60 images in one file, and a GIF of
# 700 x 700 frames runs to many megabytes.
DEFAULT_SIZE = 400


def _count(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _degrees(value, name: str) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number of degrees, got {value!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number of degrees, got {value!r}")
    return value


def turntable_cameras(bounds, frames: int = DEFAULT_FRAMES, elevation: float = DEFAULT_ELEVATION,
                      azimuth: float = 0.0, width: int = DEFAULT_SIZE, height: int = DEFAULT_SIZE,
                      yfov: float = DEFAULT_YFOV) -> list:
    """The `frames` cameras of a turntable of `bounds` ((2, 3) float min and max, or a Scene),
    for width x height images: on a circle about the vertical (+Y) axis through the bounds'
    centre, at `elevation` degrees (in (-90, 90)), the first at `azimuth` degrees (about +Y, from
    +Z towards +X, as `--view`), then every 360 / frames degrees towards +X, all looking at the
    centre with +Y up.

    Their distance is the one at which the bounds' bounding sphere fits inside the view of
    vertical field of view `yfov` (radians) and aspect width / height, with a 5 % margin
    (`rd.views.fit_distance`), so every frame sees the whole box; znear and zfar follow
    `renderer.camera.clip_planes`. Returns a list of `Camera`."""
    frames = _count(frames, "frames")
    width, height = _count(width, "width"), _count(height, "height")
    if hasattr(bounds, "bounds") and callable(bounds.bounds):
        bounds = bounds.bounds()
    return views.orbit(frames, _degrees(elevation, "elevation"), bounds=bounds,
                       azimuth=_degrees(azimuth, "azimuth"), yfov=yfov, aspect=width / height)


def iter_turntable(scene: Scene, frames: int = DEFAULT_FRAMES, elevation: float = DEFAULT_ELEVATION,
                   width: int | None = None, height: int | None = None, azimuth: float = 0.0,
                   rgba: bool = False, *, yfov: float = DEFAULT_YFOV, headlight: bool = True,
                   **render_options):
    """An iterator over the Frames of a turntable of `scene`, one per camera of
    `turntable_cameras`, rendered as it is advanced: one frame in memory at a time.

    The arguments are `turntable`'s. Its own arguments are checked when it is called; the
    render options when the first frame is drawn."""
    if not isinstance(scene, Scene):
        raise TypeError("scene must be a renderer.Scene")
    width = DEFAULT_SIZE if width is None else width
    height = DEFAULT_SIZE if height is None else height
    bounds = scene.bounds()
    cameras = turntable_cameras(bounds, frames, elevation, azimuth, width, height, yfov)
    aovs = render_options.pop("aovs", ())
    aovs = (aovs,) if isinstance(aovs, str) else tuple(aovs)
    if rgba and "alpha" not in aovs:
        aovs += ("alpha",)
    render_options["aovs"] = aovs
    lit = scene
    if headlight and not scene.lights:
        # One copy for the whole spin, whose light is moved frame by frame: the caller's scene
        # is left as it was, and the copy stays the same object for the renderer's per-scene
        # caches, so the world geometry is built once.
        lit = copy.copy(scene)
        lit.lights = []
    return _frames(lit, cameras, width, height, bounds, lit is not scene, render_options)


def _frames(scene, cameras, width, height, bounds, follow, options):
    for camera in cameras:
        if follow:
            scene.lights = [_headlight(camera, bounds)]
        yield render(scene, camera, width, height, **options)


def turntable(scene: Scene, frames: int = DEFAULT_FRAMES, elevation: float = DEFAULT_ELEVATION,
              width: int | None = None, height: int | None = None, azimuth: float = 0.0,
              rgba: bool = False, *, yfov: float = DEFAULT_YFOV, headlight: bool = True,
              **render_options) -> list:
    """Render a turntable of `scene`: a list of `frames` Frames (renderer.Frame), width x height
    (default 400 x 400), seen from cameras circling the scene at `elevation` degrees, the first
    at `azimuth` degrees, every one fitted to the scene's bounding sphere so that the whole
    scene is in every frame (`turntable_cameras`).

    rgba: also render coverage alpha (`aovs` gains "alpha"): each frame's `alpha` (H, W)
    float32 and `rgba()` (H, W, 4) float32. headlight: when the scene has no lights, light each
    frame with `renderer.headlight.headlight` of its own camera, the command line's default
    light, which then turns with the camera, as a scene on a turntable under a fixed lamp would
    look; the scene itself is not changed. A scene with lights keeps them where they are.
    render_options: `rd.render`'s keywords (shading, msaa, ssaa, texture_filter, ...);
    `aovs` defaults to none beside colour here, since a spin is many frames and its files hold
    colour only. yfov: vertical field of view in radians.

    The list holds every frame's buffers (12 bytes a pixel of float32 colour, 16 with alpha:
    60 frames of 400 x 400 take 115 MB): for a long or large spin, `iter_turntable` yields the
    same frames one at a time. Write them with
    `renderer.turntable_output.save_turntable(frames, path, fps)`.
    """
    return list(iter_turntable(scene, frames, elevation, width, height, azimuth, rgba, yfov=yfov,
                               headlight=headlight, **render_options))
