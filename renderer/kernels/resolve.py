"""Resolve stage: k x k supersampled buffers -> the output frame (box or tent filter for colour and
coverage alike, so that colour over coverage stays the surface's own; the centre sample for
depth, normal and triangle id, which must not be averaged)."""
import numba as nb
import numpy as np
from .jit import kernel


@kernel(parallel=True)
def resolve_box(color_hi, depth_hi, normal_hi, id_hi, alpha_hi, k, color, depth, normal,
                triangle_id, alpha, aov_depth, aov_normal, aov_id, aov_alpha):
    """color_hi (kH, kW, 3) float32 etc. -> color (H, W, 3) float32, depth (H, W) float32,
    normal (H, W, 3) float32, triangle_id (H, W) int32 (the centre sample's), alpha (H, W)
    float32 (the mean coverage); the AOVs only where their flag is set (the others are left
    alone and may be any array)."""
    height = color.shape[0]
    width = color.shape[1]
    c = k // 2
    scale = 1.0 / (k * k)
    for y in nb.prange(height):
        for x in range(width):
            # float64 sums, also when run as Python (where 0.0 + float32 stays float32).
            r = np.float64(0.0); g = np.float64(0.0); b = np.float64(0.0)
            for sy in range(k):
                for sx in range(k):
                    r += color_hi[y * k + sy, x * k + sx, 0]
                    g += color_hi[y * k + sy, x * k + sx, 1]
                    b += color_hi[y * k + sy, x * k + sx, 2]
            color[y, x, 0] = r * scale
            color[y, x, 1] = g * scale
            color[y, x, 2] = b * scale
            if aov_alpha:
                a = np.float64(0.0)
                for sy in range(k):
                    for sx in range(k):
                        a += alpha_hi[y * k + sy, x * k + sx]
                alpha[y, x] = a * scale
            if aov_depth:
                depth[y, x] = depth_hi[y * k + c, x * k + c]
            if aov_normal:
                for ch in range(3):
                    normal[y, x, ch] = normal_hi[y * k + c, x * k + c, ch]
            if aov_id:
                triangle_id[y, x] = id_hi[y * k + c, x * k + c]


def tent_weights(k):
    """(3 k,) float64 weights of the tent filter for the k x k samples of a pixel and of its
    neighbours on each side along one axis: sample i of the three blocks lies at
    t = (i + 0.5) / k - 1.5 output pixels from the centre, weight max(0, 1 - |t|)."""
    t = (np.arange(3 * k) + 0.5) / k - 1.5
    return np.maximum(0.0, 1.0 - np.abs(t))


@kernel(parallel=True)
def resolve_tent(color_hi, alpha_hi, k, weights, color, alpha, aov_alpha):
    """color_hi (kH, kW, 3) -> color (H, W, 3) float32: each output pixel the tent-weighted mean
    (separable, radius one output pixel, weights from tent_weights(k)) of the samples around it;
    at the image border the weights of the samples that exist are renormalised. The same for
    alpha_hi (kH, kW) float32 -> alpha (H, W) float32 when aov_alpha."""
    height = color.shape[0]
    width = color.shape[1]
    kh = color_hi.shape[0]
    kw = color_hi.shape[1]
    for y in nb.prange(height):
        sy0 = max((y - 1) * k, 0)
        sy1 = min((y + 2) * k, kh)
        for x in range(width):
            sx0 = max((x - 1) * k, 0)
            sx1 = min((x + 2) * k, kw)
            r = 0.0; g = 0.0; b = 0.0; a = 0.0; total = 0.0
            for sy in range(sy0, sy1):
                wy = weights[sy - (y - 1) * k]
                if wy == 0.0:
                    continue
                for sx in range(sx0, sx1):
                    w = wy * weights[sx - (x - 1) * k]
                    r += w * color_hi[sy, sx, 0]
                    g += w * color_hi[sy, sx, 1]
                    b += w * color_hi[sy, sx, 2]
                    if aov_alpha:
                        a += w * alpha_hi[sy, sx]
                    total += w
            inv = 1.0 / total
            color[y, x, 0] = r * inv
            color[y, x, 1] = g * inv
            color[y, x, 2] = b * inv
            if aov_alpha:
                alpha[y, x] = a * inv
