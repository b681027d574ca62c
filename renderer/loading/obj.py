"""Wavefront OBJ scenes: the statements read by `renderer.loading.obj_reader`, the materials of
their MTL libraries (`renderer.loading.mtl`), one `Mesh` per material.

An OBJ file gives one Mesh per ``usemtl`` material, in the order the materials are first used,
triangles in the file's order within a material, and a vertex for each distinct (v, vt, vn)
corner; UVs and normals are kept for a mesh when all its corners have them. A mesh is named after
the file when it is the only one, else after its material. ``v x y z r g b`` colours are display
(sRGB-encoded) values, as MeshLab and Blender write them, and are passed on in linear colour.

Faces without a material (no MTL, no ``usemtl``, or a name the MTL does not define) get
``DEFAULT_MATERIAL``'s values (or the caller's default material), with a warning when a library
or a material is missing.
"""
from __future__ import annotations

import math
import os

import numpy as np

from ..colorspace import srgb_to_linear
from ..scene import Material, Mesh, Scene
from .errors import SceneLoadError, one_line, warn
from .materials import DEFAULT_MATERIAL, default_material
from .mtl import COLOUR_MAPS, decode_text, mtl_texture, read_material_libraries
from .obj_reader import ObjError, parse_obj
from .textures import TextureCache


def load_obj(path: str, source: list, default: Material | None,
             allow_outside: bool = False) -> Scene:
    """The scene of the OBJ file at `path`, whose bytes are the one item of `source`. The item
    is taken out, so that no copy of a big file's text outlives its use. `default` replaces
    `DEFAULT_MATERIAL` for faces without a material."""
    data = source.pop()
    if b"\x00" in data:
        raise SceneLoadError(f"{path}: binary data, not a text OBJ file")
    text = decode_text(data)
    del data
    text = text.replace("\r\n", "\n").replace("\r", "\n").replace("\\\n", "").replace("\t", " ")
    lines = text.split("\n")
    del text
    for i, line in enumerate(lines):  # in place: a line with nothing to strip stays the same object
        lines[i] = line.strip()
    try:
        obj = parse_obj(lines, warn=lambda message: warn(f"{path}: {message}"))
    except ObjError as exc:
        raise SceneLoadError(f"{path}: {exc}") from None
    del lines
    if obj.triangle_count == 0:
        if obj.skipped_lines:
            raise SceneLoadError(f"{path}: no triangles found (points or lines only)")
        raise SceneLoadError(f"{path}: no triangles found (no 'f' faces)")

    folder = os.path.dirname(os.path.abspath(path))
    mtl_defs, libraries, libraries_read = read_material_libraries(path, folder, obj.mtllibs,
                                                                  allow_outside)
    used = [g.material for g in obj.groups if g.material is not None]
    undefined = [name for name in used if name not in mtl_defs]
    if undefined and libraries_read:
        warn(f"{path}: material(s) {', '.join(map(repr, undefined))} not defined in "
             f"{', '.join(libraries)}; the default material is used")
    elif undefined and not obj.mtllibs:
        warn(f"{path}: 'usemtl' without a material library ('mtllib'); the default material is used")

    textures = TextureCache()
    materials: dict = {}

    def obj_material(name):
        d = mtl_defs.get(name) if name is not None else None
        if d is None:
            if default is not None:
                return default
            if None not in materials:
                materials[None] = default_material()
            return materials[None]
        if name in materials:
            return materials[name]
        values = dict(d.values)
        tex = mtl_texture(textures, d, d.map_kd, folder, allow_outside=allow_outside) if d.map_kd else None
        if d.map_kd:
            values.setdefault("diffuse", (1.0, 1.0, 1.0))
        if "emission" in d.maps:  # as Kd under map_Kd: the map alone means Ke = 1
            values.setdefault("emission", (1.0, 1.0, 1.0))
        for kind, ref in d.maps.items():
            space = "srgb" if kind in COLOUR_MAPS else "linear"
            values[f"{kind}_texture"] = mtl_texture(textures, d, ref, folder, kind, space,
                                                    allow_outside=allow_outside)
        if d.dissolve is not None and d.dissolve < 1.0:
            values["alpha"] = d.dissolve
            values["alpha_mode"] = "blend"
        if values.get("alpha_texture") is not None:
            values["alpha_mode"] = "blend"
        try:
            mat = Material(**{**DEFAULT_MATERIAL, **values}, diffuse_texture=tex, name=name)
        except ValueError as exc:
            raise SceneLoadError(f"{d.mtl_path}: material {name!r}: {one_line(exc)}") from None
        materials[name] = mat
        return mat

    scene = Scene()
    for group in obj.groups:
        material = obj_material(group.material)
        mesh = obj_mesh(path, obj, group, material)
        scene.add(mesh)
    return scene


def obj_mesh(path: str, obj, group, material: Material) -> Mesh:
    """The Mesh of one material group: a vertex per distinct (position, texcoord, normal)
    corner, in the order of the file's indices. UVs (normals) are kept when every corner of
    the group has one."""
    tri = group.triangles
    used = np.unique(tri)
    corners = group.corners[used]
    has_uv = bool(len(obj.texcoords)) and bool((corners[:, 1] >= 0).all())
    has_n = bool(len(obj.normals)) and bool((corners[:, 2] >= 0).all())
    slots = [0] + ([1] if has_uv else []) + ([2] if has_n else [])
    sizes = [len(obj.positions), len(obj.texcoords), len(obj.normals)]
    if math.prod(sizes[k] for k in slots) < 2 ** 62:  # one int64 key per corner: the fast way
        key = corners[:, 0].copy()
        for slot in slots[1:]:
            key = key * sizes[slot] + corners[:, slot]
        _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    else:  # the key would overflow: rows of indices
        _, first, inverse = np.unique(corners[:, slots], axis=0, return_index=True,
                                      return_inverse=True)
    remap = np.empty(len(group.corners), dtype=np.int64)
    remap[used] = inverse.reshape(-1)
    vert = corners[first]
    # one mesh: named after the file, as trimesh and Blender's importer do; several: after their materials
    name = os.path.basename(path) if len(obj.groups) == 1 else (group.material or "default")
    # `v x y z r g b` colours are display (sRGB-encoded) values, as MeshLab and Blender write them
    colors = srgb_to_linear(np.clip(obj.colors[vert[:, 0]], 0.0, 1.0)) if obj.colors is not None else None
    try:
        return Mesh(obj.positions[vert[:, 0]], remap[tri],
                    normals=obj.normals[vert[:, 2]] if has_n else None,
                    uvs=obj.texcoords[vert[:, 1]] if has_uv else None,
                    material=material, name=name, colors=colors)
    except ValueError as exc:
        raise SceneLoadError(f"{path}: mesh {name!r}: {one_line(exc)}") from None
