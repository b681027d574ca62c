"""kernels.resolve.resolve_box against numpy: colour and coverage (alpha) are the box mean of each
k x k block (reshape-mean in float64), depth, normal and triangle id are one sample of the block
(never averaged), the same sample for all three, and the centre one when k is odd. The tent
resolve filters colour and coverage with the same weights."""
import numpy as np
import pytest

from renderer.kernels import resolve


def run(color_hi, depth_hi, normal_hi, id_hi, k, alpha_hi=None):
    H, W = depth_hi.shape[0] // k, depth_hi.shape[1] // k
    color = np.full((H, W, 3), np.nan, np.float32)
    depth = np.full((H, W), np.nan, np.float32)
    normal = np.full((H, W, 3), np.nan, np.float32)
    tid = np.full((H, W), -99, np.int32)
    alpha = np.full((H, W), np.nan, np.float32)
    with_alpha = alpha_hi is not None
    resolve.resolve_box(color_hi, depth_hi, normal_hi, id_hi,
                        alpha_hi if with_alpha else np.zeros((1, 1), np.float32), k, color, depth,
                        normal, tid, alpha, True, True, True, with_alpha)
    if not with_alpha:
        assert np.isnan(alpha).all()  # not asked for: left alone
        return color, depth, normal, tid
    return color, depth, normal, tid, alpha


def make(rng, H, W, k):
    kh, kw = H * k, W * k
    color_hi = rng.uniform(0, 10, size=(kh, kw, 3)).astype(np.float32)
    # Encode each sample's position in the block in depth, normal and id, to see which one is taken.
    sy, sx = np.meshgrid(np.arange(kh) % k, np.arange(kw) % k, indexing="ij")
    by, bx = np.meshgrid(np.arange(kh) // k, np.arange(kw) // k, indexing="ij")
    code = (by * W + bx) * k * k + sy * k + sx
    depth_hi = (code + 0.25).astype(np.float32)
    normal_hi = np.stack([code, -code, 2 * code], axis=-1).astype(np.float32)
    id_hi = code.astype(np.int32)
    return color_hi, depth_hi, normal_hi, id_hi


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_box_mean_and_single_sample(k):
    rng = np.random.default_rng(k)
    H, W = 5, 7  # non-square: swapped axes show
    color_hi, depth_hi, normal_hi, id_hi = make(rng, H, W, k)
    alpha_hi = rng.uniform(0, 1, size=depth_hi.shape).astype(np.float32)
    color, depth, normal, tid, alpha = run(color_hi, depth_hi, normal_hi, id_hi, k, alpha_hi)
    mean = color_hi.astype(np.float64).reshape(H, k, W, k, 3).mean(axis=(1, 3))
    # float32 output of a float64 mean: within one float32 rounding.
    np.testing.assert_allclose(color, mean, rtol=1.2e-7 * 2, atol=0)
    coverage = alpha_hi.astype(np.float64).reshape(H, k, W, k).mean(axis=(1, 3))
    np.testing.assert_allclose(alpha, coverage, rtol=1.2e-7 * 2, atol=0)
    assert run(color_hi, depth_hi, normal_hi, id_hi, k)[0] is not None  # without alpha too
    # Which sample of each block was taken (decoded from the id), and it is the same for all.
    block = (np.arange(H)[:, None] * W + np.arange(W)[None, :]) * k * k
    local = tid - block
    assert np.all((local >= 0) & (local < k * k))
    np.testing.assert_array_equal(depth, (tid + 0.25).astype(np.float32))
    np.testing.assert_array_equal(normal, np.stack([tid, -tid, 2 * tid], axis=-1).astype(np.float32))
    sy, sx = local // k, local % k
    if k % 2 == 1:
        assert np.all(sy == k // 2) and np.all(sx == k // 2)   # the centre sample
    else:
        # No centre sample: one of the central 2 x 2, the same for every pixel.
        assert np.all(np.isin(sy, (k // 2 - 1, k // 2))) and np.all(np.isin(sx, (k // 2 - 1, k // 2)))
        assert len(np.unique(local)) == 1


def test_background_and_partial_coverage():
    # A 2x2 block with one covered sample: colour is a quarter of it plus three quarters of the
    # background; depth / id come from one sample (here the covered one or the background).
    k = 2
    color_hi = np.zeros((2, 2, 3), np.float32)
    color_hi[:] = (0.2, 0.4, 0.6)            # background
    color_hi[1, 1] = (1.0, 1.0, 1.0)
    depth_hi = np.zeros((2, 2), np.float32)
    depth_hi[1, 1] = 3.0
    normal_hi = np.zeros((2, 2, 3), np.float32)
    normal_hi[1, 1] = (0, 0, 1)
    id_hi = np.full((2, 2), -1, np.int32)
    id_hi[1, 1] = 5
    color, depth, normal, tid = run(color_hi, depth_hi, normal_hi, id_hi, k)
    np.testing.assert_allclose(color[0, 0], [0.4, 0.55, 0.7], rtol=1e-6)
    assert (tid[0, 0], depth[0, 0]) in ((5, 3.0), (-1, 0.0))
    assert (tid[0, 0] == 5) == (normal[0, 0, 2] == 1.0)


def tent_reference(color_hi, k):
    """The tent resolve in float64 numpy: every output pixel's weights over all samples, from
    the distance of each sample position to the pixel centre in output pixels."""
    kh, kw, _ = color_hi.shape
    H, W = kh // k, kw // k
    sample_pos_y = (np.arange(kh) + 0.5) / k  # in output pixels
    sample_pos_x = (np.arange(kw) + 0.5) / k
    out = np.zeros((H, W, 3))
    for y in range(H):
        wy = np.maximum(0.0, 1.0 - np.abs(sample_pos_y - (y + 0.5)))
        for x in range(W):
            wx = np.maximum(0.0, 1.0 - np.abs(sample_pos_x - (x + 0.5)))
            w = wy[:, None] * wx[None, :]
            out[y, x] = (w[..., None] * color_hi).sum(axis=(0, 1)) / w.sum()
    return out


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_tent_resolve_matches_numpy(k):
    rng = np.random.default_rng(10 + k)
    H, W = 5, 7
    color_hi = rng.uniform(0, 10, size=(H * k, W * k, 3)).astype(np.float32)
    color = np.full((H, W, 3), np.nan, np.float32)
    alpha_hi = rng.uniform(0, 1, size=(H * k, W * k)).astype(np.float32)
    alpha = np.full((H, W), np.nan, np.float32)
    resolve.resolve_tent(color_hi, alpha_hi, k, resolve.tent_weights(k), color, alpha, True)
    np.testing.assert_allclose(color, tent_reference(color_hi.astype(np.float64), k), rtol=2e-6)
    alpha_as_colour = np.repeat(alpha_hi[..., None].astype(np.float64), 3, axis=2)
    np.testing.assert_allclose(alpha, tent_reference(alpha_as_colour, k)[..., 0], rtol=2e-6)
    if k == 1:  # sample t = -1, 0, 1: weights 0, 1, 0, the identity
        np.testing.assert_array_equal(color, color_hi)
    # A constant stays exactly that constant, at the border too (renormalised weights).
    const = np.full_like(color_hi, 0.375)
    untouched = np.full((H, W), np.nan, np.float32)
    resolve.resolve_tent(const, alpha_hi, k, resolve.tent_weights(k), color, untouched, False)
    np.testing.assert_array_equal(color, 0.375)
    assert np.isnan(untouched).all()


def test_tent_weights_sum_to_k_per_axis():
    # Each axis' weights over the three blocks sum to k: interior pixels need no renormalising.
    for k in range(1, 9):
        w = resolve.tent_weights(k)
        assert w.shape == (3 * k,)
        assert w.sum() == pytest.approx(k, rel=1e-12)
        assert np.all(w[k:2 * k] > 0)
