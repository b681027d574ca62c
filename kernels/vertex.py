"""Vertex stage: camera-relative positions -> homogeneous clip space.

The scene layer subtracts the eye position in float64 before handing positions over as float32,
so precision does not depend on how far the scene lies from the world origin.
"""
import numba as nb
import numpy as np


@nb.njit(parallel=True, cache=True, error_model="numpy")
def project_vertices(rel_positions, view_projection, clip):
    """Transform points to clip space.

    rel_positions: (n, 3) float32 world-space positions minus the eye position.
    view_projection: (4, 4) float32, projection @ world-to-camera rotation (no translation).
    clip: (n, 4) float32 output, (x, y, z, w) with w = -z_eye.
    """
    m = view_projection
    for i in nb.prange(rel_positions.shape[0]):
        x = rel_positions[i, 0]
        y = rel_positions[i, 1]
        z = rel_positions[i, 2]
        for r in range(4):
            clip[i, r] = m[r, 0] * x + m[r, 1] * y + m[r, 2] * z + m[r, 3]
