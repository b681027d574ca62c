"""Textures: decode an image once into linear float texels.

Texel rows are stored bottom-up (row 0 is v = 0), so that the kernels index a texel as
(v * H, u * W) with trimesh's UV convention.
"""
from __future__ import annotations

import os

import numpy as np

from .colorspace import srgb_to_linear

WRAP_MODES = {"repeat": 0, "clamp": 1, "mirror": 2}
MAX_SIDE = 16384

_cache: dict = {}


def _read_image(path: str) -> np.ndarray:
    import imageio.v3 as iio

    if not os.path.isfile(path):
        raise FileNotFoundError(f"texture file not found: {path}")
    try:
        img = iio.imread(path)
    except Exception as exc:  # imageio raises many types for corrupt data
        raise ValueError(f"cannot read image {path}: {exc}") from None
    return img


def _to_float(img: np.ndarray, colorspace: str, what: str) -> np.ndarray:
    """(H, W[, C]) integer or float image -> (H, W, 3) float32 linear, rows top-down."""
    arr = np.asarray(img)
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if arr.ndim != 3 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ValueError(f"{what}: not a 2-D image (shape {arr.shape})")
    if max(arr.shape[:2]) > MAX_SIDE:
        raise ValueError(f"{what}: {arr.shape[1]}x{arr.shape[0]} exceeds {MAX_SIDE} texels on a side")
    channels = arr.shape[2]
    rgb = np.repeat(arr[:, :, :1], 3, axis=2) if channels in (1, 2) else arr[:, :, :3]
    if np.issubdtype(rgb.dtype, np.integer):
        if rgb.dtype.itemsize > 2:
            raise ValueError(f"{what}: {rgb.dtype} images are not supported (8 or 16 bits, or float)")
        # One table entry per code value: decoding a 1024² image then costs a gather, not a pow.
        top = np.iinfo(rgb.dtype).max
        codes = np.arange(top + 1, dtype=np.float64) / top
        table = (srgb_to_linear(codes) if colorspace == "srgb" else codes).astype(np.float32)
        return table[np.clip(rgb, 0, top) if rgb.dtype.kind == "i" else rgb]
    data = rgb.astype(np.float32)
    return np.where(np.isfinite(data), data, np.float32(0.0))


class Texture:
    """An image texture: `Texture(image_or_path, colorspace="srgb"|"linear", wrap="repeat"|"clamp"|"mirror")`.

    `image_or_path` is a path readable by imageio, a PIL image or an (H, W[, C]) array (integer
    arrays are scaled by their type's maximum; float arrays are taken as they are). 8- and 16-bit
    colour images are sRGB-decoded when colorspace is "srgb". `texels` is (H, W, 3) float32 linear
    with row 0 at v = 0 (the bottom of the image).
    """

    def __init__(self, image_or_path, colorspace: str = "srgb", wrap: str = "repeat"):
        if colorspace not in ("srgb", "linear"):
            raise ValueError(f"colorspace must be 'srgb' or 'linear', got {colorspace!r}")
        if wrap not in WRAP_MODES:
            raise ValueError(f"wrap must be one of {sorted(WRAP_MODES)}, got {wrap!r}")
        self.colorspace = colorspace
        self.wrap = wrap
        if isinstance(image_or_path, (str, os.PathLike)):
            self.path = os.path.abspath(os.fspath(image_or_path))
            key = (self.path, os.path.getmtime(self.path) if os.path.exists(self.path) else 0, colorspace)
            texels = _cache.get(key)
            if texels is None:
                texels = _to_float(_read_image(self.path), colorspace, self.path)
                _cache[key] = texels
        else:
            self.path = None
            img = image_or_path
            if hasattr(img, "convert") and hasattr(img, "mode"):  # a PIL image
                img = np.asarray(img.convert("RGBA" if "A" in img.mode else "RGB"))
            texels = _to_float(img, colorspace, "texture image")
        self.texels = np.ascontiguousarray(texels[::-1])

    @property
    def width(self) -> int:
        return self.texels.shape[1]

    @property
    def height(self) -> int:
        return self.texels.shape[0]

    def __repr__(self):
        src = os.path.basename(self.path) if self.path else "array"
        return f"Texture({src!r}, {self.width}x{self.height}, {self.colorspace}, {self.wrap})"
