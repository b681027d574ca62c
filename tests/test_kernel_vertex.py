"""kernels.vertex.project_vertices against a float64 numpy matrix product.

The kernel computes in float32; each output is a sum of four float32 products, so its error
against the exact float64 product of the same float32 inputs is bounded by a few float32 ulps of
sum_k |m_rk x_k| (plus |m_r3|).
"""
import math

import numpy as np
from gl_matrices import perspective
from renderer.kernels import vertex

EPS32 = float(np.finfo(np.float32).eps)




def rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def run(rel, m):
    """Project float32 camera-relative points: the kernel takes float64 world positions and the
    eye; here world = rel + eye with an eye that makes the subtraction exact."""
    rel = np.ascontiguousarray(rel, dtype=np.float32)
    m = np.ascontiguousarray(m, dtype=np.float32).astype(np.float64)
    eye = np.array([1024.0, -512.0, 256.0])
    world = rel.astype(np.float64) + eye
    out = np.full((len(rel), 4), np.nan, np.float32)
    rel_out = np.full((len(rel), 3), np.nan, np.float32)
    vertex.project_vertices(world, eye, m, rel_out, out)
    np.testing.assert_array_equal(rel_out, (world - eye).astype(np.float32))
    return out


def reference(rel32, m32):
    """Exact (float64) product of the float32 inputs, and the bound on float32 rounding."""
    x = np.concatenate([rel32.astype(np.float64), np.ones((len(rel32), 1))], axis=1)
    m = m32.astype(np.float64)
    exact = x @ m.T
    scale = np.abs(x) @ np.abs(m).T
    return exact, 4 * EPS32 * scale + 1e-30


def test_general_matrix_matches_float64_product():
    # A dense matrix with a non-zero translation column and a non-trivial last row, so that a
    # transposed matrix, a dropped 4th column or a wrong output row order are all caught.
    rng = np.random.default_rng(1)
    m32 = rng.normal(size=(4, 4)).astype(np.float32)
    rel32 = (rng.normal(size=(1000, 3)) * 10.0 ** rng.uniform(-3, 3, size=(1000, 1))).astype(np.float32)
    got = run(rel32, m32)
    exact, tol = reference(rel32, m32)
    assert got.dtype == np.float32
    assert np.all(np.abs(got - exact) <= tol)
    # Not symmetric: the transposed matrix must give a clearly different answer.
    wrong, _ = reference(rel32, m32.T.copy())
    assert np.max(np.abs(wrong - exact)) > 1.0


def test_view_projection_gives_w_equal_minus_z_eye():
    rng = np.random.default_rng(2)
    rot = rotation(rng)  # world-to-camera rotation
    proj = perspective(math.radians(50), 1.5, 0.1, 100.0)
    vp = proj @ np.block([[rot, np.zeros((3, 1))], [np.zeros((1, 3)), np.ones((1, 1))]])
    rel64 = rng.uniform(-20, 20, size=(500, 3))
    rel32 = rel64.astype(np.float32)
    got = run(rel32, vp)
    exact, tol = reference(rel32, vp.astype(np.float32))
    assert np.all(np.abs(got - exact) <= tol)
    # Semantics: w = -z_eye, and NDC z is the OpenGL depth mapping of -z_eye.
    eye = rel32.astype(np.float64) @ rot.T
    np.testing.assert_allclose(got[:, 3], -eye[:, 2], rtol=1e-6, atol=1e-5)
    d = -eye[:, 2]
    front = d > 1.0
    ndc_z = got[front, 2].astype(np.float64) / got[front, 3]
    expected_z = (100.0 + 0.1) / (100.0 - 0.1) - 2.0 * 100.0 * 0.1 / ((100.0 - 0.1) * d[front])
    np.testing.assert_allclose(ndc_z, expected_z, atol=1e-5)


def test_every_vertex_written_with_parallel_loop():
    # More vertices than threads times any small chunk: every row must be written (the output
    # starts as NaN).
    rng = np.random.default_rng(3)
    rel32 = rng.uniform(-1, 1, size=(10007, 3)).astype(np.float32)
    m32 = np.eye(4, dtype=np.float32)
    m32[:3, 3] = (1.0, 2.0, 3.0)
    got = run(rel32, m32)
    assert np.all(np.isfinite(got))
    np.testing.assert_array_equal(got[:, :3], rel32 + np.float32([1.0, 2.0, 3.0]))
    np.testing.assert_array_equal(got[:, 3], np.ones(len(rel32), np.float32))


def test_empty_input():
    out = run(np.zeros((0, 3)), np.eye(4))
    assert out.shape == (0, 4)
