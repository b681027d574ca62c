"""Mip pyramids: each level the box average of the one below, in linear colour.

Level sizes follow GL: max(1, floor(n / 2)) per axis down to 1 x 1. For an odd side n the
destination texel i covers the source interval [i n / m, (i + 1) n / m) with m = floor(n / 2),
a little over two texels, so the box filter weights the (up to four) source texels it touches by
their overlap: a 2:1 average would shift the image and drop a texel row.

All levels of a pyramid live in one packed (texels, 3) float32 array, base first, which is the
layout the texture kernels read: packing a single texture for a frame then copies nothing. The
averages are taken in float64 a block of rows at a time, so building a 4k texture's pyramid
never holds a float64 copy of a whole level.
"""
from __future__ import annotations

import numpy as np

ROW_BLOCK = 64  # destination rows averaged per step (keeps the float64 scratch to a few MB)


def level_count(width: int, height: int) -> int:
    """Number of levels of a full pyramid over a width x height base, 1 x 1 included."""
    return int(max(width, height)).bit_length()


def level_sizes(width: int, height: int) -> list:
    """[(h, w), ...] of every level of the full pyramid over a width x height base, base first."""
    sizes = [(height, width)]
    while sizes[-1] != (1, 1):
        h, w = sizes[-1]
        sizes.append((max(1, h // 2), max(1, w // 2)))
    return sizes


def _taps(n: int):
    """How a side of n texels reduces to m = max(1, n // 2): (index (m, t) int64, weight (m, t)
    float64), destination i = sum over t of weight[i, t] * source[index[i, t]]."""
    m = max(1, n // 2)
    if m == n:
        return np.arange(n)[:, None], np.ones((n, 1))
    if 2 * m == n:  # the common exact 2:1 case
        return np.stack([np.arange(0, n, 2), np.arange(1, n, 2)], axis=1), np.full((m, 2), 0.5)
    i = np.arange(m, dtype=np.float64)
    lo = i * n / m
    hi = (i + 1) * n / m
    k = np.floor(lo).astype(np.int64)[:, None] + np.arange(4)
    weight = np.clip(np.minimum(hi[:, None], k + 1) - np.maximum(lo[:, None], k), 0.0, None) * (m / n)
    return np.minimum(k, n - 1), weight


def _reduce(img: np.ndarray, index: np.ndarray, weight: np.ndarray, axis: int) -> np.ndarray:
    """Box-filter float64 `img` along `axis` with the taps of `_taps` (rows of index, weight)."""
    shape = [1] * img.ndim
    shape[axis] = len(index)
    out = 0.0
    for t in range(index.shape[1]):
        out = out + weight[:, t].reshape(shape) * np.take(img, index[:, t], axis=axis)
    return out


def reduce_into(level: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Write the level after `level` ((h, w, 3) float32) into `out` ((max(1, h // 2),
    max(1, w // 2), 3) float32), rows then columns, in float64 a block of rows at a time."""
    rows, row_w = _taps(level.shape[0])
    cols, col_w = _taps(level.shape[1])
    for r0 in range(0, len(rows), ROW_BLOCK):
        block_rows = rows[r0:r0 + ROW_BLOCK]
        lo, hi = int(block_rows.min()), int(block_rows.max()) + 1
        src = level[lo:hi].astype(np.float64)
        block = _reduce(src, block_rows - lo, row_w[r0:r0 + ROW_BLOCK], 0)
        out[r0:r0 + len(block_rows)] = _reduce(block, cols, col_w, 1)
    return out


def next_level(level: np.ndarray) -> np.ndarray:
    """(h, w, 3) float32 level -> the next level, (max(1, h // 2), max(1, w // 2), 3) float32."""
    h, w = level.shape[:2]
    out = np.empty((max(1, h // 2), max(1, w // 2), 3), np.float32)
    return reduce_into(np.asarray(level, np.float32), out)


def pyramid_storage(height: int, width: int) -> np.ndarray:
    """An uninitialised (height, width, 3) float32 base level at the start of a packed array with
    room for its whole pyramid. Decoded into it, a texture's pyramid is later built in place: no
    copy of the base, and no freed base left as a hole in the heap. Until then the pages of the
    levels above the base are never touched, so they take no memory."""
    total = sum(h * w for h, w in level_sizes(width, height))
    return np.empty((total, 3), np.float32)[:height * width].reshape(height, width, 3)


def _own_storage(base: np.ndarray):
    """The packed array of `pyramid_storage` that `base` is the level 0 of, or None."""
    packed = base.base
    h, w = base.shape[:2]
    if (packed is None or packed.ndim != 2 or packed.shape[1] != 3 or packed.dtype != np.float32
            or base.dtype != np.float32 or not base.flags.c_contiguous
            or base.__array_interface__["data"][0] != packed.__array_interface__["data"][0]
            or len(packed) != sum(a * b for a, b in level_sizes(w, h))):
        return None
    return packed


def build_pyramid(base: np.ndarray) -> list:
    """All levels of the pyramid over `base` ((H, W, 3) float32), base first, down to 1 x 1:
    (h, w, 3) float32 views into one packed (texels, 3) float32 array (`packed_texels`). A base
    from `pyramid_storage` is level 0 as it is; any other is copied into a new packed array."""
    sizes = level_sizes(base.shape[1], base.shape[0])
    packed = _own_storage(base)
    copy = packed is None
    if copy:
        packed = np.empty((sum(h * w for h, w in sizes), 3), np.float32)
    levels = []
    offset = 0
    for h, w in sizes:
        levels.append(packed[offset:offset + h * w].reshape(h, w, 3))
        offset += h * w
    if copy:
        levels[0][...] = base
    for below, level in zip(levels, levels[1:]):
        reduce_into(below, level)
    return levels


def packed_texels(levels: list):
    """The packed (texels, 3) float32 array that `levels` (from build_pyramid, which lays every
    level out in order in it) are views of, or None when they are not such views."""
    return _own_storage(levels[0])
