"""The `renderer info SCENE` report: what a loaded scene holds, in plain text."""
from __future__ import annotations

import math
import os

import numpy as np


def _num(x: float) -> str:
    return f"{float(x) + 0.0:.6g}"  # + 0.0 turns -0 into 0


def _vec(v) -> str:
    return "(" + ", ".join(_num(x) for x in np.asarray(v).reshape(-1)) + ")"


def _rgb(v) -> str:
    v = np.asarray(v, dtype=np.float64).reshape(-1)
    if v.size == 3 and v[0] == v[1] == v[2]:
        return _num(v[0])
    return _vec(v)


def _texture_label(tex) -> str:
    src = os.path.basename(tex.path) if getattr(tex, "path", None) else "embedded image"
    wrap = tex.wrap if isinstance(tex.wrap, str) else "/".join(tex.wrap)  # one mode, or s/t
    label = f"{src} {tex.width}x{tex.height} {tex.colorspace} wrap={wrap}"
    if getattr(tex, "filter", None) is not None:  # the texture's own (a glTF sampler's)
        label += f" filter={tex.filter}"
    return label


def describe(scene, path=None) -> str:
    """A multi-line report of `scene` (loaded from `path`): meshes (name, vertex and triangle counts,
    normals, UVs, material), totals, materials, textures, cameras, lights and world bounds."""
    out = []
    if path is not None:
        out.append(f"scene: {os.fspath(path)}")

    materials = []  # unique, first-use order
    for mesh, _ in scene.meshes:
        if all(mesh.material is not m for m in materials):
            materials.append(mesh.material)
    textures = []
    for mat in materials:
        tex = mat.diffuse_texture
        if tex is not None and all(tex is not t for t in textures):
            textures.append(tex)

    out.append(f"meshes: {len(scene.meshes)}")
    for i, (mesh, pose) in enumerate(scene.meshes):
        extras = [
            "normals from file" if mesh.normals is not None else "normals computed",
            "uvs" if mesh.uvs is not None else "no uvs",
        ]
        if not np.allclose(pose, np.eye(4)):
            extras.append("node transform")
        out.append(f"  [{i}] {mesh.name or '(unnamed)'}: {len(mesh.vertices)} vertices, "
                   f"{len(mesh.faces)} triangles, material {mesh.material.name or '(unnamed)'!r}, "
                   + ", ".join(extras))
    out.append(f"total: {scene.vertex_count} vertices, {scene.triangle_count} triangles")

    out.append(f"materials: {len(materials)}")
    for mat in materials:
        line = (f"  {mat.name or '(unnamed)'!r}: ka {_rgb(mat.ambient)}, kd {_rgb(mat.diffuse)}, "
                f"ks {_rgb(mat.specular)}, shininess {_num(mat.shininess)}")
        if mat.diffuse_texture is not None:
            tex = mat.diffuse_texture
            line += f", diffuse texture {tex.width}x{tex.height}"
        if mat.alpha_mode == "mask":
            line += f", alpha mask (cutoff {_num(mat.alpha_cutoff)})"
        elif mat.alpha_mode == "blend":
            line += f", alpha blend ({_num(mat.alpha)})"
        out.append(line)

    out.append(f"textures: {len(textures)}")
    for tex in textures:
        out.append(f"  {_texture_label(tex)}")

    if scene.cameras:
        out.append(f"cameras: {len(scene.cameras)}")
        for i, cam in enumerate(scene.cameras):
            far = "inf" if cam.zfar is None else _num(cam.zfar)
            view = -cam.pose[:3, 2]
            out.append(f"  [{i}] {cam.name or '(unnamed)'}: eye {_vec(np.round(cam.position, 6))}, "
                       f"looking along {_vec(np.round(view, 6))}, "
                       + (f"orthographic xmag {_num(cam.xmag)} ymag {_num(cam.ymag)}, "
                          if cam.projection == "orthographic" else
                          f"yfov {math.degrees(cam.yfov):.4g} deg, ")
                       + f"znear {_num(cam.znear)}, zfar {far}")
    else:
        out.append("cameras: none (render frames the scene from +Z)")

    if scene.lights:
        out.append(f"lights: {len(scene.lights)}")
        for light in scene.lights:
            if hasattr(light, "position"):
                out.append(f"  point at {_vec(light.position)}, intensity {_rgb(light.intensity)}")
            else:
                out.append(f"  directional along {_vec(light.direction)}, intensity {_rgb(light.intensity)}")
    else:
        out.append("lights: none (render adds a headlight)")
    if np.any(scene.ambient):
        out.append(f"ambient: {_rgb(scene.ambient)}")

    b = scene.bounds()
    out.append(f"bounds: min {_vec(b[0])} max {_vec(b[1])}")
    out.append(f"  size {_vec(b[1] - b[0])}, centre {_vec((b[0] + b[1]) / 2)}")
    return "\n".join(out)
