"""kernels.vertex.project_vertices against a float64 numpy matrix product, on the dtypes
renderer/render.py passes: float64 world positions, eye and matrix, camera-relative positions in
the frame's precision (float32, or float64 for quality="reference"), and float64 clip space.

The eye is subtracted in float64 and clip space is computed from that float64 difference, so the
kernel and numpy differ only by the order of a four-term float64 sum: a few float64 ulps of
sum_k |m_rk x_k| (plus |m_r3|). Projecting the float32-rounded positions instead would be off
by ~1e-7 relative, far outside that.
"""
import math

import numpy as np
import pytest
from gl_matrices import perspective
from renderer.kernels import vertex
from renderer.tile_threads import run_workers  # the kernels run as worker threads

EPS64 = float(np.finfo(np.float64).eps)
EYE = np.array([1024.3, -512.7, 256.1])


def rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def run(world, m, rel_dtype=np.float32, eye=EYE):
    world = np.ascontiguousarray(world, dtype=np.float64)
    m = np.ascontiguousarray(m, dtype=np.float64)
    out = np.full((len(world), 4), np.nan, np.float64)
    rel_out = np.full((len(world), 3), np.nan, rel_dtype)
    run_workers(vertex.project_vertices, 2, world, np.asarray(eye, np.float64), m, rel_out, out)
    np.testing.assert_array_equal(rel_out, (world - eye).astype(rel_dtype))
    return out


def reference(world, m, eye=EYE):
    """float64 product of the float64 camera-relative points, and the bound on the difference
    between two float64 evaluations of it."""
    rel = np.asarray(world, np.float64) - eye
    x = np.concatenate([rel, np.ones((len(rel), 1))], axis=1)
    exact = x @ m.T
    scale = np.abs(x) @ np.abs(m).T
    return exact, 8 * EPS64 * scale + 1e-300


@pytest.mark.parametrize("rel_dtype", [np.float32, np.float64])
def test_general_matrix_matches_float64_product(rel_dtype):
    # A dense matrix with a non-zero translation column and a non-trivial last row, so that a
    # transposed matrix, a dropped 4th column or a wrong output row order are all caught.
    rng = np.random.default_rng(1)
    m = rng.normal(size=(4, 4))
    world = EYE + rng.normal(size=(1000, 3)) * 10.0 ** rng.uniform(-3, 3, size=(1000, 1))
    got = run(world, m, rel_dtype)
    exact, tol = reference(world, m)
    assert got.dtype == np.float64
    assert np.all(np.abs(got - exact) <= tol)
    # Projecting the float32-rounded relative positions would not be within the bound.
    rel32 = (world - EYE).astype(np.float32).astype(np.float64)
    rounded, _ = reference(rel32 + EYE, m)
    assert np.mean(np.abs(rounded - exact) > tol) > 0.5
    # Not symmetric: the transposed matrix must give a clearly different answer.
    wrong, _ = reference(world, m.T.copy())
    assert np.max(np.abs(wrong - exact)) > 1.0


def test_far_from_the_origin_keeps_float64_precision():
    # 1e7 from the origin, 1e-3 apart: the difference survives in clip space to float64 accuracy.
    rng = np.random.default_rng(4)
    eye = np.array([1.0e7, -3.0e7, 2.0e7]) + rng.uniform(-1, 1, 3)
    world = eye + rng.uniform(-1e-3, 1e-3, size=(200, 3)) + np.array([0.0, 0.0, -2.0])
    m = perspective(math.radians(60), 1.0, 0.1, 100.0)
    got = run(world, m, eye=eye)
    exact, tol = reference(world, m, eye=eye)
    assert np.all(np.abs(got - exact) <= tol)


def test_view_projection_gives_w_equal_minus_z_eye():
    rng = np.random.default_rng(2)
    rot = rotation(rng)  # world-to-camera rotation
    proj = perspective(math.radians(50), 1.5, 0.1, 100.0)
    vp = proj @ np.block([[rot, np.zeros((3, 1))], [np.zeros((1, 3)), np.ones((1, 1))]])
    world = EYE + rng.uniform(-20, 20, size=(500, 3))
    got = run(world, vp)
    exact, tol = reference(world, vp)
    assert np.all(np.abs(got - exact) <= tol)
    # Semantics: w = -z_eye, and NDC z is the OpenGL depth mapping of -z_eye.
    eye = (world - EYE) @ rot.T
    np.testing.assert_allclose(got[:, 3], -eye[:, 2], rtol=1e-13, atol=1e-13)
    d = -eye[:, 2]
    front = d > 1.0
    ndc_z = got[front, 2] / got[front, 3]
    expected_z = (100.0 + 0.1) / (100.0 - 0.1) - 2.0 * 100.0 * 0.1 / ((100.0 - 0.1) * d[front])
    np.testing.assert_allclose(ndc_z, expected_z, rtol=0, atol=1e-12)


def test_every_vertex_written_with_parallel_loop():
    # More vertices than threads times any small chunk: every row must be written (the output
    # starts as NaN).
    rng = np.random.default_rng(3)
    world = EYE + rng.uniform(-1, 1, size=(10007, 3))
    m = np.eye(4)
    m[:3, 3] = (1.0, 2.0, 3.0)
    got = run(world, m)
    assert np.all(np.isfinite(got))
    # 1 * x + 0 * y + 0 * z + t rounds once, as numpy's x + t does.
    np.testing.assert_array_equal(got[:, :3], (world - EYE) + np.array([1.0, 2.0, 3.0]))
    np.testing.assert_array_equal(got[:, 3], np.ones(len(world)))


def test_empty_input():
    out = run(np.zeros((0, 3)), np.eye(4))
    assert out.shape == (0, 4)
