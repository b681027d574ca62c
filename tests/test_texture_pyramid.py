"""renderer.texture_pyramid (GL level sizes, box filter by exact overlap), renderer.colorspace
(the sRGB transfer function) and the decoding done by renderer.texture.Texture, against
references written in this file and in tests/texture_reference.py.

The pyramid reference: an axis of n texels becomes m = max(1, n // 2); destination texel i
covers the source interval [i n / m, (i + 1) n / m). Repeating every source texel m times turns
that interval into the block [i n, (i + 1) n) of an axis n m long, so the box average is the
plain mean of each block of n: exact for odd sizes, no overlap weights to get wrong.
"""
import math

import numpy as np
import pytest

import texture_reference as ref
from renderer.colorspace import linear_to_srgb, srgb_to_linear
from renderer.texture import Texture
from renderer.texture_pyramid import build_pyramid, level_count, next_level, packed_texels

SIZES = [(1, 1), (1, 7), (7, 1), (5, 3), (3, 5), (6, 6), (13, 8), (8, 13), (256, 256), (2, 9), (31, 17)]


# ---------------------------------------------------------------------------------------------
# 7. the pyramid

def test_reference_box_reduce_by_hand():
    # n = 5 -> m = 2: texel 0 covers [0, 2.5), texel 1 covers [2.5, 5).
    row = np.array([1.0, 2.0, 4.0, 8.0, 16.0])[None, :, None]
    got = ref.box_reduce_axis(row, 1)[0, :, 0]
    assert got.tolist() == [(1 + 2 + 0.5 * 4) / 2.5, (0.5 * 4 + 8 + 16) / 2.5]
    # n = 3 -> m = 1: the mean. n = 1 stays.
    assert ref.box_reduce_axis(np.array([1.0, 2.0, 6.0])[:, None, None], 0)[:, 0, 0].tolist() == [3.0]
    assert ref.box_reduce_axis(np.array([[[7.0]]]), 0).tolist() == [[[7.0]]]


@pytest.mark.parametrize("w, h", SIZES)
def test_level_sizes_follow_gl(w, h):
    expected = ref.gl_level_sizes(w, h)
    # GL: floor(log2(max(w, h))) + 1 levels.
    assert len(expected) == math.floor(math.log2(max(w, h))) + 1
    assert level_count(w, h) == len(expected)
    pyr = build_pyramid(np.zeros((h, w, 3), np.float32))
    assert [(p.shape[1], p.shape[0]) for p in pyr] == expected
    assert all(p.dtype == np.float32 and p.shape[2] == 3 for p in pyr)


def test_level_sizes_written_out():
    assert ref.gl_level_sizes(1, 1) == [(1, 1)]
    assert ref.gl_level_sizes(1, 7) == [(1, 7), (1, 3), (1, 1)]
    assert ref.gl_level_sizes(5, 3) == [(5, 3), (2, 1), (1, 1)]
    assert ref.gl_level_sizes(6, 6) == [(6, 6), (3, 3), (1, 1)]
    assert ref.gl_level_sizes(13, 8) == [(13, 8), (6, 4), (3, 2), (1, 1)]
    assert len(ref.gl_level_sizes(256, 256)) == 9
    assert [level_count(*s) for s in ((1, 1), (1, 7), (5, 3), (6, 6), (13, 8), (256, 256))] == [1, 3, 3, 3, 4, 9]


@pytest.mark.parametrize("w, h", SIZES)
def test_each_level_is_the_box_average_of_the_one_below(w, h):
    rng = np.random.default_rng(w * 1000 + h)
    base = rng.uniform(0, 1, size=(h, w, 3)).astype(np.float32)
    pyr = build_pyramid(base)
    assert np.array_equal(pyr[0], base)
    for k in range(1, len(pyr)):
        below = pyr[k - 1].astype(np.float64)
        expected = ref.box_reduce_axis(ref.box_reduce_axis(below, 0), 1)
        np.testing.assert_allclose(pyr[k], expected, rtol=0, atol=1e-6, err_msg=f"{w}x{h} level {k}")
        np.testing.assert_allclose(next_level(pyr[k - 1]), expected, rtol=0, atol=1e-6)
    # And the whole chain from the base, in float64 throughout.
    for k, level in enumerate(ref.reference_pyramid(base)):
        np.testing.assert_allclose(pyr[k], level, rtol=0, atol=1e-6, err_msg=f"{w}x{h} level {k} chain")


def test_odd_sizes_do_not_shift_the_image():
    # A single bright column at the right edge of a 5-wide image must stay at the right
    # (texel 1 of 2 gets 1 / 2.5 of it, texel 0 nothing); a 2:1 average that drops the
    # last column would lose it.
    img = np.zeros((1, 5, 3), np.float32)
    img[0, 4] = 1.0
    level1 = next_level(img)
    np.testing.assert_allclose(level1[0, :, 0], [0.0, 0.4], atol=1e-7)


@pytest.mark.parametrize("w, h", SIZES)
def test_constant_stays_constant_and_the_mean_is_preserved(w, h):
    const = np.empty((h, w, 3), np.float32)
    const[:] = (0.2, 0.55, 0.9)
    for level in build_pyramid(const):
        np.testing.assert_allclose(level, np.broadcast_to(const[:1, :1], level.shape), rtol=0, atol=1e-6)
    rng = np.random.default_rng(w + 31 * h)
    base = rng.uniform(0, 1, size=(h, w, 3)).astype(np.float32)
    mean = base.astype(np.float64).mean(axis=(0, 1))
    for k, level in enumerate(build_pyramid(base)):
        np.testing.assert_allclose(level.astype(np.float64).mean(axis=(0, 1)), mean, rtol=0, atol=1e-6,
                                   err_msg=f"{w}x{h} level {k}")


def test_texture_pyramid_method():
    rng = np.random.default_rng(3)
    img = rng.uniform(0, 1, size=(13, 8, 3)).astype(np.float32)
    tex = Texture(img)
    assert tex.level_count == 4 and not tex.has_pyramid
    pyr = tex.pyramid()
    assert tex.has_pyramid and len(pyr) == 4
    for a, b in zip(pyr, build_pyramid(tex.texels)):
        assert np.array_equal(a, b)
    assert tex.pyramid() is pyr  # built once


# ---------------------------------------------------------------------------------------------
# 8. sRGB

def srgb_decode(c):
    """IEC 61966-2-1, written out."""
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def srgb_encode(x):
    return 12.92 * x if x <= 0.0031308 else 1.055 * x ** (1 / 2.4) - 0.055


def test_srgb_formula_values():
    for c in (0.0, 0.04045, 0.0031308, 0.5, 1.0, 0.2, 0.9):
        assert float(srgb_to_linear(c)) == pytest.approx(srgb_decode(c), rel=1e-15, abs=0)
        assert float(linear_to_srgb(c)) == pytest.approx(srgb_encode(c), rel=1e-15, abs=0)
    # Known values.
    assert float(srgb_to_linear(0.0)) == 0.0 and float(srgb_to_linear(1.0)) == pytest.approx(1.0, abs=1e-15)
    assert float(linear_to_srgb(0.0)) == 0.0 and float(linear_to_srgb(1.0)) == pytest.approx(1.0, abs=1e-15)
    assert float(srgb_to_linear(0.04045)) == pytest.approx(0.04045 / 12.92, rel=1e-15)  # linear segment
    assert float(linear_to_srgb(0.0031308)) == pytest.approx(0.0031308 * 12.92, rel=1e-15)
    assert float(srgb_to_linear(0.5)) == pytest.approx(0.214041140482232, rel=1e-12)
    assert float(linear_to_srgb(0.5)) == pytest.approx(0.735356983052449, rel=1e-12)
    # Arrays of any shape, both branches at once; linear_to_srgb clips to [0, 1].
    c = np.array([[0.0, 0.01], [0.5, 1.0]])
    assert srgb_to_linear(c).shape == (2, 2)
    np.testing.assert_allclose(srgb_to_linear(c), [[srgb_decode(x) for x in r] for r in c.tolist()], rtol=1e-15)
    assert linear_to_srgb(np.array([-1.0, 2.0])).tolist() == [0.0, pytest.approx(1.0, abs=1e-15)]


def test_srgb_8bit_round_trip_is_exact():
    codes = np.arange(256)
    lin = srgb_to_linear(codes / 255.0)
    assert np.all(np.diff(lin) > 0)
    assert np.array_equal(np.round(linear_to_srgb(lin) * 255.0).astype(int), codes)
    # Also through the float32 texels a Texture stores.
    lin32 = lin.astype(np.float32).astype(np.float64)
    assert np.array_equal(np.round(linear_to_srgb(lin32) * 255.0).astype(int), codes)
    for k in codes:
        assert round(srgb_encode(srgb_decode(k / 255.0)) * 255.0) == k


# ---------------------------------------------------------------------------------------------
# Texture decoding

def test_texture_uint8_is_srgb_decoded_and_flipped_bottom_up():
    rng = np.random.default_rng(8)
    img = rng.integers(0, 256, size=(5, 7, 3), dtype=np.uint8)
    tex = Texture(img)
    assert tex.texels.shape == (5, 7, 3) and tex.texels.dtype == np.float32
    assert (tex.width, tex.height) == (7, 5)
    expected = np.vectorize(srgb_decode)(img[::-1].astype(np.float64) / 255.0)  # row 0 = bottom
    np.testing.assert_allclose(tex.texels, expected, rtol=1e-6, atol=1e-9)
    # Every code value.
    ramp = np.arange(256, dtype=np.uint8).reshape(1, 256, 1).repeat(3, axis=2)
    np.testing.assert_allclose(Texture(ramp).texels[0, :, 0],
                               [srgb_decode(k / 255.0) for k in range(256)], rtol=1e-6, atol=1e-9)


def test_texture_linear_colorspace_and_16_bit():
    rng = np.random.default_rng(9)
    img = rng.integers(0, 256, size=(4, 3, 3), dtype=np.uint8)
    np.testing.assert_allclose(Texture(img, colorspace="linear").texels, img[::-1] / 255.0, rtol=1e-6)
    img16 = rng.integers(0, 65536, size=(4, 3, 3), dtype=np.uint16)
    np.testing.assert_allclose(Texture(img16, colorspace="linear").texels, img16[::-1] / 65535.0, rtol=1e-6)
    np.testing.assert_allclose(Texture(img16).texels,
                               np.vectorize(srgb_decode)(img16[::-1] / 65535.0), rtol=1e-6, atol=1e-9)
    assert Texture(np.full((1, 1, 3), 65535, np.uint16)).texels.tolist() == [[[1.0, 1.0, 1.0]]]


def test_texture_float_images_are_linear():
    rng = np.random.default_rng(10)
    img = rng.uniform(0, 4, size=(3, 6, 3))  # HDR values above 1 kept as they are
    for cs in ("srgb", "linear"):
        tex = Texture(img, colorspace=cs)
        np.testing.assert_array_equal(tex.texels, img[::-1].astype(np.float32))


def test_texture_gray_and_alpha():
    gray = np.array([[0, 255], [128, 64]], np.uint8)
    tex = Texture(gray)
    assert tex.texels.shape == (2, 2, 3)
    for c in range(3):
        np.testing.assert_allclose(tex.texels[:, :, c], np.vectorize(srgb_decode)(gray[::-1] / 255.0), rtol=1e-6)
    rgba = np.zeros((2, 2, 4), np.uint8)
    rgba[..., :3] = 128
    rgba[..., 3] = [[0, 128], [255, 51]]
    tex = Texture(rgba)
    np.testing.assert_allclose(tex.texels, srgb_decode(128 / 255.0), rtol=1e-6)
    np.testing.assert_allclose(tex.alpha, rgba[::-1, :, 3] / 255.0, rtol=1e-6)  # alpha stays linear


def test_levels_are_views_of_one_packed_array_in_kernel_order():
    """build_pyramid packs every level, base first, into one (texels, 3) array, so that a
    frame drawing one mipmapped texture reads it without a copy."""
    base = np.random.default_rng(5).random((12, 20, 3)).astype(np.float32)
    pyr = build_pyramid(base)
    packed = packed_texels(pyr)
    assert packed is not None and packed.shape == (sum(l.shape[0] * l.shape[1] for l in pyr), 3)
    offset = 0
    for level in pyr:
        h, w = level.shape[:2]
        assert np.array_equal(packed[offset:offset + h * w], level.reshape(-1, 3))
        offset += h * w
    assert np.array_equal(pyr[0], base)
    assert packed_texels([np.zeros((2, 2, 3), np.float32)]) is None  # not a packed pyramid


def test_row_blocks_give_the_same_levels_as_one_block(monkeypatch):
    """Averaging a block of rows at a time is bit-identical to averaging the whole level."""
    import renderer.texture_pyramid as tp

    base = np.random.default_rng(6).random((75, 33, 3)).astype(np.float32)  # odd sides too
    monkeypatch.setattr(tp, "ROW_BLOCK", 4)
    blocked = [level.copy() for level in build_pyramid(base)]
    monkeypatch.setattr(tp, "ROW_BLOCK", 1 << 20)
    whole = build_pyramid(base)
    for a, b in zip(blocked, whole):
        assert np.array_equal(a, b)
