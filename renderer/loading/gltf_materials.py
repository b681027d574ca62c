"""glTF materials as `Material`, read from the file's JSON: factors, textures, samplers, images and
material extensions. trimesh decodes the geometry only (it is given blank materials and no images:
`renderer.loading.gltf_prepare.for_trimesh`), so each primitive's material is the JSON's
``materials[primitive["material"]]``, with its exact floats, and every image is read once, by us.

The Blinn-Phong values come from the metallic-roughness factors through
`renderer.loading.materials.pbr_to_blinn_phong`: baseColorFactor (its RGB; baseColorTexture, sRGB,
multiplies it), metallicFactor, roughnessFactor. A material without a name is named
"material <index>".

Textures and samplers
    A texture's image is its ``source``, or, without one, the ``source`` of its EXT_texture_webp
    extension. The texture's sampler gives the wrap modes, one per axis, passed on as the pair
    (wrap_s, wrap_t): REPEAT (10497, the default) -> "repeat", MIRRORED_REPEAT (33648) ->
    "mirror", CLAMP_TO_EDGE (33071) -> "clamp". Its filters give the texture's own `filter`,
    used when `render` is not given one: minFilter NEAREST (9728) -> "nearest", LINEAR (9729) ->
    "bilinear", any *_MIPMAP_* (9984-9987) -> "trilinear"; a non-mipmap minFilter with magFilter
    NEAREST (9728) -> "nearest"; no minFilter -> None (the renderer's default, trilinear).
    Invalid sampler values (not integers, unknown codes, a sampler that does not exist) take these
    defaults with a `SceneLoadWarning`.

Images
    An image is a file (its uri, read under `renderer.loading.file_access`'s rules: inside the
    scene's folder unless allowed, a regular file of at most 1 GiB), or embedded: a bufferView,
    else a data URI. A missing or refused image file is a warning and the flat base colour is
    used; an image that exists but cannot be used (corrupt, not an image, too large) is a
    `SceneLoadError` naming the image file (or the scene file and image index when embedded); an
    embedded image in a format that is not read (image/ktx2, or any mimeType other than PNG and
    JPEG that PIL cannot decode) is skipped with a warning. Normal and emissive maps that cannot be
    decoded are dropped with a warning.

Other slots and extensions
    normalTexture -> normal_texture (linear data, with its sampler) and its scale -> normal_scale.
    emissiveFactor (default 0) x KHR_materials_emissive_strength -> emission, emissiveTexture ->
    emission_texture (sRGB). KHR_materials_unlit -> unlit; doubleSided -> double_sided.
    occlusionTexture -> occlusion_texture (linear data; its first channel) and its strength ->
    occlusion_strength. Every slot's texCoord set and KHR_texture_transform: gltf_uv_sets.
    alphaMode (OPAQUE, MASK, BLEND; any case) -> alpha_mode, alphaCutoff (default 0.5) ->
    alpha_cutoff, baseColorFactor[3] -> alpha; the base colour texture's alpha channel is the
    alpha map (renderer.scene.Material).
    Ignored: metallicRoughnessTexture, KHR_materials_pbrSpecularGlossiness.
"""
from __future__ import annotations

import io
import os
from urllib.parse import unquote

import numpy as np

from ..scene import Material
from .errors import SceneLoadError, one_line, warn
from .file_access import reference_path
from .gltf_buffers import GltfBuffers, data_uri_bytes, is_index
from .gltf_uv_sets import material_coordinates
from .materials import pbr_to_blinn_phong
from .textures import TextureCache, texture_reason

_GL_WRAP = {10497: "repeat", 33648: "mirror", 33071: "clamp"}
_GL_MIN_FILTER = {9728: "nearest", 9729: "bilinear", 9984: "trilinear", 9985: "trilinear",
                  9986: "trilinear", 9987: "trilinear"}
_GL_MAG_FILTER = {9728: "nearest", 9729: "bilinear"}
_GL_NEAREST = 9728
_ALPHA_MODES = ("OPAQUE", "MASK", "BLEND")
_DEFAULT_SAMPLING = (("repeat", "repeat"), None)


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


def _texture_source(tex: dict):
    """The image index of a glTF texture: its ``source``, else its EXT_texture_webp ``source``
    (the extension's own image, which a file may give without a PNG or JPEG fallback)."""
    if tex.get("source") is not None:
        return tex["source"]
    extensions = tex.get("extensions")
    webp = extensions.get("EXT_texture_webp") if isinstance(extensions, dict) else None
    return webp.get("source") if isinstance(webp, dict) else None


class GltfMaterials:
    """The materials of one glTF file, each built once, when a primitive first asks for it.

    `missing_images` are the image indices whose file does not exist and `refused_images` maps
    image indices to why their file may not be read (`renderer.loading.file_access`); both were
    found before trimesh read the file. `buffers` give the bytes of embedded images."""

    def __init__(self, path: str, header: dict, buffers: GltfBuffers, folder: str,
                 missing_images: set, refused_images: dict, textures: TextureCache):
        self.path, self.header, self.buffers, self.folder = path, header, buffers, folder
        self.missing_images = missing_images
        self.refused_images = refused_images
        self.textures = textures
        self.json_materials = header.get("materials", [])
        self.json_textures = header.get("textures", [])
        self.images = header.get("images", [])
        self.samplers = header.get("samplers", [])
        self._materials: dict = {}  # material index -> Material
        self.coordinates: dict = {}  # id(Material) -> (TEXCOORD set, UV map) its textures read, or None
        self._decoded: dict = {}  # image index -> (PIL image or None, why it is None)
        self._warned: set = set()

    def warn_once(self, message):
        if message not in self._warned:
            self._warned.add(message)
            warn(message)

    def material(self, index: int) -> Material:
        """The Material of ``materials[index]`` (an index `check_structure` has checked), shared
        by every primitive that uses it."""
        if index not in self._materials:
            self._materials[index] = self._build(index)
        return self._materials[index]

    # textures and images ----------------------------------------------------------------------

    def texture_info(self, info, name: str, slot: str):
        """(image index, (wrap_s, wrap_t), filter) of the textureInfo `info` of a material's
        `slot` ("baseColorTexture", "normalTexture" ...); image index None when there is no
        usable image (with a warning when the file refers to one that does not exist)."""
        path, textures, images, samplers = self.path, self.json_textures, self.images, self.samplers
        if info is None:
            return (None,) + _DEFAULT_SAMPLING
        tex_index = info.get("index") if isinstance(info, dict) else None
        if not is_index(tex_index, textures) or not isinstance(textures[tex_index], dict):
            self.warn_once(f"{path}: material {name!r}: {slot} refers to texture {tex_index!r}, "
                           "which does not exist; using the flat base colour")
            return (None,) + _DEFAULT_SAMPLING
        tex = textures[tex_index]
        image_index = _texture_source(tex)
        if image_index is not None and not is_index(image_index, images):
            self.warn_once(f"{path}: texture {tex_index}: image {image_index!r} does not exist; "
                           "using the flat base colour")
            return (None,) + _DEFAULT_SAMPLING
        if "sampler" not in tex:
            return (image_index,) + _DEFAULT_SAMPLING
        si = tex["sampler"]
        if not is_index(si, samplers) or not isinstance(samplers[si], dict):
            self.warn_once(f"{path}: texture {tex_index}: sampler {si!r} does not exist; "
                           "using the default sampler (repeat, trilinear)")
            return (image_index,) + _DEFAULT_SAMPLING
        return (image_index,) + gltf_sampler(samplers[si], f"{path}: sampler {si}", self.warn_once)

    def embedded_image(self, index: int):
        """(PIL image, None) of the embedded image `index` (its bufferView, else its data URI),
        opened once and shared by every texture made from it; (None, why in a few words) when it
        cannot be opened. image/ktx2 is not opened (PIL does not read it)."""
        if index not in self._decoded:
            self._decoded[index] = self._open_embedded(self.images[index])
        return self._decoded[index]

    def _open_embedded(self, img: dict):
        if img.get("mimeType", "") == "image/ktx2":
            return None, "image/ktx2 is not read"
        try:
            if "bufferView" in img:
                view = self.header["bufferViews"][img["bufferView"]]
                try:
                    raw = self.buffers.buffer(view.get("buffer", 0))
                except ValueError:  # a buffer without data (no uri, no GLB BIN chunk)
                    return None, "its buffer data cannot be found"
                start = int(view.get("byteOffset", 0))
                blob = raw[start:start + int(view["byteLength"])]
            elif isinstance(img.get("uri"), str):  # a data URI: files were read before
                blob = data_uri_bytes(img["uri"])
            else:
                return None, "it has neither a bufferView nor a uri"
        except Exception as exc:  # malformed references or data: say so, in one line
            return None, f"its data cannot be located ({one_line(exc)})"
        if not blob:
            return None, "empty image data (0 bytes)"
        import PIL.Image

        try:
            # opened, not decoded: the Texture decodes it once, after its size is checked
            return PIL.Image.open(io.BytesIO(blob)), None
        except PIL.Image.UnidentifiedImageError:
            return None, "not a readable image (unknown or unsupported format)"
        except Exception as exc:
            return None, one_line(exc)

    def base_texture(self, name: str, image_index, wrap, filt):
        """The baseColorTexture of material `name` from image `image_index`, or None (with a
        warning) where the flat base colour is used."""
        path, images = self.path, self.images
        if image_index is None:
            return None
        img_json = images[image_index]
        uri = img_json.get("uri")
        if image_index in self.missing_images:
            warn(f"{path}: material {name!r}: texture {uri!r} not found; using the flat base colour")
            return None
        if image_index in self.refused_images:
            self.warn_once(f"{path}: texture {uri!r} not read: {self.refused_images[image_index]}; "
                           "using the flat base colour")
            return None
        if external(uri):
            file_path = os.path.join(self.folder, unquote(uri))
            try:
                return self.textures.from_path(file_path, wrap, filt)
            except (ValueError, OSError) as exc:
                raise SceneLoadError(f"{path}: material {name!r}: texture {file_path}: "
                                     f"{texture_reason(exc, file_path)}") from None
        image, problem = self.embedded_image(image_index)
        if image is not None:
            try:
                return self.textures.from_image(image, wrap, filt)
            except (ValueError, OSError, AttributeError) as exc:
                raise SceneLoadError(f"{path}: material {name!r}: embedded image {image_index}: "
                                     f"{one_line(exc)}") from None
        mime = img_json.get("mimeType")
        if mime not in (None, "image/png", "image/jpeg"):
            warn(f"{path}: material {name!r}: image {image_index} is {mime!r}, which is not "
                 "supported; using the flat base colour")
            return None
        raise SceneLoadError(f"{path}: material {name!r}: embedded image {image_index} "
                             f"cannot be used: {problem}")

    def map_texture(self, name, info, slot, what, fallback, colorspace):
        """The Texture of a material's texture slot other than the base colour (glTF `slot`,
        e.g. "normalTexture", its textureInfo `info`), or None with a warning ending in
        `fallback` where the image is missing, refused or cannot be decoded; an image that is
        there but unusable is a SceneLoadError naming `what`."""
        path, images = self.path, self.images
        image_index, wrap, filt = self.texture_info(info, name, slot)
        if image_index is None:
            return None
        uri = images[image_index].get("uri")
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
            image, _ = self.embedded_image(image_index)
            if image is not None:
                return self.textures.from_image(image, wrap, filt, colorspace=colorspace)
            warn(f"{path}: material {name!r}: {what} image {image_index} could not be "
                 f"decoded; {fallback}")
            return None
        except (ValueError, OSError, AttributeError) as exc:
            raise SceneLoadError(f"{path}: material {name!r}: {what}: {one_line(exc)}") from None

    # materials --------------------------------------------------------------------------------

    def _build(self, index: int) -> Material:
        path = self.path
        mat_json = self.json_materials[index]  # an object (check_structure)
        name = str(mat_json.get("name") or f"material {index}")
        pbr = mat_json.get("pbrMetallicRoughness") or {}  # an object, or falsy (check_structure)
        image_index, wrap, filt = self.texture_info(pbr.get("baseColorTexture"), name, "baseColorTexture")
        tex = self.base_texture(name, image_index, wrap, filt)
        try:
            base = np.asarray(pbr.get("baseColorFactor", (1.0, 1.0, 1.0, 1.0)), dtype=np.float64).reshape(-1)
            if base.size < 3:
                raise ValueError("baseColorFactor must hold 4 numbers")
            material = pbr_to_blinn_phong(base[:3], pbr.get("metallicFactor", 1.0),
                                          pbr.get("roughnessFactor", 1.0), tex, name)
        except (ValueError, TypeError) as exc:
            raise SceneLoadError(f"{path}: material {name!r}: {one_line(exc)}") from None
        self._alpha(material, mat_json, base, name)
        if isinstance(mat_json.get("normalTexture"), dict):
            self.normal_map(material, mat_json["normalTexture"])
        self.emission(material, mat_json)
        if isinstance(mat_json.get("occlusionTexture"), dict):
            self.occlusion(material, mat_json["occlusionTexture"])
        self.coordinates[id(material)] = material_coordinates(path, name, mat_json, material)
        extensions = mat_json.get("extensions")
        material.unlit = isinstance(extensions, dict) and "KHR_materials_unlit" in extensions
        material.double_sided = mat_json.get("doubleSided", False) is True
        return material

    def _alpha(self, material, mat_json: dict, base: np.ndarray, name: str) -> None:
        """alphaMode, alphaCutoff and baseColorFactor's alpha onto `material`. Values glTF does
        not define are refused (the mode's spelling: any case, spaces around, as trimesh read
        it)."""
        mode, cutoff = mat_json.get("alphaMode"), mat_json.get("alphaCutoff", 0.5)
        if mode is not None and not (isinstance(mode, str) and mode.upper().strip() in _ALPHA_MODES):
            raise SceneLoadError(f"{self.path}: material {name!r}: alphaMode must be "
                                 f"{', '.join(_ALPHA_MODES)}, got {mode!r}")
        try:
            cutoff = float(cutoff)
            if isinstance(mat_json.get("alphaCutoff"), bool) or not (cutoff >= 0.0) or cutoff == np.inf:
                raise ValueError
        except (TypeError, ValueError):
            raise SceneLoadError(f"{self.path}: material {name!r}: alphaCutoff must be a "
                                 f"number >= 0, got {mat_json.get('alphaCutoff')!r}") from None
        alpha = float(base[3]) if base.size >= 4 else 1.0
        if not 0.0 <= alpha <= 1.0:
            raise SceneLoadError(f"{self.path}: material {name!r}: baseColorFactor's alpha must "
                                 f"lie in [0, 1], got {alpha!r}")
        material.alpha = alpha
        material.alpha_mode = (mode or "OPAQUE").upper().strip().lower()
        material.alpha_cutoff = cutoff

    def emission(self, material, mat_json):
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
                                                         "using the factor alone", "srgb")

    def occlusion(self, material, info):
        """glTF occlusionTexture (linear data, its first channel) with its strength onto
        `material`."""
        name = material.name
        strength = info.get("strength", 1.0)
        if isinstance(strength, bool) or not isinstance(strength, (int, float)) or not 0.0 <= strength <= 1.0:
            self.warn_once(f"{self.path}: material {name!r}: occlusionTexture strength {strength!r} is not "
                           "a number in [0, 1]; using 1")
            strength = 1.0
        tex = self.map_texture(name, info, "occlusionTexture", "occlusion map",
                               "rendering without ambient occlusion", "linear")
        if tex is not None:
            material.occlusion_texture = tex
            material.occlusion_strength = float(strength)

    def normal_map(self, material, info):
        """glTF normalTexture (linear data) with its scale onto `material`."""
        name = material.name
        scale = info.get("scale", 1.0)
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not np.isfinite(scale):
            self.warn_once(f"{self.path}: material {name!r}: normalTexture scale {scale!r} is not a number; using 1")
            scale = 1.0
        tex = self.map_texture(name, info, "normalTexture", "normal map", "rendering without the normal map",
                               "linear")
        if tex is not None:
            material.normal_texture = tex
            material.normal_scale = float(scale)
