"""Resolve stage: k x k supersampled buffers -> the output frame (box filter for colour; the
centre sample for depth, normal and triangle id, which must not be averaged)."""
import numba as nb
import numpy as np


@nb.njit(parallel=True, cache=True, error_model="numpy")
def resolve_box(color_hi, depth_hi, normal_hi, id_hi, k, color, depth, normal, triangle_id,
                aov_depth, aov_normal, aov_id):
    """color_hi (kH, kW, 3) float32 etc. -> color (H, W, 3) float32, depth (H, W) float32,
    normal (H, W, 3) float32, triangle_id (H, W) int32; the AOVs only where their flag is set
    (the others are left alone and may be any array)."""
    height = color.shape[0]
    width = color.shape[1]
    c = k // 2
    scale = 1.0 / (k * k)
    for y in nb.prange(height):
        for x in range(width):
            r = 0.0; g = 0.0; b = 0.0
            for sy in range(k):
                for sx in range(k):
                    r += color_hi[y * k + sy, x * k + sx, 0]
                    g += color_hi[y * k + sy, x * k + sx, 1]
                    b += color_hi[y * k + sy, x * k + sx, 2]
            color[y, x, 0] = r * scale
            color[y, x, 1] = g * scale
            color[y, x, 2] = b * scale
            if aov_depth:
                depth[y, x] = depth_hi[y * k + c, x * k + c]
            if aov_normal:
                for ch in range(3):
                    normal[y, x, ch] = normal_hi[y * k + c, x * k + c, ch]
            if aov_id:
                triangle_id[y, x] = id_hi[y * k + c, x * k + c]
