"""What a glTF file's nodes place besides meshes: cameras, and KHR_lights_punctual lights, read from
the file's JSON (trimesh exposes one camera only and no lights).

glTF cameras and lights
    All perspective and orthographic cameras are read, each placed by the world transform of
    every node that uses it, composed down the node hierarchy (matrix or TRS) of the file's
    default scene; ``scene.cameras`` is ordered by camera index, then by node order, so with one
    node per camera ``scene.cameras[i]`` is the file's camera i. yfov and znear are taken as they
    are, a missing zfar is an infinite far plane, aspectRatio is ignored (the render size
    decides). Orthographic cameras become `Camera.orthographic` with their xmag, ymag, znear and
    zfar (all required, as glTF says).
    KHR_lights_punctual lights: "point" -> PointLight at the node's origin, "directional" ->
    DirectionalLight along the node's -Z, "spot" -> SpotLight at the node's origin along its -Z
    with innerConeAngle (default 0) and outerConeAngle (default pi / 4); intensity = color *
    intensity taken one to one (docs/conventions.md, "Lights from glTF": candela for point and
    spot lights, so I / r² is the irradiance in lux, and lux for directional lights), range
    ignored.
"""
from __future__ import annotations

import math

import numpy as np

from ..camera import Camera
from ..scene import DirectionalLight, PointLight, SpotLight
from .errors import SceneLoadError, one_line, warn


def world_transforms(path: str, header: dict) -> list[tuple[int, np.ndarray]]:
    """(node index, world matrix) for every node of the default scene, depth first in file order
    (walked iteratively by `renderer.loading.gltf_prepare.node_transforms`)."""
    from .gltf_prepare import node_transforms

    try:
        return node_transforms(header)
    except ValueError as exc:
        raise SceneLoadError(f"{path}: {exc}") from None


def cameras_and_lights(path: str, header: dict, want_lights: bool, transforms=None):
    """(cameras, lights) of the default scene's nodes, as the module docstring says; the lights
    are an empty list when not `want_lights`. `transforms` are `world_transforms`' (computed
    when None)."""
    cameras = header.get("cameras", [])
    ext = header.get("extensions", {}) if isinstance(header.get("extensions"), dict) else {}
    light_defs = (ext.get("KHR_lights_punctual") or {}).get("lights", []) if want_lights else []
    placed_cameras = []
    lights = []
    if transforms is None:
        transforms = world_transforms(path, header)
    for order, (i, world) in enumerate(transforms):
        node = header["nodes"][i]
        if "camera" in node:
            ci = node["camera"]
            if not isinstance(ci, int) or not 0 <= ci < len(cameras) or not isinstance(cameras[ci], dict):
                raise SceneLoadError(f"{path}: node {i}: camera {ci!r} does not exist")
            cam = cameras[ci]
            name = str(cam.get("name") or node.get("name") or f"camera {ci}")
            kind = cam.get("type")
            if kind not in ("perspective", "orthographic"):
                warn(f"{path}: camera {ci} ({name}) is {kind!r}; only perspective and "
                     "orthographic cameras are supported, skipped")
            else:
                p = cam.get(kind)
                try:
                    if not isinstance(p, dict):
                        raise ValueError(f"no {kind!r} object")
                    zfar = p.get("zfar")
                    if kind == "orthographic":
                        camera = Camera.orthographic(float(p["xmag"]), float(p["ymag"]), world,
                                                     znear=float(p["znear"]), zfar=float(p["zfar"]),
                                                     name=name)
                    else:
                        camera = Camera(world, yfov=float(p["yfov"]), znear=float(p["znear"]),
                                        zfar=None if zfar is None else float(zfar), name=name)
                except KeyError as exc:
                    raise SceneLoadError(f"{path}: camera {ci}: missing {exc.args[0]!r}") from None
                except (ValueError, TypeError) as exc:
                    raise SceneLoadError(f"{path}: camera {ci}: {one_line(exc)}") from None
                placed_cameras.append((ci, order, camera))
        node_ext = node.get("extensions", {})
        if want_lights and isinstance(node_ext, dict) and "KHR_lights_punctual" in node_ext:
            li = node_ext["KHR_lights_punctual"]
            li = li.get("light") if isinstance(li, dict) else li
            if not isinstance(li, int) or not 0 <= li < len(light_defs):
                raise SceneLoadError(f"{path}: node {i}: light {li!r} does not exist")
            light = light_defs[li]
            try:
                color = np.asarray(light.get("color", (1.0, 1.0, 1.0)), dtype=np.float64)
                intensity = color * float(light.get("intensity", 1.0))
                kind = light.get("type")
                if kind == "directional":
                    direction = world[:3, :3] @ np.array([0.0, 0.0, -1.0])
                    lights.append(DirectionalLight(direction, intensity))
                elif kind == "point":
                    lights.append(PointLight(world[:3, 3], intensity))
                elif kind == "spot":
                    spot = light.get("spot", {})
                    if not isinstance(spot, dict):
                        raise ValueError("'spot' must be an object")
                    direction = world[:3, :3] @ np.array([0.0, 0.0, -1.0])
                    lights.append(SpotLight(world[:3, 3], direction, intensity,
                                            float(spot.get("innerConeAngle", 0.0)),
                                            float(spot.get("outerConeAngle", math.pi / 4.0))))
                else:
                    warn(f"{path}: light {li} has unknown type {kind!r}, skipped")
            except (ValueError, TypeError, AttributeError) as exc:
                raise SceneLoadError(f"{path}: light {li}: {one_line(exc)}") from None
    placed_cameras.sort(key=lambda t: (t[0], t[1]))
    return [c for _, _, c in placed_cameras], lights
