"""Textures: decode an image once into linear float texels, and build its mip pyramid once, on
first need.

Texel rows are stored bottom-up (row 0 is v = 0), so that the kernels index a texel as
(v * H, u * W) with trimesh's UV convention.
"""
from __future__ import annotations

import math
import os

import numpy as np

from .caches import BoundedCache
from .image_decode import check_size, read_image, to_linear
from .image_decode import MAX_DECODED_BYTES, MAX_SIDE  # noqa: F401 (renderer.loading's limits)
from .texture_pyramid import build_pyramid, level_count, pyramid_storage

WRAP_MODES = {"repeat": 0, "clamp": 1, "mirror": 2}
FILTERS = ("nearest", "bilinear", "bicubic", "trilinear", "anisotropic", "ewa")
MIP_FILTERS = ("trilinear", "anisotropic", "ewa")

# Decoded image files by (path, modification time and size, colour space).
_DECODED = BoundedCache("decoded images", max_items=64, max_bytes=2 << 30)
# The alpha maps of textures by id of their image and sampler settings (alpha_map).
_ALPHA_MAPS = BoundedCache("alpha maps", max_items=64, max_bytes=1 << 30)


class _Image:
    """Decoded texels of one source, shared by every Texture made from it; the pyramid is
    built on the first request and kept."""

    def __init__(self, texels: np.ndarray, alpha: np.ndarray | None):
        self.texels = texels  # (H, W, 3) float32, rows bottom-up
        self.alpha = alpha    # (H, W) float32 or None, rows bottom-up
        self.pyramid: list | None = None


def _wrap_pair(wrap):
    pair = (wrap, wrap) if isinstance(wrap, str) else tuple(wrap)
    if len(pair) != 2 or any(w not in WRAP_MODES for w in pair):
        raise ValueError(f"wrap must be one of {sorted(WRAP_MODES)} or a pair of them, got {wrap!r}")
    return pair


class Texture:
    """An image texture.

    `Texture(image_or_path, colorspace="srgb"|"linear", wrap="repeat"|"clamp"|"mirror")`.
    `image_or_path` is a path readable by imageio, a PIL image or an (H, W[, C]) array (integer
    arrays are scaled by their type's maximum; float arrays are linear values taken as they
    are). 8- and 16-bit colour images are sRGB-decoded when colorspace is "srgb"; alpha never is.
    `wrap` is one mode or a (wrap_s, wrap_t) pair. `filter` is this texture's own filter (a glTF
    sampler's), used when `render` is not given one. `lod_bias`, `min_lod` and `max_lod` are GL's
    sampler parameters: lambda' = clamp(lambda + bias, min_lod, max_lod).

    `texels` is (H, W, 3) float32 linear with row 0 at v = 0 (the bottom of the image);
    `alpha` is (H, W) float32 or None. A path is decoded once per process (and again only when
    the file changes); the mip pyramid is built the first time a frame minifies the texture.
    """

    def __init__(self, image_or_path, colorspace: str = "srgb", wrap="repeat", filter=None,
                 lod_bias: float = 0.0, min_lod: float = 0.0, max_lod: float = 1000.0):
        if colorspace not in ("srgb", "linear"):
            raise ValueError(f"colorspace must be 'srgb' or 'linear', got {colorspace!r}")
        self.wrap_s, self.wrap_t = _wrap_pair(wrap)
        self.wrap = self.wrap_s if self.wrap_s == self.wrap_t else (self.wrap_s, self.wrap_t)
        if filter is not None and filter not in FILTERS:
            raise ValueError(f"filter must be one of {', '.join(FILTERS)}, got {filter!r}")
        self.filter = filter
        for name, value in (("lod_bias", lod_bias), ("min_lod", min_lod), ("max_lod", max_lod)):
            if (isinstance(value, bool) or not isinstance(value, (int, float, np.number))
                    or math.isnan(value) or (name != "max_lod" and math.isinf(value))):
                raise ValueError(f"{name} must be a finite number, got {value!r}")
        if max_lod < min_lod:
            raise ValueError(f"max_lod ({max_lod}) is below min_lod ({min_lod})")
        self.lod_bias, self.min_lod, self.max_lod = float(lod_bias), float(min_lod), float(max_lod)
        self.colorspace = colorspace
        if isinstance(image_or_path, (str, os.PathLike)):
            self.path = os.path.abspath(os.fspath(image_or_path))
            stat = os.stat(self.path) if os.path.exists(self.path) else None
            key = (self.path, (stat.st_mtime_ns, stat.st_size) if stat else None, colorspace)
            image = _DECODED.get(key)
            if image is None:
                image = _Image(*_flip(*to_linear(read_image(self.path), colorspace, self.path)))
                _DECODED.put(key, image)
        else:
            self.path = None
            img = image_or_path
            if hasattr(img, "convert") and hasattr(img, "mode"):  # a PIL image
                has_alpha = "A" in img.mode or "transparency" in img.info
                check_size(img.size[0], img.size[1], 4 if has_alpha else 3, "texture image")
                if img.mode in ("I;16", "I;16B", "I;16L"):
                    img = np.asarray(img).astype(np.uint16)
                else:
                    img = np.asarray(img.convert("RGBA" if has_alpha else "RGB"))
            image = _Image(*_flip(*to_linear(img, colorspace, "texture image")))
        self._image = image

    @property
    def texels(self) -> np.ndarray:
        return self._image.texels

    @property
    def alpha(self) -> np.ndarray | None:
        return self._image.alpha

    @property
    def width(self) -> int:
        return self.texels.shape[1]

    @property
    def height(self) -> int:
        return self.texels.shape[0]

    @property
    def level_count(self) -> int:
        """Levels of the full pyramid, base and 1 x 1 included."""
        return level_count(self.width, self.height)

    @property
    def has_pyramid(self) -> bool:
        return self._image.pyramid is not None

    def pyramid(self) -> list:
        """Every level, base first: a list of (h, w, 3) float32 arrays, rows bottom-up. Built on
        the first call, then shared by every Texture of the same image."""
        if self._image.pyramid is None:
            pyramid = build_pyramid(self.texels)  # in place: the texels are its level 0
            self._image.texels = pyramid[0]
            self._image.pyramid = pyramid
        return self._image.pyramid

    def __repr__(self):
        src = os.path.basename(self.path) if self.path else "array"
        wrap = self.wrap if isinstance(self.wrap, str) else "/".join(self.wrap)
        return f"Texture({src!r}, {self.width}x{self.height}, {self.colorspace}, {wrap})"


def _flip(texels: np.ndarray, alpha):
    """Rows top-down (as images are stored) -> bottom-up (row 0 at v = 0)."""
    base = pyramid_storage(texels.shape[0], texels.shape[1])
    base[...] = texels[::-1]
    return (base,
            None if alpha is None else np.ascontiguousarray(alpha[::-1]))


def alpha_map(texture: Texture) -> Texture | None:
    """The alpha channel of `texture` as a texture of its own, grey (alpha in all three
    channels, (H, W, 3) float32), with the same wrap modes, filter and lod settings: what the
    kernels sample for a material's alpha, with the same filters as its colour. None when the
    texture has no alpha channel, or one that is 1 everywhere (RGBA images of opaque pictures are
    common: they then draw, and compile, as opaque). Kept in the renderer's bounded cache while
    the image lives."""
    alpha = texture.alpha
    if alpha is None:
        return None
    key = (id(texture._image), texture.wrap_s, texture.wrap_t, texture.filter, texture.lod_bias,
           texture.min_lod, texture.max_lod)
    hit = _ALPHA_MAPS.get(key)
    if hit is not None:
        return hit or None  # False: opaque everywhere
    if bool((alpha >= 1.0).all()):
        _ALPHA_MAPS.put(key, False, owners=(texture._image,))
        return None
    grey = pyramid_storage(alpha.shape[0], alpha.shape[1])
    grey[...] = alpha[..., None]  # rows already bottom-up
    out = Texture.__new__(Texture)
    out.wrap_s, out.wrap_t, out.wrap = texture.wrap_s, texture.wrap_t, texture.wrap
    out.filter = texture.filter
    out.lod_bias, out.min_lod, out.max_lod = texture.lod_bias, texture.min_lod, texture.max_lod
    out.colorspace = "linear"
    out.path = texture.path
    out._image = _Image(grey, None)
    return _ALPHA_MAPS.put(key, out, owners=(texture._image,))
