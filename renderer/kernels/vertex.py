"""Vertex stage: world positions -> camera-relative positions -> homogeneous clip space.

The eye position is subtracted in float64 before anything is rounded to float32, so precision
does not depend on how far the scene lies from the world origin.
"""
from .jit import kernel
from .work_queue import next_unit

VERTEX_CHUNK = 4096  # vertices per work unit


@kernel(nogil=True, parallel="passes")
def project_vertices(worker, counter, world_positions, eye, view_projection, rel_positions, clip):
    """Transform points to camera-relative and clip space, run by several workers at once
    (worker: the worker's number, counter: the (1,) int64 work queue they share, zero at the
    start; renderer/tile_threads.py).

    world_positions: (n, 3) float64; eye: (3,) float64 world position of the camera;
    view_projection: (4, 4) float64, projection @ world-to-camera rotation (no translation).
    rel_positions: (n, 3) float32 output, world position minus eye (shading space);
    clip: (n, 4) float64 output, (x, y, z, w) with w = -z_eye.
    """
    m = view_projection
    ex = eye[0]
    ey = eye[1]
    ez = eye[2]
    n = world_positions.shape[0]
    while True:
        chunk = next_unit(counter)
        if chunk * VERTEX_CHUNK >= n:
            break
        for i in range(chunk * VERTEX_CHUNK, min((chunk + 1) * VERTEX_CHUNK, n)):
            x = world_positions[i, 0] - ex
            y = world_positions[i, 1] - ey
            z = world_positions[i, 2] - ez
            rel_positions[i, 0] = x
            rel_positions[i, 1] = y
            rel_positions[i, 2] = z
            for r in range(4):
                clip[i, r] = m[r, 0] * x + m[r, 1] * y + m[r, 2] * z + m[r, 3]
