"""Colour and texture argument formatting with pyrender's rules (written from its documented
behaviour): integers are 0..255 codes and become floats / 255, short vectors are padded with
ones, long ones cut; and `warn_once`, the facade's one warning per unsupported feature."""
from __future__ import annotations

import warnings

import numpy as np


class PyrenderFacadeWarning(UserWarning):
    """A pyrender feature the facade accepts but does not draw (shadows, wireframes, ...)."""


_warned: set[str] = set()


def warn_once(key: str, message: str) -> None:
    """Warn with `message` the first time `key` is seen in this process (a script that renders
    a thousand frames with SHADOWS_ALL hears about it once)."""
    if key in _warned:
        return
    _warned.add(key)
    warnings.warn(message, PyrenderFacadeWarning, stacklevel=3)


def format_color_vector(value, length: int) -> np.ndarray:
    """A colour as a (length,) float32 vector: an int is a code (value / 255), a float is
    repeated, a sequence or array is squeezed, integer arrays divided by 255, padded with ones
    or cut to `length`. ValueError for anything else (None included)."""
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        value = value / 255.0
    if isinstance(value, (float, np.floating)):
        value = np.repeat(float(value), length)
    if isinstance(value, (list, tuple)):
        value = np.array(value)
    if not isinstance(value, np.ndarray):
        raise ValueError("Invalid vector data type")
    value = value.squeeze()
    if np.issubdtype(value.dtype, np.integer):
        value = value / 255.0
    if value.ndim != 1:
        raise ValueError("Format vector takes only 1-D vectors")
    if value.shape[0] < length:
        value = np.concatenate([value, np.ones(length - value.shape[0])])
    return np.asarray(value[:length], dtype=np.float32)


def format_color_array(value, shape) -> np.ndarray:
    """Per-vertex colours as an (n, c) float32 array for shape (n, c): integer codes / 255, a
    single colour tiled over the n rows, columns padded with ones or cut to c."""
    value = np.asanyarray(value)
    if np.issubdtype(value.dtype, np.integer):
        value = value / 255.0
    if value.ndim == 1:
        value = np.tile(value, (shape[0], 1))
    if value.shape[1] < shape[1]:
        value = np.column_stack([value, np.ones((value.shape[0], shape[1] - value.shape[1]))])
    return np.asarray(value[:, :shape[1]], dtype=np.float32)


_CHANNELS = {"R": (0,), "RG": (0, 1), "GB": (1, 2), "RGB": (0, 1, 2), "RGBA": (0, 1, 2, 3)}


def format_texture_source(texture, target_channels: str = "RGB") -> np.ndarray | None:
    """An image (PIL image or array; floats in [0, 1] are scaled by 255) as a uint8 array of
    the channels `target_channels` names: (H, W) for "R", (H, W, k) otherwise, rows top-down.
    A grey image is repeated into the colour channels; a missing alpha is 255."""
    if texture is None:
        return None
    try:
        from PIL import Image
    except ImportError:  # Pillow comes with trimesh's texture support; arrays work without it
        Image = None
    if Image is not None and isinstance(texture, Image.Image):
        if texture.mode == "P" and target_channels in ("RGB", "RGBA"):
            texture = texture.convert(target_channels)
        texture = np.array(texture)
    if not isinstance(texture, np.ndarray):
        raise TypeError(f"Invalid type {type(texture)} for texture")
    if np.issubdtype(texture.dtype, np.floating):
        texture = np.array(texture * 255.0, dtype=np.uint8)
    elif np.issubdtype(texture.dtype, np.integer):
        texture = texture.astype(np.uint8)
    else:
        raise TypeError(f"Invalid type {texture.dtype} for texture")
    if texture.ndim == 2:
        texture = texture[:, :, None]
    if target_channels not in _CHANNELS:
        raise ValueError(f"Invalid texture channel specification: {target_channels}")
    n = texture.shape[2]
    if n == 2 and target_channels in ("RGB", "RGBA"):
        raise ValueError(f"Cannot reformat 2-channel texture into {target_channels}")
    if n == 1:
        texture = np.repeat(texture, len(_CHANNELS[target_channels]) if target_channels != "GB" else 2, axis=2)
        if target_channels == "RGBA":
            texture[:, :, 3] = 255
        return texture[:, :, 0] if target_channels == "R" else texture
    if target_channels == "RGBA" and n == 3:
        texture = np.concatenate([texture, np.full(texture.shape[:2] + (1,), 255, np.uint8)], axis=2)
    if target_channels == "GB" and n == 2:
        return texture
    out = texture[:, :, list(_CHANNELS[target_channels])]
    return out[:, :, 0] if target_channels == "R" else out
