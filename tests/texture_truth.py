"""Ground truth for texture filtering: the box filter of each pixel's footprint, computed by
supersampling in float64 (independent of renderer/kernels/ and renderer/flatten.py).

Each pixel's k x k stratified sub-samples are cast as rays onto a textured plane, mapped to
uv by the plane's affine uv map, sampled bilinearly at the texture's base level
(reference_renderer.sample_bilinear) and averaged. Pixels whose sub-samples do not all hit the
plane are left out (the mask), so the comparison measures filtering, not edge antialiasing.
"""
from __future__ import annotations

import math

import numpy as np

from reference_renderer import sample_bilinear


def plane_truth(camera, width: int, height: int, point, normal, uv_origin, uv_du, uv_dv,
                texture, bounds=None, k: int = 16, rows_per_block: int = 8):
    """Supersampled texture colour of a plane through `point` with unit `normal`, whose uv at a
    world point p is ((p - uv_origin)·uv_du, (p - uv_origin)·uv_dv) (uv_du, uv_dv (3,) world
    vectors, per world unit). bounds: ((xmin, xmax), (zmin, zmax)) of the plane's extent in world
    x and z, or None for unbounded. Returns (truth (H, W, 3) float64, mask (H, W) bool)."""
    pose = np.asarray(camera.pose, np.float64)
    eye = pose[:3, 3]
    t = math.tan(camera.yfov / 2.0)
    aspect = width / height
    offsets = (np.arange(k) + 0.5) / k
    truth = np.zeros((height, width, 3))
    mask = np.zeros((height, width), bool)
    point = np.asarray(point, np.float64)
    normal = np.asarray(normal, np.float64)
    for r0 in range(0, height, rows_per_block):
        r1 = min(r0 + rows_per_block, height)
        # Sub-sample positions in pixel units, (rows, k, W, k) flattened.
        ys = (np.arange(r0, r1)[:, None] + offsets[None, :]).reshape(-1)     # (rows * k,)
        xs = (np.arange(width)[:, None] + offsets[None, :]).reshape(-1)      # (W * k,)
        ndc_x = 2.0 * xs / width - 1.0
        ndc_y = 1.0 - 2.0 * ys / height
        d_eye = np.empty((len(ys), len(xs), 3))
        d_eye[..., 0] = (ndc_x * t * aspect)[None, :]
        d_eye[..., 1] = (ndc_y * t)[:, None]
        d_eye[..., 2] = -1.0
        d = d_eye @ pose[:3, :3].T
        denom = d @ normal
        with np.errstate(divide="ignore", invalid="ignore"):
            s = ((point - eye) @ normal) / denom
        p = eye + s[..., None] * d
        hit = (s > 0) & np.isfinite(s)
        eye_depth = s  # d has z_eye = -1, so the ray parameter is the eye depth
        hit &= eye_depth >= camera.znear
        if camera.zfar is not None:
            hit &= eye_depth <= camera.zfar
        if bounds is not None:
            (x0, x1), (z0, z1) = bounds
            hit &= (p[..., 0] >= x0) & (p[..., 0] <= x1) & (p[..., 2] >= z0) & (p[..., 2] <= z1)
        rel = np.where(hit[..., None], p - np.asarray(uv_origin, np.float64), 0.0)
        uv = np.stack([rel @ np.asarray(uv_du, np.float64), rel @ np.asarray(uv_dv, np.float64)], axis=-1)
        colour = sample_bilinear(texture, uv.reshape(-1, 2)).reshape(len(ys), len(xs), 3)
        colour[~hit] = 0.0
        rows = r1 - r0
        truth[r0:r1] = colour.reshape(rows, k, width, k, 3).mean(axis=(1, 3))
        mask[r0:r1] = hit.reshape(rows, k, width, k).all(axis=(1, 3))
    return truth, mask


def rmse(image: np.ndarray, truth: np.ndarray, mask: np.ndarray) -> float:
    """Root mean square error over the masked pixels, all channels, in linear colour."""
    diff = np.asarray(image, np.float64)[mask] - truth[mask]
    return float(np.sqrt(np.mean(diff * diff)))
