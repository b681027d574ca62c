"""kernels.texture_sample.sample_texture against the independent float64 references of
tests/texture_reference.py, written from docs/conventions.md and the GL / EXT / VK specifications:
texel k spans [k, k + 1) in texel units, its centre at k + 0.5; bilinear taps floor(u W - 0.5)
and the next; rows are stored bottom-up (row 0 at v = 0); mirror is GL's MIRRORED_REPEAT;
rho = max(|d(uv)/dx|, |d(uv)/dy|) in texels, lambda = clamp(log2 rho + bias, min, max);
anisotropic: N = min(ceil(Pmax / Pmin), max_aniso) probes along the major axis at
lambda = log2(Pmax / N); EWA: the Gaussian of the kernel's docstring.

Packed layout (renderer/kernels/texture_sample.py): texels (T, 3) float32, levels (L, 3) int64
(offset, width, height), tex_info (t, 6) int64 (first, levels, full levels, wrap_s, wrap_t,
filter), tex_lod (t, 3) float64 (bias, min, max). The tests pack textures themselves.
"""
import math
import os
import subprocess
import sys
from fractions import Fraction

import numpy as np
import pytest

import texture_reference as ref
from renderer.kernels import texture_sample as ts
from renderer.texture_pyramid import build_pyramid
from texture_reference import (ANISOTROPIC, BICUBIC, BILINEAR, CLAMP, EWA, MIRROR, NEAREST,
                               REPEAT, TRILINEAR, WRAPS)

WRAP_PAIRS = [(s, t) for s in WRAPS for t in WRAPS]
NO_LOD = (0.0, 0.0, 1000.0)
ANISO = 16.0  # the renderer passes a float


def test_constants_match_the_layout_the_tests_assume():
    assert (ts.WRAP_REPEAT, ts.WRAP_CLAMP, ts.WRAP_MIRROR) == (REPEAT, CLAMP, MIRROR)
    assert (ts.FILTER_NEAREST, ts.FILTER_BILINEAR, ts.FILTER_BICUBIC, ts.FILTER_TRILINEAR,
            ts.FILTER_ANISOTROPIC, ts.FILTER_EWA) == (0, 1, 2, 3, 4, 5)
    assert (ts.TI_FIRST, ts.TI_LEVELS, ts.TI_FULL_LEVELS, ts.TI_WRAP_S, ts.TI_WRAP_T,
            ts.TI_FILTER, ts.TEX_INFO_FIELDS) == (0, 1, 2, 3, 4, 5, 6)
    assert (ts.TL_BIAS, ts.TL_MIN, ts.TL_MAX) == (0, 1, 2)


# ---------------------------------------------------------------------------------------------
# helpers

def sample(packed, tex, u, v, d=(0.0, 0.0, 0.0, 0.0), max_aniso=ANISO):
    """(rgb float64 array, wants_pyramid) from the kernel."""
    texels, levels, info, lod = packed
    r, g, b, wants = ts.sample_texture(texels, levels, info, lod, int(tex), float(u), float(v),
                                       float(d[0]), float(d[1]), float(d[2]), float(d[3]),
                                       float(max_aniso))
    return np.array([r, g, b], np.float64), bool(wants)


def kernel_rgb(packed, tex, u, v, d=(0.0, 0.0, 0.0, 0.0), max_aniso=ANISO):
    return sample(packed, tex, u, v, d, max_aniso)[0]


def close(got, expected, msg="", rtol=1e-6, atol=1e-7):
    np.testing.assert_allclose(got, expected, rtol=rtol, atol=atol, err_msg=msg)


def one(img, ws, wt, filt, levels=None, full=None, lod=NO_LOD):
    """Pack one texture (its base, or the given list of levels)."""
    lv = levels if levels is not None else [img]
    return ref.pack([dict(levels=lv, wrap_s=ws, wrap_t=wt, filter=filt,
                          full=full if full is not None else len(lv), lod=lod)])


def random_image(h, w, seed):
    return np.random.default_rng(seed).uniform(0, 1, size=(h, w, 3)).astype(np.float32)


def pyramid_of(img):
    return [np.asarray(level, np.float32) for level in build_pyramid(img)]


# ---------------------------------------------------------------------------------------------
# 1. wrap modes, nearest and bilinear, S and T separately

COORDS = [-1.25, 0.5, 3.75, 0.0, 1.0, -1.0, -0.0001, 0.9999,
          1e4 + 0.3, 1e4 + 0.7, -1e4 - 0.3, 10001.3, 1e4 + 0.15, -12345.625]
# (No coordinate whose float product u * W rounds onto a texel boundary: there, nearest is
# decided by the last bit of u * W, which no float64 kernel can get "exactly right".)


@pytest.fixture(scope="module")
def two_textures():
    # Non-square, non-power-of-two, different sizes: a swapped axis, a wrong offset, or a
    # wrap mode taken from the wrong axis or texture shows.
    return random_image(3, 5, 1), random_image(4, 7, 2)


@pytest.mark.parametrize("filt", [NEAREST, BILINEAR])
@pytest.mark.parametrize("ws, wt", WRAP_PAIRS)
def test_wrap_modes_against_reference(two_textures, ws, wt, filt):
    a, b = two_textures
    # The first texture uses the swapped pair, so per-texture wrap fields are exercised too.
    packed = ref.pack([dict(levels=[a], wrap_s=wt, wrap_t=ws, filter=filt),
                       dict(levels=[b], wrap_s=ws, wrap_t=wt, filter=filt)])
    refs = {NEAREST: ref.nearest, BILINEAR: ref.bilinear}[filt]
    rng = np.random.default_rng(10 * ws + 3 * wt + filt)
    uv = [(u, v) for u in COORDS for v in COORDS]
    uv += [tuple(x) for x in rng.uniform(-3, 4, size=(150, 2))]
    for tex, img, s, t in ((0, a, wt, ws), (1, b, ws, wt)):
        for u, v in uv:
            close(kernel_rgb(packed, tex, u, v), refs(img, s, t, u, v),
                  f"tex {tex} wrap {s},{t} u={u!r} v={v!r}")


def test_wrap_s_and_t_are_independent():
    # A 4 x 4 texture whose red channel is the column index and green the row index.
    w = h = 4
    img = np.zeros((h, w, 3), np.float32)
    img[:, :, 0] = np.arange(w)[None, :]
    img[:, :, 1] = np.arange(h)[:, None]
    # u = -0.1 (x = -0.4, texel -1), v = 1.1 (y = 4.4, texel 4):
    expect_col = {REPEAT: 3, CLAMP: 0, MIRROR: 0}
    expect_row = {REPEAT: 0, CLAMP: 3, MIRROR: 3}
    for ws, wt in WRAP_PAIRS:
        got = kernel_rgb(one(img, ws, wt, NEAREST), 0, -0.1, 1.1)
        assert got[:2].tolist() == [expect_col[ws], expect_row[wt]], (ws, wt)
    # Mirror vs clamp differ one texel further: u = -0.3 (texel -2 -> mirror 1, clamp 0).
    assert kernel_rgb(one(img, MIRROR, CLAMP, NEAREST), 0, -0.3, -0.3)[:2].tolist() == [1, 0]
    assert kernel_rgb(one(img, CLAMP, MIRROR, NEAREST), 0, -0.3, -0.3)[:2].tolist() == [0, 1]


@pytest.mark.parametrize("filt", [NEAREST, BILINEAR])
def test_large_repeat_counts_sample_like_the_reduced_coordinate(filt):
    w, h = 7, 3
    img = random_image(h, w, 3)
    refs = {NEAREST: ref.nearest, BILINEAR: ref.bilinear}[filt]
    for base, f in ((1e4, 0.3), (1e4, 0.05), (-1e4, 0.3), (1e4, 1.0 / 7.0 + 0.01), (2.0 ** 30, 0.6)):
        u = base + f
        # The exact fractional part of the float u (exactly representable: fewer bits).
        exact = Fraction(u)
        frac = float(exact - math.floor(exact))
        for ws in (REPEAT, MIRROR):
            packed = one(img, ws, CLAMP, filt)
            got = kernel_rgb(packed, 0, u, 0.4)
            close(got, refs(img, ws, CLAMP, u, 0.4), f"u={u!r} wrap {ws}")
            # repeat has period 1 in u; mirror has period 2 and reflects odd periods.
            reduced = frac if (ws == REPEAT or math.floor(exact) % 2 == 0) else 1.0 - frac
            close(got, kernel_rgb(packed, 0, reduced, 0.4), f"u={u!r} wrap {ws} vs {reduced!r}",
                  rtol=1e-9, atol=1e-9)
        # Same along v.
        packed = one(img[:, :3].copy(), CLAMP, REPEAT, filt)
        close(kernel_rgb(packed, 0, 0.6, u), kernel_rgb(packed, 0, 0.6, frac), f"v={u!r}",
              rtol=1e-9, atol=1e-9)


def test_rows_are_bottom_up_and_texel_spans():
    # A 3 x 2 texture with distinct texels; texel (i, j) = (i, j, 10 j + i), row 0 at v = 0.
    w, h = 3, 2
    img = np.zeros((h, w, 3), np.float32)
    for j in range(h):
        for i in range(w):
            img[j, i] = (i, j, 10 * j + i)
    packed = one(img, CLAMP, CLAMP, NEAREST)
    for j in range(h):
        for i in range(w):
            for fx in (0.0, 0.01, 0.5, 0.99):
                for fy in (0.0, 0.3, 0.999):
                    got = kernel_rgb(packed, 0, (i + fx) / w, (j + fy) / h)
                    assert got.tolist() == [i, j, 10 * j + i], (i, j, fx, fy)
    assert kernel_rgb(packed, 0, 0.1, 0.05)[1] == 0
    assert kernel_rgb(packed, 0, 0.1, 0.95)[1] == 1


@pytest.mark.parametrize("w, h", [(4, 8), (5, 3), (7, 6)])
@pytest.mark.parametrize("mode", WRAPS)
def test_bilinear_at_texel_centres_returns_the_texel(w, h, mode):
    img = random_image(h, w, w * h)
    packed = one(img, mode, mode, BILINEAR)
    pow2 = (w & (w - 1)) == 0 and (h & (h - 1)) == 0
    for j in range(h):
        for i in range(w):
            got = kernel_rgb(packed, 0, (i + 0.5) / w, (j + 0.5) / h)
            if pow2:  # (k + 0.5) / W * W is exact
                assert got.tolist() == img[j, i].astype(np.float64).tolist()
            else:
                close(got, img[j, i], rtol=1e-12, atol=0)


def test_bilinear_midpoint_and_edges():
    img = np.zeros((1, 4, 3), np.float32)
    img[0, :, 0] = (0.0, 1.0, 2.0, 3.0)
    for mode, left, right in ((REPEAT, 1.5, 1.5), (CLAMP, 0.0, 3.0), (MIRROR, 0.0, 3.0)):
        packed = one(img, mode, mode, BILINEAR)
        assert kernel_rgb(packed, 0, 0.5, 0.5)[0] == pytest.approx(1.5, abs=1e-12)
        # At u = 0 the taps are texels -1 and 0, equally weighted.
        assert kernel_rgb(packed, 0, 0.0, 0.5)[0] == pytest.approx(left, abs=1e-12)
        assert kernel_rgb(packed, 0, 1.0, 0.5)[0] == pytest.approx(right, abs=1e-12)


@pytest.mark.parametrize("mode", WRAPS)
def test_wrap_index(mode):
    for size in (1, 2, 5, 8):
        for i in range(-3 * size - 2, 3 * size + 3):
            assert ts.wrap_index(i, size, mode) == ref.wrap_ref(i, size, mode), (i, size)


# ---------------------------------------------------------------------------------------------
# 2. bicubic (Catmull-Rom)

@pytest.mark.parametrize("ws, wt", WRAP_PAIRS)
def test_bicubic_against_reference(ws, wt):
    rng = np.random.default_rng(100 + 3 * ws + wt)
    for h, w in ((5, 6), (3, 7), (1, 2), (2, 1), (8, 4)):
        img = random_image(h, w, h * 10 + w)
        packed = one(img, ws, wt, BICUBIC)
        uv = [tuple(x) for x in rng.uniform(-2, 3, size=(60, 2))]
        uv += [(-1.25, 3.75), (3.75, -1.25), (0.5, 0.5), (1e4 + 0.3, -1e4 - 0.55)]
        for u, v in uv:
            close(kernel_rgb(packed, 0, u, v), ref.bicubic(img, ws, wt, u, v),
                  f"{w}x{h} wrap {ws},{wt} u={u!r} v={v!r}")


def test_bicubic_reference_is_catmull_rom():
    # Sanity of the reference itself: Catmull-Rom weights at t = 0.25 (a textbook value).
    t = 0.25
    weights = [ref.catmull_rom_kernel(t + 1), ref.catmull_rom_kernel(t),
               ref.catmull_rom_kernel(1 - t), ref.catmull_rom_kernel(2 - t)]
    expected = [-0.0703125, 0.8671875, 0.2265625, -0.0234375]
    assert weights == expected
    assert sum(weights) == 1.0


@pytest.mark.parametrize("mode", WRAPS)
def test_bicubic_interpolates_texel_centres(mode):
    w, h = 8, 4  # powers of two: (k + 0.5) / n * n is exact, the weights are exactly 0, 1, 0, 0
    img = random_image(h, w, 7)
    packed = one(img, mode, mode, BICUBIC)
    for j in range(h):
        for i in range(w):
            got = kernel_rgb(packed, 0, (i + 0.5) / w, (j + 0.5) / h)
            assert got.tolist() == img[j, i].astype(np.float64).tolist(), (i, j)


def test_bicubic_reproduces_a_linear_ramp():
    # texel (i, j) = a + b (i + 0.5) + c (j + 0.5): Catmull-Rom reproduces affine functions
    # wherever all 16 taps are real texels (texel-space x in [1.5, w - 1.5)).
    w, h = 12, 9
    i = np.arange(w) + 0.5
    j = np.arange(h) + 0.5
    img = np.zeros((h, w, 3), np.float32)
    img[:, :, 0] = 0.25 + 0.0625 * i[None, :] + 0.03125 * j[:, None]  # exact in float32
    img[:, :, 1] = 0.5 - 0.03125 * i[None, :]
    img[:, :, 2] = 0.125 * j[:, None]

    def ramp(x, y):
        return np.array([0.25 + 0.0625 * x + 0.03125 * y, 0.5 - 0.03125 * x, 0.125 * y])

    rng = np.random.default_rng(5)
    interior = np.column_stack([rng.uniform(1.5 / w, (w - 1.5) / w, 80),
                                rng.uniform(1.5 / h, (h - 1.5) / h, 80)])
    for mode in WRAPS:
        packed = one(img, mode, mode, BICUBIC)
        for u, v in interior:
            close(kernel_rgb(packed, 0, u, v), ramp(u * w, v * h), f"mode {mode} u={u} v={v}",
                  rtol=1e-9, atol=1e-9)
    # Repeat: every period is the same ramp (shift by whole periods, also far away).
    packed = one(img, REPEAT, REPEAT, BICUBIC)
    for u, v in interior[:20]:
        for k in (-3, 5, 1000):
            close(kernel_rgb(packed, 0, u + k, v - k), ramp(u * w, v * h), f"repeat u={u}+{k}",
                  rtol=1e-8, atol=1e-8)
    # Mirror: the odd periods are the ramp reflected, u -> 2 - u.
    packed = one(img, MIRROR, MIRROR, BICUBIC)
    for u, v in interior[:20]:
        close(kernel_rgb(packed, 0, 2.0 - u, 4.0 + v), ramp(u * w, v * h), f"mirror u={u}",
              rtol=1e-8, atol=1e-8)


def test_bicubic_overshoots_like_catmull_rom():
    # A step: Catmull-Rom rings (its negative lobes), which bilinear never does.
    img = np.zeros((1, 8, 3), np.float32)
    img[0, 4:] = 1.0
    packed = one(img, CLAMP, CLAMP, BICUBIC)
    u = (3.5 + 1.25) / 8  # a quarter of the way past texel 4's centre
    got = kernel_rgb(packed, 0, u, 0.5)[0]
    assert got == pytest.approx(1.0 + 0.0703125, abs=1e-12)  # minus the tap-3 lobe


# ---------------------------------------------------------------------------------------------
# 3. trilinear

@pytest.fixture(scope="module")
def mip32x16():
    base = random_image(16, 32, 11)
    return base, pyramid_of(base)


def test_trilinear_integer_lambda_is_bilinear_on_that_level(mip32x16):
    base, pyr = mip32x16
    H, W = base.shape[:2]
    assert [p.shape[:2] for p in pyr] == [(16, 32), (8, 16), (4, 8), (2, 4), (1, 2), (1, 1)]
    for ws, wt in ((REPEAT, CLAMP), (MIRROR, REPEAT), (CLAMP, MIRROR)):
        packed = one(base, ws, wt, TRILINEAR, levels=pyr)
        for level, rho in ((1, 2.0), (2, 4.0), (3, 8.0)):
            derivs = [(rho / W, 0.0, 0.0, rho / H),        # isotropic
                      (rho / W, 0.0, 0.0, 0.5 / H),        # x is the larger axis
                      (0.0, 0.0, 0.0, rho / H),            # y only
                      (0.0, rho / H, rho / W, 0.0)]        # swapped: u changes along y
            for d in derivs:
                for u, v in ((0.3, 0.7), (-0.21, 1.6), (0.9, 0.05)):
                    close(kernel_rgb(packed, 0, u, v, d), ref.bilinear(pyr[level], ws, wt, u, v),
                          f"level {level} d={d} u={u} v={v}")


def test_trilinear_heights_are_the_first_channel_at_three_points(mip32x16):
    """A bump map's lookups (renderer/kernels/surface_detail.py): trilinear_heights gives the
    first channel of the trilinear blend of two levels at (u, v), (u + du, v) and (u, v + dv),
    against the float64 reference; f = 0 reads one level."""
    base, pyr = mip32x16
    H, W = base.shape[:2]
    for ws, wt in ((REPEAT, CLAMP), (MIRROR, REPEAT), (CLAMP, MIRROR)):
        texels, levels, _, _ = one(base, ws, wt, TRILINEAR, levels=pyr)
        for level, f in ((0, 0.0), (1, 0.37), (2, 0.91), (4, 0.5), (5, 0.0)):
            for u, v in ((0.3, 0.7), (-0.21, 1.6), (0.999, 0.05)):
                du, dv = 1.0 / W, 1.0 / H
                got = ts.trilinear_heights(texels, levels, level, f, ws, wt, u, v, du, dv)
                lam = math.log2(1.0 + f) + level  # the reference's weight 2^(lam - d) - 1 = f
                expected = [ref.trilinear_at(pyr, ws, wt, pu, pv, lam)[0]
                            for pu, pv in ((u, v), (u + du, v), (u, v + dv))]
                close(np.array(got), np.array(expected), f"level {level} f={f} u={u} v={v}")


def test_trilinear_rotated_footprint_uses_its_length(mip32x16):
    base, pyr = mip32x16
    H, W = base.shape[:2]
    packed = one(base, REPEAT, REPEAT, TRILINEAR, levels=pyr)
    for angle in (0.3, 1.1, 2.5):
        for rho in (2.0, 4.0, 8.0):  # integer lambda: the fractional blend is tested apart
            d = (rho * math.cos(angle) / W, rho * math.sin(angle) / H, 0.0, 0.5 / H)
            u, v = 0.37, 0.61
            lam = math.log2(rho)
            lo = math.floor(lam)
            f = 2.0 ** lam / 2.0 ** lo - 1.0
            expected = ((1 - f) * ref.bilinear(pyr[lo], REPEAT, REPEAT, u, v)
                        + f * ref.bilinear(pyr[lo + 1], REPEAT, REPEAT, u, v))
            close(kernel_rgb(packed, 0, u, v, d), expected, f"angle {angle} rho {rho}")


def test_trilinear_fractional_lambda_blends_linearly_in_the_footprint(mip32x16):
    # Between levels lo and lo + 1 the weight is linear in rho (2^lo -> 0, 2^(lo+1) -> 1), so
    # that the blend's box width equals the footprint; e.g. rho = 3 gives 0.5 on level 2.
    base, pyr = mip32x16
    H, W = base.shape[:2]
    packed = one(base, REPEAT, REPEAT, TRILINEAR, levels=pyr)
    for rho in (1.25, 2.5, 3.0, 6.0, 15.9, 24.0):
        lam = math.log2(rho)
        d = (rho / W, 0.0, 0.0, rho / H)
        lo = math.floor(lam)
        f = (rho - 2 ** lo) / 2 ** lo
        for u, v in ((0.3, 0.7), (0.55, -0.4)):
            expected = ((1 - f) * ref.bilinear(pyr[lo], REPEAT, REPEAT, u, v)
                        + f * ref.bilinear(pyr[lo + 1], REPEAT, REPEAT, u, v))
            close(kernel_rgb(packed, 0, u, v, d), expected, f"lambda {lam}")


def test_trilinear_magnification_and_beyond_the_top(mip32x16):
    base, pyr = mip32x16
    H, W = base.shape[:2]
    packed = one(base, CLAMP, REPEAT, TRILINEAR, levels=pyr)
    mean = base.astype(np.float64).mean(axis=(0, 1))
    for u, v in ((0.3, 0.7), (0.01, 0.99)):
        bil = ref.bilinear(base, CLAMP, REPEAT, u, v)
        for rho in (0.0, 1e-3, 0.5, 1.0):  # lambda <= 0
            close(kernel_rgb(packed, 0, u, v, (rho / W, 0.0, 0.0, rho / H)), bil, f"rho {rho}")
        for rho in (32.0, 100.0, 1e6, 1e12):  # lambda >= top (5): the 1 x 1 level, the mean
            got = kernel_rgb(packed, 0, u, v, (rho / W, 0.0, 0.0, rho / H))
            close(got, pyr[-1][0, 0], f"rho {rho}")
            close(got, mean, f"rho {rho} vs mean", rtol=1e-5)


@pytest.mark.parametrize("lod, rho, expected_lambda", [
    ((-1.0, 0.0, 1000.0), 4.0, 1.0),     # bias
    pytest.param((0.5, 0.0, 1000.0), 4.0, 2.5),
    ((1.0, 0.0, 1000.0), 1.0, 1.0),      # bias turns magnification into minification
    ((-3.0, -1000.0, 1000.0), 4.0, -1.0),
    ((0.0, 3.0, 1000.0), 4.0, 3.0),      # min lod
    ((0.0, 3.0, 1000.0), 0.0, 3.0),      # no footprint at all still obeys min lod
    ((0.0, 0.0, 1.0), 8.0, 1.0),         # max lod
    pytest.param((0.0, 0.0, 0.5), 8.0, 0.5),
    pytest.param((0.0, 2.5, 2.5), 0.25, 2.5),
    pytest.param((0.0, 2.5, 2.5), 1e6, 2.5),
    ((0.0, 3.0, 3.0), 0.25, 3.0),
    ((0.0, 3.0, 3.0), 1e6, 3.0),
    ((2.0, 0.0, 3.0), 4.0, 3.0),         # bias then clamp
    pytest.param((2.0, 0.0, 3.5), 4.0, 3.5),
    ((0.0, -1000.0, 1000.0), 0.25, -2.0),
])
def test_trilinear_lod_bias_min_max(mip32x16, lod, rho, expected_lambda):
    base, pyr = mip32x16
    H, W = base.shape[:2]
    assert ref.gl_clamp_lod(math.log2(rho) if rho > 0 else -math.inf, *lod) == expected_lambda
    packed = one(base, REPEAT, MIRROR, TRILINEAR, levels=pyr, lod=lod)
    for u, v in ((0.3, 0.7), (0.8, -0.35)):
        expected = ref.trilinear_at(pyr, REPEAT, MIRROR, u, v, expected_lambda)
        got, wants = sample(packed, 0, u, v, (rho / W, 0.0, 0.0, rho / H))
        close(got, expected, f"lod {lod} rho {rho}")
        assert not wants  # the whole pyramid is packed


def test_trilinear_mip_tail_of_a_non_square_texture():
    base = random_image(2, 8, 12)
    pyr = pyramid_of(base)
    assert [p.shape[:2] for p in pyr] == [(2, 8), (1, 4), (1, 2), (1, 1)]
    packed = one(base, REPEAT, REPEAT, TRILINEAR, levels=pyr)
    mean = base.astype(np.float64).mean(axis=(0, 1))
    for lam in (1.0, 2.0):
        rho = 2.0 ** lam
        d = (rho / 8, 0.0, 0.0, 0.0)
        close(kernel_rgb(packed, 0, 0.4, 0.6, d), ref.trilinear_at(pyr, REPEAT, REPEAT, 0.4, 0.6, lam))
    for rho in (8.0, 64.0, 1e9):
        got = kernel_rgb(packed, 0, 0.4, 0.6, (rho / 8, 0.0, 0.0, rho / 2))
        close(got, pyr[-1][0, 0])
        close(got, mean, rtol=1e-5)


@pytest.mark.parametrize("filt", [TRILINEAR, ANISOTROPIC, EWA])
def test_wants_pyramid_for_mip_filters(filt):
    base = random_image(16, 16, 13)
    pyr = pyramid_of(base)
    full = len(pyr)
    base_only = one(base, REPEAT, REPEAT, filt, full=full)
    whole = one(base, REPEAT, REPEAT, filt, levels=pyr)
    single = one(base[:1, :1].copy(), REPEAT, REPEAT, filt)  # a 1 x 1 texture has no pyramid
    # (EWA at rho = 1e6 is left to test_ewa_work_is_bounded_for_large_footprints, which runs
    # it in a child process: a regression there would hang this test.)
    for rho in ((2.0, 4.0, 64.0) if filt == EWA else (2.0, 4.0, 1e6)):  # lambda > 0
        d = (rho / 16, 0.0, 0.0, rho / 16)
        got, wants = sample(base_only, 0, 0.3, 0.6, d)
        assert wants, (filt, rho)
        # Meanwhile the base level's colour (its bilinear or, for EWA, its Gaussian).
        assert np.all(np.isfinite(got))
        assert not sample(whole, 0, 0.3, 0.6, d)[1]
        assert not sample(single, 0, 0.3, 0.6, d)[1]
    for rho in (0.0, 0.25, 1.0):  # lambda <= 0: magnification
        d = (rho / 16, 0.0, 0.0, rho / 16)
        assert not sample(base_only, 0, 0.3, 0.6, d)[1], (filt, rho)
    # The clamped lambda decides: a max lod of 0 keeps rho = 8 on the base, a bias of 1 lifts
    # rho = 1 above it.
    d8 = (8 / 16, 0.0, 0.0, 8 / 16)
    assert not sample(one(base, REPEAT, REPEAT, filt, full=full, lod=(0.0, 0.0, 0.0)), 0, 0.3, 0.6, d8)[1]
    d1 = (1 / 16, 0.0, 0.0, 1 / 16)
    assert sample(one(base, REPEAT, REPEAT, filt, full=full, lod=(1.0, 0.0, 1000.0)), 0, 0.3, 0.6, d1)[1]


def test_wants_pyramid_while_base_only_returns_the_base_bilinear():
    base = random_image(16, 16, 14)
    packed = one(base, REPEAT, REPEAT, TRILINEAR, full=5)
    got, wants = sample(packed, 0, 0.3, 0.6, (0.5, 0.0, 0.0, 0.5))
    assert wants
    close(got, ref.bilinear(base, REPEAT, REPEAT, 0.3, 0.6))


@pytest.mark.parametrize("filt", [NEAREST, BILINEAR, BICUBIC])
def test_base_level_filters_never_want_the_pyramid(filt):
    base = random_image(16, 16, 15)
    packed = one(base, REPEAT, REPEAT, filt, full=5)
    for rho in (0.0, 0.5, 4.0, 1e6, 1e30, math.inf):
        assert not sample(packed, 0, 0.3, 0.6, (rho, 0.0, 0.0, rho))[1]
    # And they ignore the derivatives altogether.
    expected = {NEAREST: ref.nearest, BILINEAR: ref.bilinear, BICUBIC: ref.bicubic}[filt]
    close(kernel_rgb(packed, 0, 0.3, 0.6, (2.0, 1.0, 3.0, 4.0)),
          expected(base, REPEAT, REPEAT, 0.3, 0.6))


@pytest.mark.parametrize("filt", [TRILINEAR, ANISOTROPIC, EWA])
def test_lod_clamp_holds_for_huge_footprints(filt):
    # GL: lambda = clamp(lambda_base + bias, min, max) for any lambda_base, however large; the
    # kernel's shortcut for footprints beyond HUGE_FOOTPRINT (and inf / NaN) must obey max_lod.
    base = random_image(16, 16, 16)
    pyr = pyramid_of(base)
    u, v = 0.3, 0.6
    clamped = one(base, REPEAT, REPEAT, filt, levels=pyr, lod=(0.0, 0.0, 1.0))
    base_only = one(base, REPEAT, REPEAT, filt, full=len(pyr), lod=(0.0, 0.0, 0.0))
    for rho in (1e10, 1e16, 1e30, math.inf):
        d = (rho / 16, 0.0, 0.0, rho / 16)  # isotropic: anisotropic takes one probe
        got = kernel_rgb(clamped, 0, u, v, d)
        if filt != EWA:  # (EWA's own filter shape at a clamped level: test_ewa_lod_clamping)
            close(got, ref.bilinear(pyr[1], REPEAT, REPEAT, u, v), f"rho {rho}")
        assert np.all(np.isfinite(got))
        assert not sample(base_only, 0, u, v, d)[1], rho


@pytest.mark.parametrize("filt", [TRILINEAR, ANISOTROPIC])
def test_extreme_negative_bias_at_huge_finite_footprints(filt):
    base = random_image(16, 16, 16)
    packed = one(base, REPEAT, REPEAT, filt, levels=pyramid_of(base), lod=(-60.0, 0.0, 1000.0))
    d = (1e16 / 16, 0.0, 0.0, 1e16 / 16)  # log2(1e16) - 60 < 0: magnified, the base level
    close(kernel_rgb(packed, 0, 0.3, 0.6, d), ref.bilinear(base, REPEAT, REPEAT, 0.3, 0.6))


def test_lod_clamp_just_below_the_huge_footprint_cutoff():
    # The same checks below kernels' HUGE_FOOTPRINT: they hold there (the bug is the cutoff).
    base = random_image(16, 16, 16)
    pyr = pyramid_of(base)
    for filt in (TRILINEAR, ANISOTROPIC):
        clamped = one(base, REPEAT, REPEAT, filt, levels=pyr, lod=(0.0, 0.0, 1.0))
        base_only = one(base, REPEAT, REPEAT, filt, full=len(pyr), lod=(0.0, 0.0, 0.0))
        for rho in (1e6, 1e10, 1e14):
            d = (rho / 16, 0.0, 0.0, rho / 16)
            close(kernel_rgb(clamped, 0, 0.3, 0.6, d), ref.bilinear(pyr[1], REPEAT, REPEAT, 0.3, 0.6))
            assert not sample(base_only, 0, 0.3, 0.6, d)[1]


# ---------------------------------------------------------------------------------------------
# 4. anisotropic

@pytest.fixture(scope="module")
def mip32():
    base = random_image(32, 32, 21)
    return base, pyramid_of(base)


def test_anisotropic_isotropic_footprint_equals_trilinear(mip32):
    base, pyr = mip32
    aniso = one(base, REPEAT, CLAMP, ANISOTROPIC, levels=pyr)
    tri = one(base, REPEAT, CLAMP, TRILINEAR, levels=pyr)
    for rho in (0.5, 2.0, 3.3, 8.0, 11.0):
        for angle in (0.0, 0.7):
            c, s = math.cos(angle) * rho / 32, math.sin(angle) * rho / 32
            d = (c, s, -s, c)  # a rotation: both axes rho long
            for u, v in ((0.3, 0.7), (-0.4, 0.1)):
                got = kernel_rgb(aniso, 0, u, v, d)
                close(got, kernel_rgb(tri, 0, u, v, d), f"rho {rho} angle {angle}", rtol=1e-12, atol=1e-12)
                if math.log2(rho) == round(math.log2(rho)):
                    close(got, ref.trilinear(pyr, REPEAT, CLAMP, u, v, *d), f"rho {rho} angle {angle}")


def probes_mean(pyr, ws, wt, u, v, du, dv, n, lam):
    """The spec written out: the mean of n trilinear probes along (du, dv) at lambda lam."""
    acc = np.zeros(3)
    for i in range(n):
        t = (i + 0.5) / n - 0.5
        acc += ref.trilinear_at(pyr, ws, wt, u + t * du, v + t * dv, lam)
    return acc / n


def test_anisotropic_ratio_four(mip32):
    base, pyr = mip32
    W = H = 32
    packed = one(base, REPEAT, MIRROR, ANISOTROPIC, levels=pyr)
    for k in (0.5, 1.0, 2.0, 4.0):
        # Pmax = 4 k, Pmin = k: N = 4 probes at lambda = log2(Pmax / 4) = log2 k.
        for u, v in ((0.3, 0.7), (0.02, -0.6)):
            d = (4 / W * k, 0.0, 0.0, 1 / H * k)
            expected = probes_mean(pyr, REPEAT, MIRROR, u, v, d[0], d[1], 4, math.log2(k))
            close(kernel_rgb(packed, 0, u, v, d), expected, f"x-major k={k}")
            close(kernel_rgb(packed, 0, u, v, d), ref.anisotropic(pyr, REPEAT, MIRROR, u, v, *d, ANISO))
            # The major axis along y.
            d = (1 / W * k, 0.0, 0.0, 4 / H * k)
            expected = probes_mean(pyr, REPEAT, MIRROR, u, v, d[2], d[3], 4, math.log2(k))
            close(kernel_rgb(packed, 0, u, v, d), expected, f"y-major k={k}")


def test_anisotropic_rotated_footprints(mip32):
    base, pyr = mip32
    W = H = 32
    packed = one(base, CLAMP, REPEAT, ANISOTROPIC, levels=pyr)
    rng = np.random.default_rng(22)
    for _ in range(60):
        max_aniso = float(rng.choice([16.0, 4.0, 1.0]))
        ratio = rng.uniform(1.0, 24.0)
        if abs(ratio - round(ratio)) < 1e-3:  # keep ceil() away from its jumps
            ratio += 0.01
        n = int(min(math.ceil(ratio), max_aniso))
        # Pmax = n 2^k, so that the probes' lambda is the integer k.
        major = n * 2.0 ** int(rng.integers(-1, 6))
        angle = rng.uniform(0, 2 * math.pi)
        c, s = math.cos(angle), math.sin(angle)
        d = (major * c / W, major * s / H, -major / ratio * s / W, major / ratio * c / H)
        if rng.uniform() < 0.5:  # the major axis on y instead
            d = (d[2], d[3], d[0], d[1])
        u, v = rng.uniform(-1, 2, 2)
        close(kernel_rgb(packed, 0, u, v, d, max_aniso),
              ref.anisotropic(pyr, CLAMP, REPEAT, u, v, *d, max_aniso),
              f"d={d} u={u} v={v} max_aniso={max_aniso}")


def test_anisotropic_probes_at_fractional_lambda(mip32):
    base, pyr = mip32
    packed = one(base, REPEAT, MIRROR, ANISOTROPIC, levels=pyr)
    d = (4 / 32 * 1.5, 0.0, 0.0, 1 / 32 * 1.5)  # N = 4 probes at lambda log2 1.5
    close(kernel_rgb(packed, 0, 0.3, 0.7, d),
          probes_mean(pyr, REPEAT, MIRROR, 0.3, 0.7, d[0], 0.0, 4, math.log2(1.5)))


def test_anisotropic_ratio_capped_by_max_aniso(mip32):
    base, pyr = mip32
    W = H = 32
    packed = one(base, REPEAT, REPEAT, ANISOTROPIC, levels=pyr)
    u, v = 0.41, 0.27
    d = (32.0 / W, 0.0, 0.0, 1.0 / H)  # ratio 32
    for max_aniso, n in ((16.0, 16), (8.0, 8), (2.0, 2), (1.0, 1), (64.0, 32)):
        expected = probes_mean(pyr, REPEAT, REPEAT, u, v, d[0], 0.0, n, math.log2(32.0 / n))
        close(kernel_rgb(packed, 0, u, v, d, max_aniso), expected, f"max_aniso {max_aniso}")


def test_anisotropic_degenerate_footprints(mip32):
    base, pyr = mip32
    W = H = 32
    packed = one(base, REPEAT, REPEAT, ANISOTROPIC, levels=pyr)
    u, v = 0.41, 0.27
    # One axis of zero length: the ratio is infinite, capped at max_aniso.
    for d, du, dv in (((8.0 / W, 0.0, 0.0, 0.0), 8.0 / W, 0.0),
                      ((0.0, 0.0, 0.0, 64.0 / H), 0.0, 64.0 / H),
                      ((0.0, 0.0, 32.0 / W, 0.0), 32.0 / W, 0.0)):
        for max_aniso in (16.0, 4.0):
            got = kernel_rgb(packed, 0, u, v, d, max_aniso)
            assert np.all(np.isfinite(got)), d
            pmax = math.hypot(du * W, dv * H)
            n = int(max_aniso)
            close(got, probes_mean(pyr, REPEAT, REPEAT, u, v, du, dv, n, math.log2(pmax / n)),
                  f"d={d} max_aniso={max_aniso}")
    # No footprint at all: the base level's bilinear.
    got = kernel_rgb(packed, 0, u, v, (0.0, 0.0, 0.0, 0.0))
    close(got, ref.bilinear(base, REPEAT, REPEAT, u, v))


# ---------------------------------------------------------------------------------------------
# 5. EWA

def test_ewa_constants_are_the_documented_ones():
    # The reference follows the kernel docstring's definition; a retuned constant shows here
    # first (then update tests/texture_reference.py deliberately).
    assert ts.EWA_PIXEL_VARIANCE == ref.EWA_PIXEL_VARIANCE == 1.0 / 12.0
    assert ts.EWA_TEXEL_VARIANCE == ref.EWA_TEXEL_VARIANCE
    assert ts.EWA_CUTOFF == ref.EWA_CUTOFF == 9.0


def ewa_footprints(rng, n, W, H):
    out = [(4 / W, 0.0, 0.0, 4 / H), (1 / W, 0.0, 0.0, 1 / H), (0.3 / W, 0.0, 0.0, 0.2 / H),
           (8 / W, 0.0, 0.0, 1 / H), (0.0, 0.0, 0.0, 0.0), (64 / W, 0.0, 0.0, 1 / H),
           (3 / W, 2 / H, -1 / W, 1.5 / H)]
    for _ in range(n):
        angle = rng.uniform(0, 2 * math.pi)
        major = 2.0 ** rng.uniform(-2, 6)
        minor = major / 2.0 ** rng.uniform(0, 5)
        c, s = math.cos(angle), math.sin(angle)
        out.append((major * c / W, major * s / H, -minor * s / W, minor * c / H))
    return out


def test_ewa_constant_texture_is_exact():
    img = np.empty((8, 16, 3), np.float32)
    img[:] = (0.25, 0.5, 0.75)
    pyr = pyramid_of(img)
    rng = np.random.default_rng(31)
    for ws, wt in ((REPEAT, REPEAT), (CLAMP, MIRROR), (MIRROR, CLAMP)):
        for packed in (one(img, ws, wt, EWA, levels=pyr), one(img, ws, wt, EWA, full=len(pyr))):
            for d in ewa_footprints(rng, 20, 16, 8) + [(1e9, 0.0, 0.0, 1e9), (1e-9, 0, 0, 0)]:
                for u, v in ((0.3, 0.7), (-2.2, 3.4), (0.999, 0.001)):
                    close(kernel_rgb(packed, 0, u, v, d), [0.25, 0.5, 0.75], f"d={d} u={u} v={v}",
                          rtol=1e-7, atol=0)


def test_ewa_within_the_convex_hull_of_the_texels():
    img = random_image(16, 16, 32)
    pyr = pyramid_of(img)
    lo = img.reshape(-1, 3).min(axis=0).astype(np.float64) - 1e-7
    hi = img.reshape(-1, 3).max(axis=0).astype(np.float64) + 1e-7
    rng = np.random.default_rng(33)
    for ws, wt in WRAP_PAIRS:
        packed = one(img, ws, wt, EWA, levels=pyr)
        for d in ewa_footprints(rng, 20, 16, 16):
            u, v = rng.uniform(-1, 2, 2)
            got = kernel_rgb(packed, 0, u, v, d)
            assert np.all(got >= lo) and np.all(got <= hi), (d, u, v, got)


def test_ewa_isotropic_footprint_is_symmetric():
    # Mirroring the texture about u = 1/2 and the sample with it gives the same value: the
    # Gaussian has no preferred direction. Power-of-two sizes and dyadic coordinates keep the
    # arithmetic of both sides exact.
    img = random_image(16, 16, 34)
    mirrored = img[:, ::-1].copy()
    flipped = img[::-1, :].copy()
    for ws in (REPEAT, CLAMP, MIRROR):
        a = one(img, ws, ws, EWA, levels=pyramid_of(img))
        b = one(mirrored, ws, ws, EWA, levels=pyramid_of(mirrored))
        c = one(flipped, ws, ws, EWA, levels=pyramid_of(flipped))
        for rho in (0.5, 1.0, 3.0, 4.0, 6.0):
            d = (rho / 16, 0.0, 0.0, rho / 16)
            for u, v in ((0.375, 0.25), (0.5, 0.5), (0.03125, 0.8125), (0.1015625, 0.6015625)):
                got = kernel_rgb(a, 0, u, v, d)
                close(kernel_rgb(b, 0, 1.0 - u, v, d), got, f"wrap {ws} rho {rho} u={u}",
                      rtol=1e-12, atol=1e-12)
                close(kernel_rgb(c, 0, u, 1.0 - v, d), got, f"wrap {ws} rho {rho} v={v}",
                      rtol=1e-12, atol=1e-12)
        # A texture symmetric about the sample point, sampled with mirrored footprints.
        sym = img + img[:, ::-1]
        s = one(sym, ws, ws, EWA, levels=pyramid_of(sym))
        d = (3 / 16, 1 / 16, -0.5 / 16, 2 / 16)
        dm = (-d[0], d[1], -d[2], d[3])  # the footprint mirrored in u
        close(kernel_rgb(s, 0, 0.5, 0.375, d), kernel_rgb(s, 0, 0.5, 0.375, dm), rtol=1e-12, atol=1e-12)


def test_ewa_level_of_detail():
    img = random_image(32, 32, 35)
    pyr = pyramid_of(img)
    W = H = 32
    full = one(img, REPEAT, REPEAT, EWA, levels=pyr)
    base_only = one(img, REPEAT, REPEAT, EWA, full=len(pyr))
    u, v = 0.3, 0.55
    # Isotropic, 4 texels a pixel: variance 16 / 12, minor axis sqrt(12 * 16 / 12) = 4 -> level 2.
    d = (4 / W, 0.0, 0.0, 4 / H)
    assert ref.ewa_lod(W, H, *d, ANISO) == 2.0
    cov, _ = ref.ewa_covariance(4.0, 0.0, 0.0, 4.0, ANISO)
    close(kernel_rgb(full, 0, u, v, d), ref.ewa_level(pyr[2], REPEAT, REPEAT, u, v, cov, (W, H)))
    assert sample(base_only, 0, u, v, d)[1]
    # The level is the one, not its neighbours.
    for other in (1, 3):
        assert not np.allclose(kernel_rgb(full, 0, u, v, d),
                               ref.ewa_level(pyr[other], REPEAT, REPEAT, u, v, cov, (W, H)), rtol=1e-3)
    # 2^1.5 texels: half way between levels 1 and 2.
    r = 2.0 ** 1.5
    d = (r / W, 0.0, 0.0, r / H)
    cov, _ = ref.ewa_covariance(r, 0.0, 0.0, r, ANISO)
    expected = 0.5 * (ref.ewa_level(pyr[1], REPEAT, REPEAT, u, v, cov, (W, H))
                      + ref.ewa_level(pyr[2], REPEAT, REPEAT, u, v, cov, (W, H)))
    close(kernel_rgb(full, 0, u, v, d), expected)
    # One texel a pixel or less is magnification: bilinear on the base level (GL's rule for
    # lambda <= 0), no pyramid wanted; just above one texel the Gaussian takes over.
    for r in (1.0, 0.5, 0.01):
        d = (r / W, 0.0, 0.0, r / H)
        close(kernel_rgb(full, 0, u, v, d), ref.bilinear(img, REPEAT, REPEAT, u, v))
        close(kernel_rgb(full, 0, u, v, d), ref.ewa(pyr, REPEAT, REPEAT, u, v, *d, ANISO))
        assert not sample(base_only, 0, u, v, d)[1]
    d = (1.01 / W, 0.0, 0.0, 1.01 / H)
    close(kernel_rgb(full, 0, u, v, d), ref.ewa(pyr, REPEAT, REPEAT, u, v, *d, ANISO))
    assert not np.allclose(kernel_rgb(full, 0, u, v, d), ref.bilinear(img, REPEAT, REPEAT, u, v),
                           rtol=1e-3)
    # Anisotropic 8 x 1: the minor axis decides (level 0); capped 64 x 1 at max_aniso 4: the
    # minor axis is widened to 16 texels (level 4).
    assert ref.ewa_lod(W, H, 8 / W, 0.0, 0.0, 1 / H, ANISO) == pytest.approx(0.0, abs=1e-12)
    assert ref.ewa_lod(W, H, 64 / W, 0.0, 0.0, 1 / H, 4.0) == pytest.approx(4.0, abs=1e-12)
    for d, max_aniso in (((8 / W, 0.0, 0.0, 1 / H), ANISO), ((64 / W, 0.0, 0.0, 1 / H), 4.0)):
        close(kernel_rgb(full, 0, u, v, d, max_aniso),
              ref.ewa(pyr, REPEAT, REPEAT, u, v, *d, max_aniso), f"d={d}")


def test_ewa_lod_clamping_shrinks_the_footprint_to_the_level():
    # Below its natural level (max lod, negative bias, beyond the top of the pyramid, the
    # base-only pass) the kernel's docstring shrinks the footprint to one texel across on the
    # level it uses; at or above it (positive bias) the footprint stays.
    img = random_image(32, 32, 40)
    pyr = pyramid_of(img)
    W = H = 32
    u, v = 0.3, 0.55

    def cov_of(rho_u, rho_v):
        return ref.ewa_covariance(rho_u, 0.0, 0.0, rho_v, ANISO)[0]

    cases = [  # (lod, footprint in texels (u, v), level, covariance expected on it)
        ((0.0, 0.0, 1.0), (8.0, 8.0), 1, cov_of(2.0, 2.0)),     # max lod 1: natural 3
        ((-2.0, 0.0, 1000.0), (8.0, 8.0), 1, cov_of(2.0, 2.0)),  # bias -2
        ((0.0, 0.0, 0.0), (16.0, 2.0), 0, cov_of(8.0, 1.0)),     # anisotropic, natural 1
        ((1.0, 0.0, 1000.0), (4.0, 4.0), 3, cov_of(4.0, 4.0)),   # bias +1: a blurrier level
        ((0.0, 3.0, 1000.0), (4.0, 4.0), 3, cov_of(4.0, 4.0)),   # min lod 3
    ]
    for lod, (ru, rv), level, cov in cases:
        packed = one(img, REPEAT, REPEAT, EWA, levels=pyr, lod=lod)
        d = (ru / W, 0.0, 0.0, rv / H)
        expected = ref.ewa_level(pyr[level], REPEAT, REPEAT, u, v, cov, (W, H))
        close(kernel_rgb(packed, 0, u, v, d), expected, f"lod {lod} footprint {ru}x{rv}")
        close(ref.ewa(pyr, REPEAT, REPEAT, u, v, *d, ANISO, lod), expected)
    # Beyond the top level: one texel of the 1 x 1 level, whatever the footprint.
    packed = one(img, MIRROR, CLAMP, EWA, levels=pyr)
    for rho in (64.0, 256.0, 1e5, 1e7):
        close(kernel_rgb(packed, 0, u, v, (rho / W, 0.0, 0.0, rho / H)), pyr[-1][0, 0], f"rho {rho}")
    # The base-only pass: one texel across on the base.
    packed = one(img, REPEAT, REPEAT, EWA, full=len(pyr))
    for rho in (8.0, 1e3, 1e6):
        got, wants = sample(packed, 0, u, v, (rho / W, 0.0, 0.0, rho / H))
        assert wants
        close(got, ref.ewa_level(img, REPEAT, REPEAT, u, v, cov_of(1.0, 1.0), (W, H)), f"rho {rho}")


@pytest.mark.parametrize("ws, wt", WRAP_PAIRS)
def test_ewa_against_reference_inside(ws, wt):
    img = random_image(16, 32, 36 + 3 * ws + wt)
    pyr = pyramid_of(img)
    packed = one(img, ws, wt, EWA, levels=pyr)
    rng = np.random.default_rng(37 + 3 * ws + wt)
    for d in ewa_footprints(rng, 25, 32, 16):
        u, v = rng.uniform(0.1, 0.9, 2)
        for max_aniso in (16.0, 2.0):
            close(kernel_rgb(packed, 0, u, v, d, max_aniso),
                  ref.ewa(pyr, ws, wt, u, v, *d, max_aniso), f"d={d} u={u} v={v} aniso={max_aniso}")


@pytest.mark.parametrize("ws, wt", [(REPEAT, REPEAT), (MIRROR, REPEAT), (REPEAT, MIRROR), (MIRROR, MIRROR)])
def test_ewa_against_reference_outside_periodic(ws, wt):
    img = random_image(16, 32, 38 + 3 * ws + wt)
    pyr = pyramid_of(img)
    packed = one(img, ws, wt, EWA, levels=pyr)
    rng = np.random.default_rng(39 + 3 * ws + wt)
    for d in ewa_footprints(rng, 25, 32, 16):
        u, v = rng.uniform(-3, 4, 2)
        close(kernel_rgb(packed, 0, u, v, d), ref.ewa(pyr, ws, wt, u, v, *d, ANISO), f"d={d} u={u} v={v}")


def test_ewa_clamp_far_beyond_the_edge():
    # GL CLAMP_TO_EDGE clamps texel indices, not the sample position: the Gaussian keeps its
    # true centre however far outside the texture (an earlier kernel clamped u to [-1, 2]).
    # A ramp along u, a footprint 64 x 4 texels (level 2, 3 sigma ~ 14 level texels along u),
    # sampled at u = -1.5: the Gaussian still reaches texels 0 and 1.
    W, H = 32, 4
    img = np.zeros((H, W, 3), np.float32)
    img[:, :, 0] = np.arange(W)[None, :] / W
    pyr = pyramid_of(img)
    packed = one(img, CLAMP, CLAMP, EWA, levels=pyr)
    d = (64 / W, 0.0, 0.0, 4 / H)
    u, v = -1.5, 0.5
    close(kernel_rgb(packed, 0, u, v, d), ref.ewa(pyr, CLAMP, CLAMP, u, v, *d, ANISO))


def test_ewa_clamp_beyond_the_edge_within_one_width():
    W, H = 32, 4
    img = np.zeros((H, W, 3), np.float32)
    img[:, :, 0] = np.arange(W)[None, :] / W
    pyr = pyramid_of(img)
    packed = one(img, CLAMP, CLAMP, EWA, levels=pyr)
    for d, u in (((16 / W, 0.0, 0.0, 1 / H), -6 / W), ((64 / W, 0.0, 0.0, 4 / H), -0.9),
                 ((64 / W, 0.0, 0.0, 4 / H), 1.8)):
        close(kernel_rgb(packed, 0, u, 0.5, d), ref.ewa(pyr, CLAMP, CLAMP, u, 0.5, *d, ANISO), f"u={u}")


_EWA_WORK_SCRIPT = r"""
import sys
import numpy as np
sys.path.insert(0, "tests")
import texture_reference as ref
from renderer.kernels import texture_sample as ts
from renderer.texture_pyramid import build_pyramid
base = np.random.default_rng(1).uniform(0, 1, size=(16, 16, 3)).astype(np.float32)
pyr = build_pyramid(base)
case = sys.argv[1]
spec = dict(levels=pyr) if case == "pyramid" else dict(levels=[base], full=len(pyr))
texels, levels, info, lod = ref.pack([dict(wrap_s=0, wrap_t=0, filter=5, **spec)])
ts.sample_texture(texels, levels, info, lod, 0, 0.3, 0.6, 0.1, 0.0, 0.0, 0.1, 16.0)  # load / compile
print("ready", flush=True)
rho = float(sys.argv[2])
r, g, b, wants = ts.sample_texture(texels, levels, info, lod, 0, 0.3, 0.6, rho / 16, 0.0, 0.0,
                                   rho / 16, 16.0)
print("done", r, g, b, wants, flush=True)
"""


@pytest.mark.parametrize("case, rho", [("pyramid", 1e7), ("base-only", 1e6)])
def test_ewa_work_is_bounded_for_large_footprints(case, rho):
    # A sample whose footprint covers the whole texture many times over must cost about as much
    # as any other; run it in a child process so that a kernel that loops for hours fails the
    # test instead of hanging the suite. (An earlier ewa() kept the full footprint on the top
    # packed level: ~rho^2 / 4^top taps, 2.7 s at rho = 1e4 on a base-only 16 x 16 texture,
    # hours at 1e6.)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    child = subprocess.Popen([sys.executable, "-c", _EWA_WORK_SCRIPT, case, repr(rho)], cwd=root,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "ready"  # imports and Numba's cache load
        try:
            child.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pytest.fail(f"EWA sample at rho = {rho:g} texels ({case}) still running after 10 s")
        out = child.stdout.read()  # (readline may already have buffered it: read, not communicate)
        assert child.returncode == 0, child.stderr.read()
        values = out.split()
        assert values[0] == "done" and all(np.isfinite(float(x)) for x in values[1:4]), out
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()


# ---------------------------------------------------------------------------------------------
# 6. huge and non-finite input

BAD = [math.inf, -math.inf, math.nan, 1e30, -1e30, 1e300, 1e15, -1e15 - 0.5, 5e-324]


@pytest.mark.parametrize("filt", [NEAREST, BILINEAR, BICUBIC, TRILINEAR, ANISOTROPIC, EWA])
def test_non_finite_and_huge_input_gives_finite_values(filt):
    img = random_image(8, 16, 41)
    pyr = pyramid_of(img)
    lo = img.reshape(-1, 3).min(axis=0) - 1e-6
    hi = img.reshape(-1, 3).max(axis=0) + 1e-6
    for ws, wt in WRAP_PAIRS:
        for packed in (one(img, ws, wt, filt, levels=pyr), one(img, ws, wt, filt, full=len(pyr))):
            cases = []
            for x in BAD:
                cases += [(x, 0.3, (0.1, 0, 0, 0.1)), (0.3, x, (0.1, 0, 0, 0.1)), (x, x, (0.1, 0, 0, 0.1))]
                cases += [(0.3, 0.4, (x, 0.0, 0.0, 0.1)), (0.3, 0.4, (0.0, x, 0.0, 0.0)),
                          (0.3, 0.4, (0.1, 0.0, x, x)), (0.3, 0.4, (x, x, x, x)),
                          (x, x, (x, x, x, x))]
            for u, v, d in cases:
                got, wants = sample(packed, 0, u, v, d)
                assert np.all(np.isfinite(got)), (filt, ws, wt, u, v, d, got)
                if filt != BICUBIC:  # Catmull-Rom may overshoot; the others average texels
                    assert np.all(got >= lo) and np.all(got <= hi), (filt, ws, wt, u, v, d, got)
