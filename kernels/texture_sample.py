"""Texture sampling: wrap modes and the base-level nearest and bilinear filters.

Textures are packed into one flat (T, 3) float32 array of linear texels; tex_info (t, 4) int64
holds each texture's (offset, width, height, wrap) with rows stored bottom-up (row 0 is v = 0).
Texel k spans [k, k + 1) in texel units, its centre at k + 0.5 (GL).
"""
import math

import numba as nb

WRAP_REPEAT = 0
WRAP_CLAMP = 1
WRAP_MIRROR = 2

FILTER_NEAREST = 0
FILTER_BILINEAR = 1


@nb.njit(cache=True, error_model="numpy", inline="always")
def wrap_index(i, n, mode):
    """Integer texel index i wrapped into [0, n)."""
    if mode == WRAP_REPEAT:
        return i % n  # floor modulo, also for negative i
    if mode == WRAP_CLAMP:
        return min(max(i, 0), n - 1)
    m = i % (2 * n)
    return m if m < n else 2 * n - 1 - m


@nb.njit(cache=True, error_model="numpy", inline="always")
def sample_texture(texels, tex_info, tex, u, v, filter_mode):
    """Filtered linear RGB of texture `tex` at (u, v); u, v float64 in texture space."""
    offset = tex_info[tex, 0]
    w = tex_info[tex, 1]
    h = tex_info[tex, 2]
    mode = tex_info[tex, 3]
    # float64 keeps large repeat counts (u ~ 1e4) exact to well below a texel.
    x = u * w
    y = v * h
    if filter_mode == FILTER_NEAREST:
        i = wrap_index(int(math.floor(x)), w, mode)
        j = wrap_index(int(math.floor(y)), h, mode)
        p = offset + j * w + i
        return texels[p, 0], texels[p, 1], texels[p, 2]
    x -= 0.5
    y -= 0.5
    fx = math.floor(x)
    fy = math.floor(y)
    ax = x - fx
    ay = y - fy
    i0 = wrap_index(int(fx), w, mode)
    i1 = wrap_index(int(fx) + 1, w, mode)
    j0 = wrap_index(int(fy), h, mode)
    j1 = wrap_index(int(fy) + 1, h, mode)
    p00 = offset + j0 * w + i0
    p10 = offset + j0 * w + i1
    p01 = offset + j1 * w + i0
    p11 = offset + j1 * w + i1
    w00 = (1.0 - ax) * (1.0 - ay)
    w10 = ax * (1.0 - ay)
    w01 = (1.0 - ax) * ay
    w11 = ax * ay
    r = w00 * texels[p00, 0] + w10 * texels[p10, 0] + w01 * texels[p01, 0] + w11 * texels[p11, 0]
    g = w00 * texels[p00, 1] + w10 * texels[p10, 1] + w01 * texels[p01, 1] + w11 * texels[p11, 1]
    b = w00 * texels[p00, 2] + w10 * texels[p10, 2] + w01 * texels[p01, 2] + w11 * texels[p11, 2]
    return r, g, b
