"""The textures a scene's materials use: read once per file or image, shared between materials.

Every format's loader reads its textures through one `TextureCache`, so that two materials naming
the same image with the same wrap modes, filter and colour space share one `Texture` (and one
decoded image), and an image that cannot be used fails with a message naming its file.
"""
from __future__ import annotations

import os

import numpy as np

from ..texture import Texture
from .errors import one_line


def wrap_key(wrap):
    """"repeat" or ("repeat", "clamp") -> a hashable (wrap_s, wrap_t) pair."""
    if isinstance(wrap, str):
        return (wrap, wrap)
    return tuple(wrap)


def check_pil_size(image) -> None:
    """Reject an absurd PIL image from its header, before it is decoded (Texture checks arrays
    only once they are decoded)."""
    from ..texture import MAX_DECODED_BYTES, MAX_SIDE

    size = getattr(image, "size", None)
    if not (hasattr(image, "convert") and isinstance(size, tuple) and len(size) == 2):
        return
    width, height = size
    if width == 0 or height == 0:
        raise ValueError(f"empty image ({width}x{height})")
    if max(width, height) > MAX_SIDE:
        raise ValueError(f"{width}x{height} exceeds {MAX_SIDE} texels on a side")
    mode = str(getattr(image, "mode", ""))
    bands = len(image.getbands()) if hasattr(image, "getbands") else 4
    itemsize = 4 if mode in ("I", "F") else 2 if "16" in mode else 1
    if width * height * max(bands, 1) * itemsize > MAX_DECODED_BYTES:
        raise ValueError(f"{width}x{height} decodes to more than 1 GiB")


def texture_reason(exc: BaseException, file_path: str) -> str:
    """Texture's error message without the file name (the caller names the file once)."""
    if isinstance(exc, OSError) and exc.strerror and not isinstance(exc, FileNotFoundError):
        return exc.strerror[:1].lower() + exc.strerror[1:]  # "permission denied", not "[Errno 13] ..."
    text = one_line(exc)
    for name in (os.path.abspath(file_path), file_path):
        for prefix in (f"cannot read image {name}: ", f"{name}: "):
            if text.startswith(prefix):
                text = text[len(prefix):]
    if "Could not find a backend" in text:  # imageio's long "pip install ..." advice
        text = "not a readable image (unknown or unsupported format)"
    return text or type(exc).__name__


class TextureCache:
    """The Textures of one load, keyed by their source and sampling."""

    def __init__(self):
        self._textures: dict = {}
        self._keep: list = []

    def from_path(self, file_path: str, wrap="repeat", filter: str | None = None,
                  colorspace: str = "srgb") -> Texture:
        """The texture of an image file, shared by every material that uses it with the same
        wrap modes, filter and colour space. Raises ValueError or OSError for a file that cannot
        be used."""
        wrap = wrap_key(wrap)
        key = (os.path.abspath(file_path), wrap, filter, colorspace)
        tex = self._textures.get(key)
        if tex is None:
            if os.path.isfile(file_path) and os.path.getsize(file_path) == 0:
                raise ValueError(f"{file_path}: empty file (0 bytes)")
            tex = Texture(file_path, colorspace=colorspace, wrap=wrap, filter=filter)
            self._textures[key] = tex
        return tex

    def from_image(self, image, wrap="repeat", filter: str | None = None,
                   colorspace: str = "srgb") -> Texture:
        """The texture of a decoded (PIL) image, e.g. one embedded in a GLB."""
        wrap = wrap_key(wrap)
        key = (id(image), wrap, filter, colorspace)
        tex = self._textures.get(key)
        if tex is None:
            check_pil_size(image)
            self._keep.append(image)  # keeps id(image) unique while this cache lives
            if getattr(image, "mode", "").startswith("I;16"):
                image = np.asarray(image).astype(np.uint16)
            tex = Texture(image, colorspace=colorspace, wrap=wrap, filter=filter)
            self._textures[key] = tex
        return tex
