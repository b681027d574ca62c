"""glTF materials as `Material`: factors, textures, samplers and material extensions.

The Blinn-Phong values come from the metallic-roughness factors through
`renderer.loading.materials.pbr_to_blinn_phong`.

Textures and samplers
    The texture's sampler (read from the JSON: trimesh drops samplers) gives the wrap modes, one
    per axis, passed on as the pair (wrap_s, wrap_t): REPEAT (10497, the default) -> "repeat",
    MIRRORED_REPEAT (33648) -> "mirror", CLAMP_TO_EDGE (33071) -> "clamp". Its filters give the
    texture's own `filter`, used when `render` is not given one: minFilter NEAREST (9728) ->
    "nearest", LINEAR (9729) -> "bilinear", any *_MIPMAP_* (9984-9987) -> "trilinear"; a
    non-mipmap minFilter with magFilter NEAREST (9728) -> "nearest"; no minFilter -> None (the
    renderer's default, trilinear). Invalid sampler values (not integers, unknown codes, a sampler
    that does not exist) take these defaults with a `SceneLoadWarning`. A missing image file is a
    warning and the flat base colour is used; an image that exists but cannot be used (corrupt,
    not an image, too large) is a `SceneLoadError` naming the image file (or the scene file and
    image index when embedded); an image in a format that is not read (image/ktx2 ...) is skipped
    with a warning.

Other slots and extensions
    normalTexture -> normal_texture (linear data, with its sampler) and its scale -> normal_scale.
    emissiveFactor (default 0) x KHR_materials_emissive_strength -> emission, emissiveTexture ->
    emission_texture (sRGB). KHR_materials_unlit -> unlit; doubleSided -> double_sided.
    Ignored: alpha (baseColorFactor[3], alphaMode), metallicRoughnessTexture, occlusion texture,
    texCoord sets other than 0, KHR_texture_transform.
"""
from __future__ import annotations

import os
from urllib.parse import unquote

import numpy as np

from .errors import SceneLoadError, one_line, warn
from .file_access import reference_path
from .gltf_buffers import embedded_image_problem, is_index
from .materials import pbr_to_blinn_phong
from .textures import TextureCache, texture_reason

_GL_WRAP = {10497: "repeat", 33648: "mirror", 33071: "clamp"}
_GL_MIN_FILTER = {9728: "nearest", 9729: "bilinear", 9984: "trilinear", 9985: "trilinear",
                  9986: "trilinear", 9987: "trilinear"}
_GL_MAG_FILTER = {9728: "nearest", 9729: "bilinear"}
_GL_NEAREST = 9728


def external(uri) -> bool:
    """Whether a glTF uri names a file (not a data URI)."""
    return isinstance(uri, str) and not uri.startswith("data:")


def _gl_code(sampler: dict, key: str, table: dict, where: str, warn_once) -> int | None:
    """sampler[key] if it is one of `table`'s GL codes; None (with a warning) otherwise."""
    if key not in sampler:
        return None
    value = sampler[key]
    if isinstance(value, bool) or not isinstance(value, int) or value not in table:
        warn_once(f"{where}: {key} {value!r} is not a valid GL code ({', '.join(map(str, table))}); "
                  "using the default")
        return None
    return value


def gltf_sampler(sampler: dict, where: str, warn_once) -> tuple:
    """((wrap_s, wrap_t), filter) of a glTF sampler, as the module docstring maps them."""
    ws = _gl_code(sampler, "wrapS", _GL_WRAP, where, warn_once)
    wt = _gl_code(sampler, "wrapT", _GL_WRAP, where, warn_once)
    wrap = (_GL_WRAP.get(ws, "repeat"), _GL_WRAP.get(wt, "repeat"))
    mag = _gl_code(sampler, "magFilter", _GL_MAG_FILTER, where, warn_once)
    minf = _gl_code(sampler, "minFilter", _GL_MIN_FILTER, where, warn_once)
    if minf is None:
        return wrap, None
    filt = _GL_MIN_FILTER[minf]
    if filt != "trilinear" and mag == _GL_NEAREST:
        filt = "nearest"
    return wrap, filt


def gltf_primitive_materials(header: dict) -> dict:
    """trimesh geometry name -> glTF material index, reproducing trimesh's naming of primitives."""
    from trimesh.util import unique_name

    names: dict = {}
    counts: dict = {}
    for m in header.get("meshes", []):
        if not isinstance(m, dict):
            continue
        for p in m.get("primitives", []):
            name = unique_name(m.get("name", "GLTF"), names, counts=counts)
            names[name] = p.get("material") if isinstance(p, dict) else None
    return names


class GltfMaterials:
    """The materials of one glTF file, built as its primitives ask for them."""

    def __init__(self, path: str, header: dict, data: bytes, is_glb: bool, folder: str,
                 missing_images: set, refused_images: dict, textures: TextureCache,
                 prim_material: dict):
        self.path, self.header, self.data, self.is_glb, self.folder = path, header, data, is_glb, folder
        self.missing_images = missing_images  # image indices whose file does not exist
        self.refused_images = refused_images  # image index -> why its file is not read
        self.textures = textures
        self.prim_material = prim_material
        self.json_materials = header.get("materials", [])
        self.json_textures = header.get("textures", [])
        self.images = header.get("images", [])
        self.samplers = header.get("samplers", [])
        self._warned: set = set()

    def warn_once(self, message):
        if message not in self._warned:
            self._warned.add(message)
            warn(message)

    def texture_info(self, mat_json, name, slot="baseColorTexture"):
        """(image index, (wrap_s, wrap_t), filter) of a material's baseColorTexture (or its
        normalTexture); image index None when it has none."""
        path, textures, images, samplers = self.path, self.json_textures, self.images, self.samplers
        default = (None, ("repeat", "repeat"), None)
        if slot == "baseColorTexture":
            pbr = mat_json.get("pbrMetallicRoughness")
            info = pbr.get("baseColorTexture") if isinstance(pbr, dict) else None
        else:
            info = mat_json.get(slot)
        if info is None:
            return default
        tex_index = info.get("index") if isinstance(info, dict) else None
        if not is_index(tex_index, textures) or not isinstance(textures[tex_index], dict):
            self.warn_once(f"{path}: material {name!r}: baseColorTexture refers to texture {tex_index!r}, "
                           "which does not exist; using the flat base colour")
            return default
        tex = textures[tex_index]
        image_index = tex.get("source")
        if image_index is not None and not is_index(image_index, images):
            self.warn_once(f"{path}: texture {tex_index}: image {image_index!r} does not exist; "
                           "using the flat base colour")
            return default
        if "sampler" not in tex:
            return image_index, ("repeat", "repeat"), None
        si = tex["sampler"]
        if not is_index(si, samplers) or not isinstance(samplers[si], dict):
            self.warn_once(f"{path}: texture {tex_index}: sampler {si!r} does not exist; "
                           "using the default sampler (repeat, trilinear)")
            return image_index, ("repeat", "repeat"), None
        return (image_index,) + gltf_sampler(samplers[si], f"{path}: sampler {si}", self.warn_once)

    def material(self, tmat, gname):
        from trimesh.visual.material import PBRMaterial

        path, folder, images = self.path, self.folder, self.images
        json_materials = self.json_materials
        if not isinstance(tmat, PBRMaterial):
            return None
        name = str(tmat.name or gname)
        index = self.prim_material.get(gname)
        mat_json = None
        if isinstance(index, int) and 0 <= index < len(json_materials) and isinstance(json_materials[index], dict):
            mat_json = json_materials[index]
            factor = (mat_json.get("pbrMetallicRoughness") or {}).get("baseColorFactor")
            if mat_json.get("name") is not None and mat_json.get("name") != tmat.name:
                mat_json = None  # our reproduction of trimesh's naming did not match
            elif factor is not None and tmat.baseColorFactor is not None:
                try:
                    rounded = np.round(np.clip(np.asarray(factor, dtype=np.float64), 0, 1) * 255)
                    if not np.array_equal(rounded[:3], np.asarray(tmat.baseColorFactor[:3], dtype=np.float64)):
                        mat_json = None
                except (ValueError, TypeError):
                    mat_json = None
        if mat_json is not None:
            pbr = mat_json.get("pbrMetallicRoughness") or {}
            base = pbr.get("baseColorFactor", (1.0, 1.0, 1.0, 1.0))
            metallic = pbr.get("metallicFactor", 1.0)
            roughness = pbr.get("roughnessFactor", 1.0)
            name = str(mat_json.get("name") or f"material {index}")
            image_index, wrap, filt = self.texture_info(mat_json, name)
        else:
            factor = tmat.baseColorFactor
            base = np.asarray(factor[:3], dtype=np.float64) / 255.0 if factor is not None else (1.0, 1.0, 1.0)
            metallic, roughness = tmat.metallicFactor, tmat.roughnessFactor
            image_index, wrap, filt = None, ("repeat", "repeat"), None
        tex = None
        img_json = images[image_index] if isinstance(image_index, int) else None
        uri = img_json.get("uri") if isinstance(img_json, dict) else None
        if image_index in self.missing_images:
            warn(f"{path}: material {name!r}: texture {uri!r} not found; using the flat base colour")
        elif image_index in self.refused_images:
            self.warn_once(f"{path}: texture {uri!r} not read: {self.refused_images[image_index]}; "
                           "using the flat base colour")
        elif external(uri):
            # our own reading of the file, whether trimesh could decode it or not
            file_path = os.path.join(folder, unquote(uri))
            try:
                tex = self.textures.from_path(file_path, wrap, filt)
            except (ValueError, OSError) as exc:
                raise SceneLoadError(f"{path}: material {name!r}: texture {file_path}: "
                                     f"{texture_reason(exc, file_path)}") from None
        elif tmat.baseColorTexture is not None:
            where = f"embedded image {image_index}" if image_index is not None else "base colour texture"
            try:
                tex = self.textures.from_image(tmat.baseColorTexture, wrap, filt)
            except (ValueError, OSError, AttributeError) as exc:
                raise SceneLoadError(f"{path}: material {name!r}: {where}: "
                                     f"{one_line(exc)}") from None
        elif image_index is not None:
            mime = img_json.get("mimeType") if isinstance(img_json, dict) else None
            if mime not in (None, "image/png", "image/jpeg"):
                warn(f"{path}: material {name!r}: image {image_index} is {mime!r}, which is not "
                     "supported; using the flat base colour")
            else:
                reason = embedded_image_problem(self.header, self.data, self.is_glb, folder, image_index)
                raise SceneLoadError(f"{path}: material {name!r}: embedded image {image_index} "
                                     f"cannot be used: {reason}")
        try:
            base = np.asarray(base, dtype=np.float64).reshape(-1)
            if base.size < 3:
                raise ValueError("baseColorFactor must hold 4 numbers")
            material = pbr_to_blinn_phong(base[:3], metallic, roughness, tex, name)
        except (ValueError, TypeError) as exc:
            raise SceneLoadError(f"{path}: material {name!r}: {one_line(exc)}") from None
        if mat_json is not None and isinstance(mat_json.get("normalTexture"), dict):
            self.normal_map(material, mat_json["normalTexture"], tmat)
        if mat_json is not None:
            self.emission(material, mat_json, tmat)
            extensions = mat_json.get("extensions")
            material.unlit = isinstance(extensions, dict) and "KHR_materials_unlit" in extensions
            material.double_sided = mat_json.get("doubleSided", False) is True
        return material

    def emission(self, material, mat_json, tmat):
        """glTF emissiveFactor (default 0) x KHR_materials_emissive_strength, and
        emissiveTexture (sRGB colour), onto `material`."""
        name = material.name
        factor = mat_json.get("emissiveFactor", (0.0, 0.0, 0.0))
        extensions = mat_json.get("extensions") if isinstance(mat_json.get("extensions"), dict) else {}
        strength = (extensions.get("KHR_materials_emissive_strength") or {})
        strength = strength.get("emissiveStrength", 1.0) if isinstance(strength, dict) else 1.0
        try:
            rgb = np.asarray(factor, dtype=np.float64).reshape(-1)
            if rgb.shape != (3,) or isinstance(strength, bool) or not np.isfinite(float(strength)) \
                    or float(strength) < 0 or not np.all(np.isfinite(rgb)) or (rgb < 0).any():
                raise ValueError
        except (ValueError, TypeError):
            raise SceneLoadError(f"{self.path}: material {name!r}: emissiveFactor must be 3 numbers >= 0 "
                                 f"and emissiveStrength a number >= 0, got {factor!r}, {strength!r}") from None
        material.emission = rgb * float(strength)
        info = mat_json.get("emissiveTexture")
        if isinstance(info, dict) and material.emission.any():
            material.emission_texture = self.map_texture(name, info, "emissiveTexture", "emissive texture",
                                                         "using the factor alone", tmat, "srgb")

    def normal_map(self, material, info, tmat):
        """glTF normalTexture (linear data) with its scale onto `material`."""
        name = material.name
        scale = info.get("scale", 1.0)
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not np.isfinite(scale):
            self.warn_once(f"{self.path}: material {name!r}: normalTexture scale {scale!r} is not a number; using 1")
            scale = 1.0
        tex = self.map_texture(name, info, "normalTexture", "normal map", "rendering without the normal map",
                               tmat, "linear")
        if tex is not None:
            material.normal_texture = tex
            material.normal_scale = float(scale)

    def map_texture(self, name, info, slot, what, fallback, tmat, colorspace):
        """The Texture of a material's texture slot other than the base colour (glTF `slot`,
        e.g. "normalTexture", its textureInfo `info`), or None with a warning ending in
        `fallback` where the image is missing, refused or cannot be decoded; an image that is
        there but unusable is a SceneLoadError naming `what`."""
        path, images = self.path, self.images
        image_index, wrap, filt = self.texture_info({slot: info}, name, slot)
        if image_index is None:
            return None
        img_json = images[image_index] if isinstance(images[image_index], dict) else {}
        uri = img_json.get("uri")
        if image_index in self.missing_images:
            warn(f"{path}: material {name!r}: {what} {uri!r} not found; {fallback}")
            return None
        if image_index in self.refused_images:
            self.warn_once(f"{path}: texture {uri!r} not read: {self.refused_images[image_index]}; "
                           f"{fallback}")
            return None
        try:
            if external(uri):
                return self.textures.from_path(reference_path(self.folder, uri), wrap, filt,
                                               colorspace=colorspace)
            image = getattr(tmat, slot, None)  # trimesh's decoded image of an embedded one
            if image is not None:
                return self.textures.from_image(image, wrap, filt, colorspace=colorspace)
            warn(f"{path}: material {name!r}: {what} image {image_index} could not be "
                 f"decoded; {fallback}")
            return None
        except (ValueError, OSError, AttributeError) as exc:
            raise SceneLoadError(f"{path}: material {name!r}: {what}: {one_line(exc)}") from None
