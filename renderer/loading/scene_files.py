"""`load_scene`: a scene file read once, handed to the reader of its format."""
from __future__ import annotations

import os

import numpy as np

from ..scene import Material, Scene
from .errors import SceneFileNotFoundError, SceneLoadError, one_line
from .geometry_files import TRIMESH_FORMATS, load_geometry_file
from .gltf import load_gltf
from .obj import load_obj

SUPPORTED_EXTENSIONS = (".obj", ".gltf", ".glb", ".ply", ".stl", ".off")


def load_scene(path, *, default_material: Material | None = None, lights: bool = True,
               allow_outside: bool = False) -> Scene:
    """Load an OBJ (with MTL), glTF or GLB file, or a PLY, STL or OFF file, into a `Scene`: meshes
    with their node transforms, materials, textures, and (glTF) cameras and KHR_lights_punctual
    lights.

    `default_material` replaces `DEFAULT_MATERIAL` for faces without a material; `lights=False`
    skips the file's lights. Files the scene references (textures, material libraries, buffers)
    are read only from the scene file's folder, only when they are regular files of at most
    `renderer.loading.file_access.MAX_REFERENCED_BYTES`; `allow_outside=True` lets them lie
    anywhere. Raises `SceneFileNotFoundError` or `SceneLoadError` (see `renderer.loading`);
    issues `SceneLoadWarning` for missing or refused textures and other skipped content.
    """
    try:
        path = os.fspath(path)
    except TypeError:
        raise TypeError(f"scene path must be a str or os.PathLike, got {type(path).__name__}") from None
    if os.path.isdir(path):
        raise SceneLoadError(f"{path}: is a folder, not a scene file")
    if not os.path.isfile(path):
        raise SceneFileNotFoundError(f"scene file not found: {path}")
    ext = os.path.splitext(path)[1].lower()
    if ext not in SUPPORTED_EXTENSIONS:
        raise SceneLoadError(f"{path}: unsupported file type {ext or '(no extension)'!r}; "
                             f"supported: {', '.join(SUPPORTED_EXTENSIONS)}")
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise SceneLoadError(f"{path}: cannot read: {exc.strerror or one_line(exc)}") from None
    if not data or data.isspace():  # (not data.strip(): no copy of a big file)
        raise SceneLoadError(f"{path}: file is empty")
    # Values out of range are checked and reported in words (renderer/scene_range.py), so numpy's
    # overflow warnings, with their source paths, would only come before the one-line error.
    with np.errstate(all="ignore"):
        if ext == ".obj":
            source = [data]
            del data  # load_obj takes the bytes out of `source`, so it can drop them when decoded
            scene = load_obj(path, source, default_material, allow_outside)
        elif ext in TRIMESH_FORMATS:
            scene = load_geometry_file(path, data, TRIMESH_FORMATS[ext], default_material)
        else:
            scene = load_gltf(path, data, default_material, lights, ext == ".glb", allow_outside)
    from ..scene_range import check_scene_range

    try:  # coordinates the renderer cannot draw (v 1e300 0 0, a 1e300 node scale)
        check_scene_range(scene, path)
    except ValueError as exc:
        raise SceneLoadError(str(exc)) from None
    return scene
