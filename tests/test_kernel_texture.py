"""kernels.texture_sample.sample_texture (nearest, bilinear; repeat, clamp, mirror) against a
numpy reference written from DESIGN.md §1: texel k spans [k, k + 1) in texel units, its centre
at k + 0.5; bilinear taps floor(u W - 0.5) and the next; rows are stored bottom-up (row 0 at
v = 0). Packed layout: texels (T, 3) float32, tex_info (t, 4) int64 = offset, width, height, wrap.
Mirror is GL's MIRRORED_REPEAT on texel indices: (size - 1) - mirror((i mod 2 size) - size) with
mirror(a) = a if a >= 0 else -(1 + a).
"""
import numpy as np
import pytest

from kernels import texture_sample as ts

REPEAT, CLAMP, MIRROR = 0, 1, 2
NEAREST, BILINEAR = 0, 1


def pack(images, wraps):
    """images: list of (H, W, 3) arrays with row 0 = v 0 (bottom). Returns texels, tex_info."""
    info = np.zeros((len(images), 4), np.int64)
    chunks = []
    offset = 0
    for t, (img, wrap) in enumerate(zip(images, wraps)):
        h, w, _ = img.shape
        info[t] = (offset, w, h, wrap)
        chunks.append(np.asarray(img, np.float32).reshape(-1, 3))
        offset += w * h
    return np.ascontiguousarray(np.concatenate(chunks)), info


def wrap_ref(i, size, mode):
    i = int(i)
    if mode == REPEAT:
        return i - size * int(np.floor(i / size))
    if mode == CLAMP:
        return min(max(i, 0), size - 1)
    a = (i % (2 * size)) - size
    mirrored = a if a >= 0 else -(1 + a)
    return (size - 1) - mirrored


def sample_ref(img, mode, u, v, filt):
    h, w, _ = img.shape
    img = img.astype(np.float64)
    if filt == NEAREST:
        return img[wrap_ref(np.floor(v * h), h, mode), wrap_ref(np.floor(u * w), w, mode)]
    x = u * w - 0.5
    y = v * h - 0.5
    i0 = int(np.floor(x))
    j0 = int(np.floor(y))
    ax = x - i0
    ay = y - j0
    out = np.zeros(3)
    for dj, wy in ((0, 1 - ay), (1, ay)):
        for di, wx in ((0, 1 - ax), (1, ax)):
            out += wx * wy * img[wrap_ref(j0 + dj, h, mode), wrap_ref(i0 + di, w, mode)]
    return out


def kernel_sample(texels, info, tex, u, v, filt):
    return np.array(ts.sample_texture(texels, info, tex, float(u), float(v), filt), np.float64)


SPECIAL = [-1.25, 0.5, 3.75, 1e4, -1e4 - 0.3, 0.0, 1.0, -0.0001]


@pytest.fixture(scope="module")
def packed():
    rng = np.random.default_rng(0)
    # Non-power-of-two, non-square: a swapped row / column index or a missing offset shows.
    a = rng.uniform(0, 1, size=(3, 5, 3)).astype(np.float32)
    b = rng.uniform(0, 1, size=(4, 7, 3)).astype(np.float32)
    return a, b


@pytest.mark.parametrize("mode", [REPEAT, CLAMP, MIRROR])
@pytest.mark.parametrize("filt", [NEAREST, BILINEAR])
def test_against_reference(packed, mode, filt):
    a, b = packed
    # Second texture has a different wrap mode, to show the per-texture mode is used.
    texels, info = pack([a, b], [(mode + 1) % 3, mode])
    rng = np.random.default_rng(10 * mode + filt)
    uv = [(u, v) for u in SPECIAL for v in SPECIAL]
    uv += [tuple(x) for x in rng.uniform(-3, 4, size=(300, 2))]
    for tex, img, m in ((0, a, (mode + 1) % 3), (1, b, mode)):
        for u, v in uv:
            got = kernel_sample(texels, info, tex, u, v, filt)
            ref = sample_ref(img, m, u, v, filt)
            np.testing.assert_allclose(got, ref, rtol=0, atol=1e-6, err_msg=f"tex {tex} u={u} v={v}")


def test_rows_are_bottom_up_and_texel_spans():
    # A 2 x 3 texture with distinct texels; texel (i, j) = (i, j, 0) with row j = 0 at v = 0.
    w, h = 3, 2
    img = np.zeros((h, w, 3), np.float32)
    for j in range(h):
        for i in range(w):
            img[j, i] = (i, j, 10 * j + i)
    texels, info = pack([img], [CLAMP])
    for j in range(h):
        for i in range(w):
            for fx in (0.0, 0.01, 0.5, 0.99):
                for fy in (0.0, 0.3, 0.999):
                    got = kernel_sample(texels, info, 0, (i + fx) / w, (j + fy) / h, NEAREST)
                    assert got.tolist() == [i, j, 10 * j + i], (i, j, fx, fy)
    # Small v is the bottom row (row 0), v near 1 the top one.
    assert kernel_sample(texels, info, 0, 0.1, 0.05, NEAREST)[1] == 0
    assert kernel_sample(texels, info, 0, 0.1, 0.95, NEAREST)[1] == 1


@pytest.mark.parametrize("w, h", [(4, 8), (5, 3), (7, 6)])
@pytest.mark.parametrize("mode", [REPEAT, CLAMP, MIRROR])
def test_bilinear_at_texel_centres_returns_the_texel(w, h, mode):
    rng = np.random.default_rng(w * h)
    img = rng.uniform(0, 1, size=(h, w, 3)).astype(np.float32)
    texels, info = pack([img], [mode])
    pow2 = (w & (w - 1)) == 0 and (h & (h - 1)) == 0
    for j in range(h):
        for i in range(w):
            got = kernel_sample(texels, info, 0, (i + 0.5) / w, (j + 0.5) / h, BILINEAR)
            if pow2:  # (k + 0.5) / W * W is exact
                assert got.tolist() == img[j, i].astype(np.float64).tolist()
            else:
                np.testing.assert_allclose(got, img[j, i], rtol=1e-12)


def test_bilinear_midpoint_and_edges():
    img = np.zeros((1, 4, 3), np.float32)
    img[0, :, 0] = (0.0, 1.0, 2.0, 3.0)
    for mode, left, right in ((REPEAT, 1.5, 1.5), (CLAMP, 0.0, 3.0), (MIRROR, 0.0, 3.0)):
        texels, info = pack([img], [mode])
        # Half way between the centres of texels 1 and 2.
        assert kernel_sample(texels, info, 0, 0.5, 0.5, BILINEAR)[0] == pytest.approx(1.5, abs=1e-12)
        # At u = 0 the taps are texels -1 and 0, equally weighted.
        assert kernel_sample(texels, info, 0, 0.0, 0.5, BILINEAR)[0] == pytest.approx(left, abs=1e-12)
        assert kernel_sample(texels, info, 0, 1.0, 0.5, BILINEAR)[0] == pytest.approx(right, abs=1e-12)


def test_large_repeat_counts_keep_sub_texel_precision():
    # u = 1e4 + f must sample like f: float64 coordinates keep the fraction.
    w = 64
    img = np.zeros((1, w, 3), np.float32)
    img[0, :, 0] = np.arange(w)
    texels, info = pack([img], [REPEAT])
    for f in (0.1, 0.37, 0.9):
        near = kernel_sample(texels, info, 0, 1e4 + f, 0.5, BILINEAR)[0]
        base = kernel_sample(texels, info, 0, f, 0.5, BILINEAR)[0]
        assert abs(near - base) < 1e-6 * w


@pytest.mark.parametrize("mode", [REPEAT, CLAMP, MIRROR])
def test_wrap_index(mode):
    for size in (1, 2, 5, 8):
        for i in range(-3 * size - 2, 3 * size + 3):
            assert ts.wrap_index(i, size, mode) == wrap_ref(i, size, mode), (i, size)
