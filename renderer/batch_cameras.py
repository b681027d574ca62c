"""The cameras of a batch manifest line, and what the dataset files say about each of them.

A line's views (normalised by renderer/batch_manifest.py) are either a generator of `rd.views`
(`{"kind": "orbit" | "sphere" | "random", "args": {...}}`) or a list of explicit views
(`{"kind": "list", "list": [...]}`). `cameras_for` turns them into `Camera`s for a scene's
bounds: generators fit the bounds (`rd.views`' `bounds=`), and explicit views without znear /
zfar take `renderer.camera.clip_planes` from them. The manifest checks every line by building
its cameras for a unit box, so a line that parses also builds cameras for any non-empty scene.

`camera_record` is one view's entry in transforms.json and cameras.json: OpenCV's K and
world-to-camera [R | t], and the OpenGL camera-to-world pose (docs/conventions.md#cameras-from-intrinsics).
"""
from __future__ import annotations

import math

import numpy as np

from . import views as view_generators
from .camera import Camera, bounds_sphere, clip_planes

# The keyword arguments of each generator that a manifest may give (yfov in degrees there),
# and the ones it must give.
GENERATOR_ARGS = {
    "orbit": ("n", "elevation", "azimuth", "radius", "target", "yfov", "znear", "zfar"),
    "sphere": ("n", "radius", "target", "yfov", "znear", "zfar"),
    "random": ("n", "seed", "radius", "target", "yfov", "znear", "zfar"),
}
REQUIRED_GENERATOR_ARGS = ("n",)
UNIT_BOX = np.array([[-0.5, -0.5, -0.5], [0.5, 0.5, 0.5]])  # what a line is checked against


def view_count(views: dict) -> int:
    """How many views a normalised views entry makes."""
    return int(views["args"]["n"]) if views["kind"] in GENERATOR_ARGS else len(views["list"])


def cameras_for(views: dict, bounds, width: int, height: int) -> list:
    """The `Camera`s (one per view, in order) of a normalised views entry for a scene with
    `bounds` ((2, 3) float64 min and max) rendered at width x height. Raises ValueError (or
    TypeError) with a message naming the bad value."""
    bounds = np.asarray(bounds, dtype=np.float64)
    if not np.any(bounds[1] > bounds[0]):
        raise ValueError("the scene has no geometry to place views around (empty bounds)")
    kind = views["kind"]
    if kind in GENERATOR_ARGS:
        args = dict(views["args"])
        if args.get("yfov") is not None:
            args["yfov"] = math.radians(args["yfov"])
        for key in ("target",):
            if args.get(key) is not None:
                args[key] = np.asarray(args[key], dtype=np.float64)
        return getattr(view_generators, kind)(**args, bounds=bounds, aspect=width / height)
    cameras = []
    for k, view in enumerate(views["list"]):
        try:
            cameras.append(explicit_camera(view, bounds, width, height))
        except (ValueError, TypeError) as exc:
            raise ValueError(f"views[{k}]: {exc}") from None
    return cameras


def explicit_camera(view: dict, bounds, width: int, height: int) -> Camera:
    """The `Camera` of one normalised explicit view (see docs/batch.md#explicit-views):
    placed by "pose" (OpenGL camera-to-world), "R" and "t" (OpenCV world-to-camera) or "eye"
    with "target" (default: the bounds' centre) and "up"; its lens from "yfov" (degrees), "K"
    (OpenCV intrinsics for the line's width x height) or "xmag" and "ymag" (orthographic)."""
    centre, radius = bounds_sphere(bounds)
    if "pose" in view:
        pose = np.asarray(view["pose"], dtype=np.float64)
    elif "R" in view:
        from .camera import pose_from_cv

        pose = pose_from_cv(view["R"], view["t"])
    else:
        target = centre if view.get("target") is None else np.asarray(view["target"], np.float64)
        pose = Camera.look_at(view["eye"], target, view.get("up", (0.0, 1.0, 0.0))).pose
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
        raise ValueError("pose must be a finite 4x4 matrix")
    znear, zfar = view.get("znear"), view.get("zfar")
    if znear is None or zfar is None:
        near, far = clip_planes(float(np.linalg.norm(pose[:3, 3] - centre)), radius, znear)
        znear = near if znear is None else znear
        zfar = far if zfar is None else zfar
    if "K" in view:
        K = np.asarray(view["K"], dtype=np.float64)
        if K.shape != (3, 3) or not np.all(np.isfinite(K)):
            raise ValueError("K must be a finite 3x3 matrix")
        if K[0, 1] != 0 or K[1, 0] != 0 or tuple(K[2]) != (0.0, 0.0, 1.0):
            raise ValueError("K must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew)")
        return Camera.from_intrinsics(K[0, 0], K[1, 1], K[0, 2], K[1, 2], int(width), int(height),
                                      pose=pose, znear=znear, zfar=zfar)
    if "xmag" in view:
        return Camera.orthographic(view["xmag"], view["ymag"], pose=pose, znear=znear, zfar=zfar)
    return Camera(pose, math.radians(view.get("yfov", 45.0)), znear, zfar)


def camera_record(name: str, camera: Camera, width: int, height: int) -> dict:
    """One view's camera for the dataset files, JSON-ready: name, width, height, projection,
    pose ((4, 4) OpenGL camera-to-world), R ((3, 3)) and t ((3,)) of OpenCV's world-to-camera
    [R | t], znear, zfar (None: no far plane), and K ((3, 3) OpenCV intrinsics) for a
    perspective camera or xmag, ymag for an orthographic one. Floats are Python floats."""
    Rt = camera.world_to_camera_cv()
    record = {"name": name, "width": int(width), "height": int(height),
              "projection": camera.projection, "pose": camera.pose.tolist(),
              "R": Rt[:, :3].tolist(), "t": Rt[:, 3].tolist(),
              "znear": float(camera.znear), "zfar": None if camera.zfar is None else float(camera.zfar)}
    if camera.projection == "orthographic":
        record["xmag"], record["ymag"] = float(camera.xmag), float(camera.ymag)
    else:
        record["K"] = camera.K(width, height).tolist()
    return record
