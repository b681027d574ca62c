"""Material values every format shares: the default material, the glTF metallic-roughness ->
Blinn-Phong mapping, and trimesh's material objects (for `scene_from_trimesh` and the geometry
formats) as `Material`.

glTF PBR materials -> Blinn-Phong (a documented approximation, not a PBR renderer)
    base = baseColorFactor RGB (linear floats, default 1); m = metallicFactor (default 1);
    r = roughnessFactor (default 1)::

        diffuse   kd = base                  (the baseColorTexture, sRGB, multiplies kd)
        specular  ks = 0.04 (1 - m) + base m (F0 of the metallic workflow: 4 % for dielectrics)
        shininess p  = clamp(2 / alpha² - 2, 1, 1e4) with alpha = r²
                       (the Blinn-Phong exponent whose lobe matches a Beckmann lobe of roughness
                       alpha, Walter et al. 2007)
        ambient   ka = base                  (ambient light lights the base colour, as in three.js)

    kd is not darkened by metalness, so that a textured metal keeps its texture (the renderer
    has no reflections for a metal's colour to show in).

Meshes without a material get `DEFAULT_MATERIAL`, whose ka = kd (see `renderer.loading` on the
ambient intensity files do not carry).
"""
from __future__ import annotations

import math

import numpy as np

from ..scene import Material
from ..texture import Texture
from .errors import SceneLoadError, one_line
from .textures import TextureCache

#: Values for faces that have no material.
DEFAULT_MATERIAL = dict(ambient=(0.8, 0.8, 0.8), diffuse=(0.8, 0.8, 0.8), specular=(0.3, 0.3, 0.3),
                        shininess=32.0)


def default_material() -> Material:
    """A new `Material` with `DEFAULT_MATERIAL`'s values, named "default"."""
    return Material(name="default", **DEFAULT_MATERIAL)


def pbr_to_blinn_phong(base, metallic=None, roughness=None, texture: Texture | None = None,
                       name: str = "") -> Material:
    """The glTF metallic-roughness -> Blinn-Phong mapping of the module docstring."""
    base = np.asarray(base, dtype=np.float64).reshape(-1)[:3]
    m = 1.0 if metallic is None else float(metallic)
    r = 1.0 if roughness is None else float(roughness)
    if not (math.isfinite(m) and math.isfinite(r)):
        raise ValueError("metallicFactor and roughnessFactor must be finite")
    m = min(max(m, 0.0), 1.0)
    r = min(max(r, 0.0), 1.0)
    specular = 0.04 * (1.0 - m) + base * m
    alpha = r * r
    shininess = 1e4 if alpha == 0.0 else 2.0 / (alpha * alpha) - 2.0
    shininess = min(max(shininess, 1.0), 1e4)
    return Material(ambient=base, diffuse=base, specular=specular, shininess=shininess,
                    diffuse_texture=texture, name=name)


def simple_material_values(tmat) -> dict:
    """Exact Ka/Kd/Ks/Ns from a trimesh SimpleMaterial's kwargs (only the keys present)."""
    kw = getattr(tmat, "kwargs", None) or {}
    out = {}
    for key, name in (("ka", "ambient"), ("kd", "diffuse"), ("ks", "specular")):
        if key in kw and kw[key] is not None:
            value = np.asarray(kw[key], dtype=np.float64).reshape(-1)
            if value.size == 1:
                value = np.repeat(value, 3)
            elif value.size > 3:  # "Kd r g b" with extra values
                value = value[:3]
            out[name] = value
    if "ns" in kw and kw["ns"] is not None:
        out["shininess"] = float(np.asarray(kw["ns"], dtype=np.float64).reshape(-1)[0])
    return out


def trimesh_material(tmat, textures: TextureCache, label: str) -> Material | None:
    """A trimesh material object without file context (scene_from_trimesh, PLY textures): a
    PBRMaterial through `pbr_to_blinn_phong` (its 8-bit colours, its decoded image), a
    SimpleMaterial's exact values; None for any other kind. `label` names the source in errors."""
    from trimesh.visual.material import PBRMaterial, SimpleMaterial

    name = str(getattr(tmat, "name", None) or "material")
    try:
        if isinstance(tmat, PBRMaterial):
            factor = tmat.baseColorFactor
            base = (np.asarray(factor[:3], dtype=np.float64) / 255.0) if factor is not None else np.ones(3)
            tex = None
            if tmat.baseColorTexture is not None:
                tex = textures.from_image(tmat.baseColorTexture)
            return pbr_to_blinn_phong(base, tmat.metallicFactor, tmat.roughnessFactor, tex, name)
        if isinstance(tmat, SimpleMaterial):
            values = simple_material_values(tmat)
            tex = None
            if getattr(tmat, "image", None) is not None:
                tex = textures.from_image(tmat.image)
                values.setdefault("diffuse", (1.0, 1.0, 1.0))
            return Material(**{**DEFAULT_MATERIAL, **values}, diffuse_texture=tex, name=name)
    except ValueError as exc:
        raise SceneLoadError(f"{label}: material {name!r}: {one_line(exc)}") from None
    return None
