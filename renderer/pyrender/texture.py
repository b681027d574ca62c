"""pyrender's `Texture` and `Sampler`: image data and how it is sampled, kept as pyrender keeps
them (source uint8 rows top-down, glTF filter and wrap codes). The facade turns them into a
`renderer.Texture` when a frame is drawn (`renderer.pyrender.convert`)."""
from __future__ import annotations

import numpy as np

from .constants import GLTF
from .utils import format_texture_source

GL_TEXTURE_2D = 3553      # OpenGL's codes, the defaults of pyrender's Texture
GL_UNSIGNED_BYTE = 5121
GL_FLOAT = 5126


class Sampler:
    """Texture filters (glTF codes, None for the default: trilinear minification, bilinear
    magnification) and wrap modes (REPEAT, CLAMP_TO_EDGE or MIRRORED_REPEAT) along s and t."""

    def __init__(self, name=None, magFilter=None, minFilter=None, wrapS=GLTF.REPEAT,
                 wrapT=GLTF.REPEAT):
        self.name = None if name is None else str(name)
        self.magFilter = magFilter
        self.minFilter = minFilter
        self.wrapS = wrapS
        self.wrapT = wrapT


class Texture:
    """An image for a material. source: a PIL image or an (H, W[, C]) array (floats in [0, 1]
    or integer codes), stored as uint8 with the channels `source_channels` names ("R", "RG",
    "GB", "RGB", "RGBA"; "D" for pyrender's depth textures, which carry no source); width and
    height: the size of a texture without a source (shadow maps)."""

    def __init__(self, name=None, sampler=None, source=None, source_channels=None, width=None,
                 height=None, tex_type=GL_TEXTURE_2D, data_format=GL_UNSIGNED_BYTE):
        self.source_channels = source_channels
        self.name = None if name is None else str(name)
        self.sampler = sampler
        self.source = source
        self.width = width
        self.height = height
        self.tex_type = tex_type
        self.data_format = data_format

    @property
    def sampler(self) -> Sampler:
        return self._sampler

    @sampler.setter
    def sampler(self, value):
        self._sampler = Sampler() if value is None else value

    @property
    def source(self):
        """uint8 (H, W) or (H, W, C), rows top-down (trimesh UV (0, 0) is the bottom-left)."""
        return self._source

    @source.setter
    def source(self, value):
        channels = self.source_channels or "RGBA"
        self._source = None if value is None else format_texture_source(value, channels)

    def is_transparent(self, cutoff: float = 1.0) -> bool:
        """True when an RGBA source has a texel whose alpha (code / 255) is below `cutoff`."""
        if self.source_channels != "RGBA" or self._source is None:
            return False
        return bool(np.any(self._source[:, :, 3] / 255.0 < cutoff))

    def delete(self):
        """pyrender frees the GL texture here; the facade holds none."""

    def _in_context(self) -> bool:
        return False
