"""Textures: decode an image once into linear float texels, and build its mip pyramid once, on
first need.

Texel rows are stored bottom-up (row 0 is v = 0), so that the kernels index a texel as
(v * H, u * W) with trimesh's UV convention.
"""
from __future__ import annotations

import math
import os
import struct

import numpy as np

from .colorspace import srgb_to_linear
from .texture_pyramid import build_pyramid, level_count, pyramid_storage

WRAP_MODES = {"repeat": 0, "clamp": 1, "mirror": 2}
FILTERS = ("nearest", "bilinear", "bicubic", "trilinear", "anisotropic", "ewa")
MIP_FILTERS = ("trilinear", "anisotropic", "ewa")
MAX_SIDE = 16384
MAX_DECODED_BYTES = 1 << 30

_cache: dict = {}


class _Image:
    """Decoded texels of one source, shared by every Texture made from it; the pyramid is
    built on the first request and kept."""

    def __init__(self, texels: np.ndarray, alpha: np.ndarray | None):
        self.texels = texels  # (H, W, 3) float32, rows bottom-up
        self.alpha = alpha    # (H, W) float32 or None, rows bottom-up
        self.pyramid: list | None = None


def _check_size(width: int, height: int, channels: int, what: str):
    """The limits on a texture: no empty image, at most MAX_SIDE texels on a side, and at most
    1 GiB of decoded float32 texels (RGB, plus alpha when the image has it)."""
    if width == 0 or height == 0:
        raise ValueError(f"{what}: empty image ({width}x{height})")
    if max(width, height) > MAX_SIDE:
        raise ValueError(f"{what}: {width}x{height} exceeds {MAX_SIDE} texels on a side")
    floats = 4 if channels in (2, 4) else 3
    if width * height * floats * 4 > MAX_DECODED_BYTES:
        raise ValueError(f"{what}: {width}x{height} exceeds 1 GiB of decoded float texels")


def _png_header(path: str):
    """(width, height, bit depth, colour type) from a PNG's IHDR, or None if not a PNG."""
    with open(path, "rb") as f:
        head = f.read(33)
    if len(head) < 33 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    width, height = struct.unpack(">II", head[16:24])
    return width, height, head[24], head[25]


def _read_png16(path: str) -> np.ndarray:
    """A 16-bit colour PNG as (H, W, C) uint16: Pillow, imageio's PNG reader, keeps only the
    high byte of 16-bit RGB, so these go through pypng."""
    import png

    width, height, rows, info = png.Reader(filename=path).asDirect()
    planes = info["planes"]
    data = np.vstack([np.asarray(row, np.uint16) for row in rows])
    return data.reshape(height, width, planes)


def _read_image(path: str) -> np.ndarray:
    import imageio.v3 as iio
    from PIL import Image

    if not os.path.isfile(path):
        raise FileNotFoundError(f"texture file not found: {path}")
    if os.path.getsize(path) == 0:
        raise ValueError(f"cannot read image {path}: empty file (0 bytes)")
    from .hdr_image import hdr_kind, read_hdr

    kind = hdr_kind(path)
    if kind is not None:  # Radiance HDR and OpenEXR: float, linear
        return read_hdr(path, kind)
    try:
        # The header first, so that an absurd size fails before gigabytes are decoded.
        header = _png_header(path)
        if header is not None:
            width, height, depth, colour = header
            _check_size(width, height, 4 if colour in (4, 6) else 3, path)
            if depth == 16 and colour in (2, 6):
                return _read_png16(path)
        # Pillow's own decompression-bomb limit (179 Mpixels) would pre-empt the limits above
        # with a message about an attack; those limits are checked here instead.
        bomb_limit = Image.MAX_IMAGE_PIXELS
        Image.MAX_IMAGE_PIXELS = None
        try:
            props = iio.improps(path)
            shape = tuple(props.shape)
            if len(shape) >= 2 and not props.is_batch:
                _check_size(shape[1], shape[0], shape[2] if len(shape) > 2 else 1, path)
            return iio.imread(path)
        finally:
            Image.MAX_IMAGE_PIXELS = bomb_limit
    except ValueError as exc:
        if str(exc).startswith(path) or str(exc).startswith(f"cannot read image {path}"):
            raise
        raise ValueError(f"cannot read image {path}: {_reason(exc)}") from None
    except Exception as exc:  # imageio and Pillow raise many types for corrupt data
        raise ValueError(f"cannot read image {path}: {_reason(exc)}") from None


def _reason(exc: Exception) -> str:
    """One line for a decoder's error (imageio's 'no backend' text is several lines of advice)."""
    text = str(exc)
    if "Could not find a backend" in text:
        return "not a readable image (unknown or unsupported format)"
    return text.strip().splitlines()[0] if text.strip() else type(exc).__name__


def _to_float(img: np.ndarray, colorspace: str, what: str):
    """(H, W[, C]) integer or float image -> ((H, W, 3) float32 linear, (H, W) float32 alpha or
    None), rows top-down. Alpha is linear coverage, never sRGB-decoded."""
    arr = np.asarray(img)
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if arr.ndim != 3 or arr.shape[2] == 0:
        raise ValueError(f"{what}: not a 2-D image (shape {arr.shape})")
    _check_size(arr.shape[1], arr.shape[0], arr.shape[2], what)
    channels = arr.shape[2]
    rgb = np.repeat(arr[:, :, :1], 3, axis=2) if channels in (1, 2) else arr[:, :, :3]
    alpha = arr[:, :, channels - 1] if channels in (2, 4) else None
    if np.issubdtype(rgb.dtype, np.integer):
        if rgb.dtype.itemsize > 2:
            raise ValueError(f"{what}: {rgb.dtype} images are not supported (8 or 16 bits, or float)")
        # One table entry per code value: decoding a 1024² image then costs a gather, not a pow.
        top = np.iinfo(rgb.dtype).max
        codes = np.arange(top + 1, dtype=np.float64) / top
        table = (srgb_to_linear(codes) if colorspace == "srgb" else codes).astype(np.float32)
        index = np.clip(rgb, 0, top) if rgb.dtype.kind == "i" else rgb
        linear_alpha = None
        if alpha is not None:
            linear_alpha = (np.clip(alpha, 0, top) / np.float32(top)).astype(np.float32)
        return table[index], linear_alpha
    if not np.issubdtype(rgb.dtype, np.floating):
        raise ValueError(f"{what}: {rgb.dtype} images are not supported (8 or 16 bits, or float)")
    # Float images (EXR, HDR, float arrays) hold linear values already.
    data = rgb.astype(np.float32)
    data = np.where(np.isfinite(data), data, np.float32(0.0))
    if alpha is not None:
        alpha = np.nan_to_num(alpha.astype(np.float32), nan=0.0, posinf=1.0, neginf=0.0)
    return data, alpha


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
            image = _cache.get(key)
            if image is None:
                image = _Image(*_flip(*_to_float(_read_image(self.path), colorspace, self.path)))
                _cache[key] = image
        else:
            self.path = None
            img = image_or_path
            if hasattr(img, "convert") and hasattr(img, "mode"):  # a PIL image
                has_alpha = "A" in img.mode or "transparency" in img.info
                _check_size(img.size[0], img.size[1], 4 if has_alpha else 3, "texture image")
                if img.mode in ("I;16", "I;16B", "I;16L"):
                    img = np.asarray(img).astype(np.uint16)
                else:
                    img = np.asarray(img.convert("RGBA" if has_alpha else "RGB"))
            image = _Image(*_flip(*_to_float(img, colorspace, "texture image")))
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
