"""Mip pyramids: each level the box average of the one below, in linear colour.

Level sizes follow GL: max(1, floor(n / 2)) per axis down to 1 x 1. For an odd side n the
destination texel i covers the source interval [i n / m, (i + 1) n / m) with m = floor(n / 2),
a little over two texels, so the box filter weights the (up to four) source texels it touches by
their overlap: a 2:1 average would shift the image and drop a texel row.
"""
from __future__ import annotations

import numpy as np


def level_count(width: int, height: int) -> int:
    """Number of levels of a full pyramid over a width x height base, 1 x 1 included."""
    return int(max(width, height)).bit_length()


def _reduce_axis(img: np.ndarray, axis: int) -> np.ndarray:
    """Box-filter float64 `img` along `axis` from n to max(1, n // 2) texels."""
    n = img.shape[axis]
    m = max(1, n // 2)
    if m == n:
        return img
    if 2 * m == n:  # the common exact 2:1 case
        a = np.take(img, np.arange(0, n, 2), axis=axis)
        b = np.take(img, np.arange(1, n, 2), axis=axis)
        return 0.5 * (a + b)
    i = np.arange(m, dtype=np.float64)
    lo = i * n / m
    hi = (i + 1) * n / m
    out = 0.0
    first = np.floor(lo).astype(np.int64)
    for t in range(4):
        k = first + t
        overlap = np.clip(np.minimum(hi, k + 1) - np.maximum(lo, k), 0.0, None) * (m / n)
        shape = [1] * img.ndim
        shape[axis] = m
        out = out + overlap.reshape(shape) * np.take(img, np.minimum(k, n - 1), axis=axis)
    return out


def next_level(level: np.ndarray) -> np.ndarray:
    """(h, w, 3) float32 level -> the next level, (max(1, h // 2), max(1, w // 2), 3) float32."""
    img = level.astype(np.float64)
    return _reduce_axis(_reduce_axis(img, 0), 1).astype(np.float32)


def build_pyramid(base: np.ndarray) -> list:
    """All levels of the pyramid over `base` ((H, W, 3) float32), base first, down to 1 x 1."""
    levels = [np.ascontiguousarray(base, dtype=np.float32)]
    while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
        levels.append(next_level(levels[-1]))
    return levels
