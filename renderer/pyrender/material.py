"""pyrender's materials (glTF's metallic-roughness and specular-glossiness), with its names,
defaults and checks; `renderer.pyrender.convert.renderer_material` makes the renderer material
a primitive is drawn with.

The PBR -> Blinn-Phong mapping is the glTF loader's (`renderer.loading.pbr_to_blinn_phong`,
docs/conventions.md#blinn-phong-shading): kd = ka = base colour, ks = 0.04 (1 - m) + base m,
p from the roughness. Base-colour textures are read as linear codes (code / 255), because
pyrender 0.1.45's shader does not sRGB-decode them (its SRGB_CORRECTION define is never set),
so a textured surface keeps the brightness it has in pyrender (docs/pyrender.md).
"""
from __future__ import annotations

import numpy as np

from .texture import Texture
from .utils import format_color_vector, format_texture_source

ALPHA_MODES = ("OPAQUE", "MASK", "BLEND")


def _unit(name: str, value, default: float) -> float:
    value = default if value is None else float(value)
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{name} must be in range [0,1]")
    return value


def _bool(name: str, value) -> bool:
    if not isinstance(value, bool):
        raise TypeError(f"{name} must be a boolean value")
    return value


class Material:
    """The parts every pyrender material has: normal, occlusion and emissive textures,
    emissiveFactor (3,), alphaMode ("OPAQUE", "MASK", "BLEND"), alphaCutoff in [0, 1],
    doubleSided (drawn without back-face culling), smooth, wireframe (not drawn: a warning)."""

    def __init__(self, name=None, normalTexture=None, occlusionTexture=None, emissiveTexture=None,
                 emissiveFactor=None, alphaMode=None, alphaCutoff=None, doubleSided=False,
                 smooth=True, wireframe=False):
        self.name = name
        self.normalTexture = normalTexture
        self.occlusionTexture = occlusionTexture
        self.emissiveTexture = emissiveTexture
        self.emissiveFactor = emissiveFactor
        self.alphaMode = "OPAQUE" if alphaMode is None else alphaMode
        self.alphaCutoff = 0.5 if alphaCutoff is None else alphaCutoff
        self.doubleSided = doubleSided
        self.smooth = smooth
        self.wireframe = wireframe

    @property
    def name(self):
        return self._name

    @name.setter
    def name(self, value):
        self._name = None if value is None else str(value)

    @staticmethod
    def _texture(value, channels: str):
        if value is None or isinstance(value, Texture):
            return value
        return Texture(source=format_texture_source(value, channels), source_channels=channels)

    normalTexture = property(lambda self: self._normalTexture,
                             lambda self, v: setattr(self, "_normalTexture", self._texture(v, "RGB")))
    occlusionTexture = property(lambda self: self._occlusionTexture,
                                lambda self, v: setattr(self, "_occlusionTexture", self._texture(v, "R")))
    emissiveTexture = property(lambda self: self._emissiveTexture,
                               lambda self, v: setattr(self, "_emissiveTexture", self._texture(v, "RGB")))

    @property
    def emissiveFactor(self) -> np.ndarray:
        return self._emissiveFactor

    @emissiveFactor.setter
    def emissiveFactor(self, value):
        self._emissiveFactor = format_color_vector(np.zeros(3) if value is None else value, 3)

    @property
    def alphaMode(self) -> str:
        return self._alphaMode

    @alphaMode.setter
    def alphaMode(self, value):
        if value not in ALPHA_MODES:
            raise ValueError(f"Invalid alpha mode {value}")
        self._alphaMode = value

    @property
    def alphaCutoff(self) -> float:
        return self._alphaCutoff

    @alphaCutoff.setter
    def alphaCutoff(self, value):
        if value < 0 or value > 1:
            raise ValueError("Alpha cutoff must be in range [0,1]")
        self._alphaCutoff = float(value)

    doubleSided = property(lambda self: self._doubleSided,
                           lambda self, v: setattr(self, "_doubleSided", _bool("doubleSided", v)))
    smooth = property(lambda self: self._smooth,
                      lambda self, v: setattr(self, "_smooth", _bool("smooth", v)))
    wireframe = property(lambda self: self._wireframe,
                         lambda self, v: setattr(self, "_wireframe", _bool("wireframe", v)))

    @property
    def is_transparent(self) -> bool:
        return self._compute_transparency()

    @property
    def textures(self) -> set:
        return {t for t in (self.normalTexture, self.occlusionTexture, self.emissiveTexture) if t is not None}

    def _compute_transparency(self) -> bool:
        return False

    def _transparent(self, alpha: float, texture) -> bool:
        # glTF: OPAQUE ignores alpha; BLEND is transparent below 1, MASK below its cutoff.
        if self.alphaMode == "OPAQUE":
            return False
        cutoff = 1.0 if self.alphaMode == "BLEND" else self.alphaCutoff
        return bool(alpha < cutoff or (texture is not None and texture.is_transparent(cutoff)))

    def base_color(self) -> tuple[np.ndarray, Texture | None]:
        """(RGBA (4,) float, colour texture or None): what multiplies the surface colour."""
        return np.ones(4, np.float32), None

    def metallic_roughness(self) -> tuple[float, float]:
        """(metallic, roughness) for the Blinn-Phong mapping."""
        return 1.0, 1.0


class MetallicRoughnessMaterial(Material):
    """glTF's metallic-roughness material: baseColorFactor (4,) (default ones), baseColorTexture,
    metallicFactor and roughnessFactor in [0, 1] (default 1), metallicRoughnessTexture (kept,
    not sampled: the Blinn-Phong mapping takes the factors)."""

    def __init__(self, name=None, normalTexture=None, occlusionTexture=None, emissiveTexture=None,
                 emissiveFactor=None, alphaMode=None, alphaCutoff=None, doubleSided=False,
                 smooth=True, wireframe=False, baseColorFactor=None, baseColorTexture=None,
                 metallicFactor=1.0, roughnessFactor=1.0, metallicRoughnessTexture=None):
        super().__init__(name=name, normalTexture=normalTexture, occlusionTexture=occlusionTexture,
                         emissiveTexture=emissiveTexture, emissiveFactor=emissiveFactor,
                         alphaMode=alphaMode, alphaCutoff=alphaCutoff, doubleSided=doubleSided,
                         smooth=smooth, wireframe=wireframe)
        self.baseColorFactor = baseColorFactor
        self.baseColorTexture = baseColorTexture
        self.metallicFactor = metallicFactor
        self.roughnessFactor = roughnessFactor
        self.metallicRoughnessTexture = metallicRoughnessTexture

    @property
    def baseColorFactor(self) -> np.ndarray:
        return self._baseColorFactor

    @baseColorFactor.setter
    def baseColorFactor(self, value):
        self._baseColorFactor = format_color_vector(np.ones(4) if value is None else value, 4)

    baseColorTexture = property(lambda self: self._baseColorTexture,
                                lambda self, v: setattr(self, "_baseColorTexture", self._texture(v, "RGBA")))
    metallicRoughnessTexture = property(
        lambda self: self._metallicRoughnessTexture,
        lambda self, v: setattr(self, "_metallicRoughnessTexture", self._texture(v, "GB")))
    metallicFactor = property(lambda self: self._metallicFactor,
                              lambda self, v: setattr(self, "_metallicFactor", _unit("Metallic factor", v, 1.0)))
    roughnessFactor = property(lambda self: self._roughnessFactor,
                               lambda self, v: setattr(self, "_roughnessFactor", _unit("Roughness factor", v, 1.0)))

    @property
    def textures(self) -> set:
        return super().textures | {t for t in (self.baseColorTexture, self.metallicRoughnessTexture)
                                   if t is not None}

    def _compute_transparency(self) -> bool:
        return self._transparent(self.baseColorFactor[3], self.baseColorTexture)

    def base_color(self):
        return self.baseColorFactor, self.baseColorTexture

    def metallic_roughness(self):
        return self.metallicFactor, self.roughnessFactor


class SpecularGlossinessMaterial(Material):
    """glTF's KHR_materials_pbrSpecularGlossiness: diffuseFactor (4,), diffuseTexture,
    specularFactor (3,), glossinessFactor in [0, 1], specularGlossinessTexture. Drawn as a
    metallic-roughness material with metallic 0 and roughness 1 - glossiness."""

    def __init__(self, name=None, normalTexture=None, occlusionTexture=None, emissiveTexture=None,
                 emissiveFactor=None, alphaMode=None, alphaCutoff=None, doubleSided=False,
                 smooth=True, wireframe=False, diffuseFactor=None, diffuseTexture=None,
                 specularFactor=None, glossinessFactor=1.0, specularGlossinessTexture=None):
        super().__init__(name=name, normalTexture=normalTexture, occlusionTexture=occlusionTexture,
                         emissiveTexture=emissiveTexture, emissiveFactor=emissiveFactor,
                         alphaMode=alphaMode, alphaCutoff=alphaCutoff, doubleSided=doubleSided,
                         smooth=smooth, wireframe=wireframe)
        self.diffuseFactor = np.ones(4) if diffuseFactor is None else diffuseFactor
        self.diffuseTexture = diffuseTexture
        self.specularFactor = np.ones(3) if specularFactor is None else specularFactor
        self.glossinessFactor = glossinessFactor
        self.specularGlossinessTexture = specularGlossinessTexture

    diffuseFactor = property(lambda self: self._diffuseFactor,
                             lambda self, v: setattr(self, "_diffuseFactor", format_color_vector(v, 4)))
    specularFactor = property(lambda self: self._specularFactor,
                              lambda self, v: setattr(self, "_specularFactor", format_color_vector(v, 3)))
    diffuseTexture = property(lambda self: self._diffuseTexture,
                              lambda self, v: setattr(self, "_diffuseTexture", self._texture(v, "RGBA")))
    specularGlossinessTexture = property(
        lambda self: self._specularGlossinessTexture,
        lambda self, v: setattr(self, "_specularGlossinessTexture", self._texture(v, "GB")))
    glossinessFactor = property(lambda self: self._glossinessFactor,
                                lambda self, v: setattr(self, "_glossinessFactor",
                                                        _unit("glossiness factor", v, 1.0)))

    @property
    def textures(self) -> set:
        return super().textures | {t for t in (self.diffuseTexture, self.specularGlossinessTexture)
                                   if t is not None}

    def _compute_transparency(self) -> bool:
        return self._transparent(self.diffuseFactor[3], self.diffuseTexture)

    def base_color(self):
        return self.diffuseFactor, self.diffuseTexture

    def metallic_roughness(self):
        return 0.0, 1.0 - self.glossinessFactor
