"""Texture sampling: wrap modes, base-level magnification filters, level of detail and the
mipmapped filters (trilinear, anisotropic, EWA).

Packed layout (built by renderer.flatten):
- texels (T, 3) float32: linear texels of every level of every texture, each level's rows
  stored bottom-up (row 0 is v = 0) so that texel (i, j) of a level is texels[offset + j * w + i];
- levels (L, 3) int64: (offset, width, height) of each packed level;
- tex_info (t, TEX_INFO_FIELDS) int64: first level, packed level count, full pyramid level count,
  wrap_s, wrap_t, filter. A texture whose pyramid was not built has one packed level;
- tex_lod (t, 3) float64: lod bias, min lod, max lod.

Texel k spans [k, k + 1) in texel units, its centre at k + 0.5 (GL). Coordinates arrive as
float64 so that large repeat counts (u ~ 1e4) stay exact to well below a texel.

Level of detail follows docs/conventions.md#level-of-detail from the screen-space derivatives of
u and v, which the gather pass computes analytically from the triangle's plane equations
(renderer/kernels/gather.py).
"""
import functools
import math

import numpy as np

from .jit import kernel

from .layout import (FILTER_ANISOTROPIC, FILTER_BICUBIC, FILTER_BILINEAR,  # noqa: F401
                     FILTER_EWA, FILTER_NAMES, FILTER_NEAREST, FILTER_TRILINEAR,
                     FIRST_MIP_FILTER, TEX_INFO_FIELDS, TI_FILTER, TI_FIRST, TI_FULL_LEVELS,
                     TI_LEVELS, TI_WRAP_S, TI_WRAP_T, TL_BIAS, TL_MAX, TL_MIN, WRAP_CLAMP,
                     WRAP_MIRROR, WRAP_REPEAT)

# EWA: a Gaussian whose covariance is that of the box pixel (variance 1/12 per axis) mapped into
# texture space by the Jacobian, plus the variance of the bilinear tent (1/6 per axis) as the
# reconstruction filter of the texels; cut at 3 sigma. (With 1/12, the box of one texel, the
# grazing-plane RMSE against the box-filtered truth was 0.057; with 1/6 it is 0.030.)
EWA_PIXEL_VARIANCE = 1.0 / 12.0
EWA_TEXEL_VARIANCE = 1.0 / 6.0
EWA_CUTOFF = 9.0  # squared Mahalanobis radius
# Footprints beyond this many texels (derivatives at the horizon, or inf) take the coarsest level.
HUGE_FOOTPRINT = 1e15


# The lookups' helpers are inlined in Numba's IR: as separate kernels left to LLVM to inline,
# they compiled 2-3 s faster but textured frames ran 15-30 % slower. Each inlined copy costs
# compile time, so trilinear calls bilinear_level from one site per level.
@kernel(inline=True)
def wrap_index(i, n, mode):
    """Integer texel index i wrapped into [0, n)."""
    if mode == WRAP_REPEAT:
        return i % n  # floor modulo, also for negative i
    if mode == WRAP_CLAMP:
        return min(max(i, 0), n - 1)
    m = i % (2 * n)
    return m if m < n else 2 * n - 1 - m


@kernel(inline=True)
def _reduce(t, mode):
    """A texture coordinate (u or v) brought into one period of its wrap mode before it is
    scaled to texels: [0, 1) for repeat, [0, 2) for mirror, [-1, 2] for clamp (beyond which
    clamping gives the same texels). Then every tap index lies within a texture's width of
    [0, n), which `_wrap_near` / `_wrap_periods` map without an integer division; the frequent 64-bit divisions
    of `wrap_index` were the largest cost of a bilinear lookup. Non-finite or absurd
    coordinates become 0, so that no float-to-int conversion is undefined."""
    if not (abs(t) < 1e15):
        return 0.0
    if mode == WRAP_REPEAT:
        return t - math.floor(t)
    if mode == WRAP_MIRROR:
        return t - 2.0 * math.floor(0.5 * t)
    return min(max(t, -1.0), 2.0)


@kernel(inline=True)
def _wrap_near(i, n, mode):
    """wrap_index for a tap index within one period of [0, n): those of nearest and bilinear on
    a reduced coordinate, [-1, n] for repeat and [-1, 2n] for mirror. Arithmetic on the
    comparisons rather than loops or branches: Numba copies an inlined callee's scope once per
    block, and bilinear_level inlines four of these (trilinear eight), so every block here
    cost compile time many times over."""
    if mode == WRAP_REPEAT:
        return i + n * (i < 0) - n * (i >= n)
    if mode == WRAP_CLAMP:
        return min(max(i, 0), n - 1)
    m = i + 2 * n * (i < 0) - 2 * n * (i >= 2 * n)
    return m + (m >= n) * (2 * n - 1 - 2 * m)


@kernel(inline=True)
def _wrap_periods(i, n, mode):
    """wrap_index for a tap index within a few periods of [0, n): bicubic's taps reach two
    texels past the base of a reduced coordinate, two periods of a one-texel repeat."""
    if mode == WRAP_REPEAT:
        while i < 0:
            i += n
        while i >= n:
            i -= n
        return i
    if mode == WRAP_CLAMP:
        return min(max(i, 0), n - 1)
    while i < 0:
        i += 2 * n
    while i >= 2 * n:
        i -= 2 * n
    return i if i < n else 2 * n - 1 - i


@kernel(inline=True)
def nearest_level(texels, levels, lv, ws, wt, u, v):
    """GL NEAREST on packed level lv: the texel containing (u, v)."""
    offset = levels[lv, 0]
    w = levels[lv, 1]
    h = levels[lv, 2]
    i = _wrap_near(int(math.floor(_reduce(u, ws) * w)), w, ws)
    j = _wrap_near(int(math.floor(_reduce(v, wt) * h)), h, wt)
    p = offset + j * w + i
    return np.float64(texels[p, 0]), np.float64(texels[p, 1]), np.float64(texels[p, 2])


@kernel(inline=True)
def bilinear_level(texels, levels, lv, ws, wt, u, v):
    """GL LINEAR on packed level lv: taps floor(u w - 0.5) and the next, in each axis."""
    offset = levels[lv, 0]
    w = levels[lv, 1]
    h = levels[lv, 2]
    x = _reduce(u, ws) * w - 0.5
    y = _reduce(v, wt) * h - 0.5
    fx = math.floor(x)
    fy = math.floor(y)
    ax = x - fx
    ay = y - fy
    ix = int(fx)
    iy = int(fy)
    i0 = _wrap_near(ix, w, ws)
    i1 = _wrap_near(ix + 1, w, ws)
    r0 = offset + _wrap_near(iy, h, wt) * w
    r1 = offset + _wrap_near(iy + 1, h, wt) * w
    w00 = (1.0 - ax) * (1.0 - ay)
    w10 = ax * (1.0 - ay)
    w01 = (1.0 - ax) * ay
    w11 = ax * ay
    p00 = r0 + i0
    p10 = r0 + i1
    p01 = r1 + i0
    p11 = r1 + i1
    r = w00 * texels[p00, 0] + w10 * texels[p10, 0] + w01 * texels[p01, 0] + w11 * texels[p11, 0]
    g = w00 * texels[p00, 1] + w10 * texels[p10, 1] + w01 * texels[p01, 1] + w11 * texels[p11, 1]
    b = w00 * texels[p00, 2] + w10 * texels[p10, 2] + w01 * texels[p01, 2] + w11 * texels[p11, 2]
    return r, g, b


@kernel
def trilinear_heights(texels, levels, level, f, ws, wt, u, v, du, dv):
    """The first channel of trilinear_blend at (u, v), (u + du, v) and (u, v + dv): a bump
    map's height and its two neighbours, on the levels of one footprint. Only the heights'
    channel is read: the inlined lookup's other two are dead code, which LLVM drops, so a
    third of the texels and arithmetic of three full lookups."""
    h0 = 0.0; hu0 = 0.0; hv0 = 0.0; h1 = 0.0; hu1 = 0.0; hv1 = 0.0
    for k in range(1 if f == 0.0 else 2):
        for q in range(3):  # one call site: each inlined copy costs compile time
            h, _, _ = bilinear_level(texels, levels, level + k, ws, wt, u + du * (q == 1),
                                     v + dv * (q == 2))
            if k == 0:
                if q == 0:
                    h0 = h
                elif q == 1:
                    hu0 = h
                else:
                    hv0 = h
            elif q == 0:
                h1 = h
            elif q == 1:
                hu1 = h
            else:
                hv1 = h
    if f == 0.0:
        return h0, hu0, hv0
    return h0 + f * (h1 - h0), hu0 + f * (hu1 - hu0), hv0 + f * (hv1 - hv0)


@kernel(inline=True)
def _catmull_rom(t):
    """Catmull-Rom weights (B = 0, C = 1/2, as VK_EXT_filter_cubic) of the taps at -1, 0, 1, 2
    for a sample t in [0, 1) past tap 0."""
    t2 = t * t
    t3 = t2 * t
    return (-0.5 * t + t2 - 0.5 * t3, 1.0 - 2.5 * t2 + 1.5 * t3,
            0.5 * t + 2.0 * t2 - 1.5 * t3, -0.5 * t2 + 0.5 * t3)


@kernel
def bicubic_level(texels, levels, lv, ws, wt, u, v):
    """Catmull-Rom on packed level lv: the 4 x 4 taps floor(u w - 0.5) - 1 ... + 2."""
    offset = levels[lv, 0]
    w = levels[lv, 1]
    h = levels[lv, 2]
    x = _reduce(u, ws) * w - 0.5
    y = _reduce(v, wt) * h - 0.5
    fx = math.floor(x)
    fy = math.floor(y)
    wx0, wx1, wx2, wx3 = _catmull_rom(x - fx)
    wy0, wy1, wy2, wy3 = _catmull_rom(y - fy)
    ix = int(fx) - 1
    iy = int(fy) - 1
    r = 0.0
    g = 0.0
    b = 0.0
    for dj in range(4):
        wy = wy0 if dj == 0 else (wy1 if dj == 1 else (wy2 if dj == 2 else wy3))
        row = offset + _wrap_periods(iy + dj, h, wt) * w
        for di in range(4):
            wx = wx0 if di == 0 else (wx1 if di == 1 else (wx2 if di == 2 else wx3))
            p = row + _wrap_periods(ix + di, w, ws)
            k = wx * wy
            r += k * texels[p, 0]
            g += k * texels[p, 1]
            b += k * texels[p, 2]
    return r, g, b


@kernel(inline=True)
def clamp_lod(tex_lod, tex, lam):
    """GL's lambda' = clamp(lambda + bias, min lod, max lod); NaN (no footprint) counts as -inf."""
    lam = lam + tex_lod[tex, TL_BIAS]
    if not (lam >= tex_lod[tex, TL_MIN]):
        lam = tex_lod[tex, TL_MIN]
    if lam > tex_lod[tex, TL_MAX]:
        lam = tex_lod[tex, TL_MAX]
    return lam


@kernel
def trilinear_blend(texels, levels, level, f, ws, wt, u, v):
    """Bilinear on packed level `level`, blended with level + 1 by weight f (0: that level
    alone, not read). trilinear's lookup once it has chosen its levels."""
    # One call site for both levels: each inlined copy of bilinear_level costs compile time.
    r0 = 0.0; g0 = 0.0; b0 = 0.0; r1 = 0.0; g1 = 0.0; b1 = 0.0
    for k in range(1 if f == 0.0 else 2):
        r, g, b = bilinear_level(texels, levels, level + k, ws, wt, u, v)
        if k == 0:
            r0 = r; g0 = g; b0 = b
        else:
            r1 = r; g1 = g; b1 = b
    if f == 0.0:
        return r0, g0, b0
    return r0 + f * (r1 - r0), g0 + f * (g1 - g0), b0 + f * (b1 - b0)


@kernel(inline=True)
def trilinear(texels, levels, first, n_levels, ws, wt, u, v, lam):
    """Mipmapped trilinear filtering at level of detail lam (already clamped): bilinear on
    levels d = floor(lam) and d + 1, blended linearly; lam <= 0 magnifies with bilinear at the
    base.

    The blend weight is linear in the footprint rho = 2^lam rather than in lam itself:
    f = rho / 2^d - 1 = 2^(lam - d) - 1. Level d averages boxes 2^d texels wide and level d + 1
    boxes twice that, so the blend's mean width (1 - f) 2^d + f 2^(d + 1) is exactly rho; GL's
    weight lam - d overstates it by up to 6 % (over-blur). Both pick exactly level d at
    lam = d. Measured on the grazing checkerboard (tests/test_texture_filtering.py): RMSE
    against the box-filtered truth 0.0568 with this weight, 0.0587 with GL's."""
    level, f = lod_levels(first, n_levels, lam)
    return trilinear_blend(texels, levels, level, f, ws, wt, u, v)


@kernel
def anisotropic_probes(texels, levels, level, f, ws, wt, u, v, au, av, n_probes):
    """The mean of n_probes trilinear lookups on packed level `level` blended with level + 1
    by f (lod_levels), at (u, v) + t (au, av) for t = (k + 1/2) / n_probes - 1/2: the
    anisotropic filter's probes along the footprint's major axis. The probes share one level
    and one weight (they have one level of detail); the loop runs level by level, each probe's
    bilinear lookup inlined once, so a probe costs no call and no second level choice."""
    r0 = 0.0; g0 = 0.0; b0 = 0.0; r1 = 0.0; g1 = 0.0; b1 = 0.0
    step = 1.0 / n_probes
    for lv in range(1 if f == 0.0 else 2):
        sr = 0.0; sg = 0.0; sb = 0.0
        for k in range(n_probes):
            t = (k + 0.5) * step - 0.5
            r, g, b = bilinear_level(texels, levels, level + lv, ws, wt, u + t * au, v + t * av)
            sr += r; sg += g; sb += b
        if lv == 0:
            r0 = sr; g0 = sg; b0 = sb
        else:
            r1 = sr; g1 = sg; b1 = sb
    r0 *= step; g0 *= step; b0 *= step
    if f == 0.0:
        return r0, g0, b0
    r1 *= step; g1 *= step; b1 *= step
    return r0 + f * (r1 - r0), g0 + f * (g1 - g0), b0 + f * (b1 - b0)


@kernel(inline=True)
def lod_levels(first, n_levels, lam):
    """(packed level, blend weight f) that trilinear reads at level of detail lam (already
    clamped): level d = floor(lam) and d + 1 blended by f = 2^(lam - d) - 1 (trilinear's
    docstring says why); lam <= 0 magnifies at the base, lam >= the top reads the top alone."""
    top = n_levels - 1
    if lam <= 0.0:
        return first, 0.0
    if lam >= top:
        return first + top, 0.0
    d = int(math.floor(lam))
    return first + d, 2.0 ** (lam - d) - 1.0


@kernel(inline=True)
def footprint_levels(tex_lod, tex, first, n_levels, pmax):
    """(packed level, blend weight) that trilinear reads texture `tex` at for a footprint whose
    longer axis is pmax texels: lod_levels at min(trilinear_lod, the top level). For a texture
    without lod bias whose lod clamps cannot bind (min lod <= 0, max lod >= its top level, the
    default), straight from pmax's binary exponent and mantissa, with no logarithm or power:
    pmax = m 2^e (1/2 <= m < 1) gives d = e - 1 and f = 2^(log2 pmax - d) - 1 = 2 m - 1, the
    same up to the last bit."""
    top = n_levels - 1
    if not (tex_lod[tex, TL_BIAS] == 0.0 and tex_lod[tex, TL_MIN] <= 0.0
            and tex_lod[tex, TL_MAX] >= top):
        return lod_levels(first, n_levels, min(trilinear_lod(tex_lod, tex, pmax), top * 1.0))
    return exponent_levels(first, n_levels, pmax)


@kernel(inline=True)
def exponent_levels(first, n_levels, pmax):
    """lod_levels at lambda = log2 pmax (no bias, no clamps but the pyramid's own), straight
    from pmax's binary exponent and mantissa (footprint_levels says how): first the packed
    base level, n_levels the pyramid's levels, pmax the footprint's longer axis in base texels."""
    top = n_levels - 1
    if pmax <= 1.0:  # no footprint, or magnified
        return first, 0.0
    if pmax < 2.0 ** top:
        m, e = math.frexp(pmax)
        return first + e - 1, 2.0 * m - 1.0
    # Beyond the top level, or inf or NaN derivatives: the coarsest level, as trilinear_lod.
    return first + top, 0.0


@kernel
def ewa(texels, levels, first, n_levels, ws, wt, u, v, ux, vx, uy, vy, max_aniso, tex_lod, tex):
    """Elliptical weighted average (Heckbert; Greene and Heckbert): a Gaussian over the pixel's
    elliptical footprint in texture space. ux = du/dx * width etc. are the derivatives in
    base-level texels. The ellipse's eccentricity is capped at max_aniso by widening its minor
    axis, and the level is chosen so that the minor axis spans one to two texels, blending two
    levels linearly in lambda (the Gaussian is sized for each level, so the blend only keeps the
    result continuous across level changes), which bounds the work per pixel. Returns (r, g, b, lambda) with
    the level of detail it wanted before clamping to the packed levels."""
    W0 = np.float64(levels[first, 1])
    H0 = np.float64(levels[first, 2])
    # Footprint covariance in base texels: J (I / 12) J^T, J = [[ux, uy], [vx, vy]].
    a = (ux * ux + uy * uy) * EWA_PIXEL_VARIANCE
    b = (ux * vx + uy * vy) * EWA_PIXEL_VARIANCE
    c = (vx * vx + vy * vy) * EWA_PIXEL_VARIANCE
    half_trace = 0.5 * (a + c)
    disc = math.sqrt(max(0.0, 0.25 * (a - c) * (a - c) + b * b))
    major = half_trace + disc
    minor = half_trace - disc
    if not (major < HUGE_FOOTPRINT):
        lam = clamp_lod(tex_lod, tex, 0.5 * math.log2(major / EWA_PIXEL_VARIANCE) if major < math.inf else math.inf)
        r, g, b = trilinear(texels, levels, first, n_levels, ws, wt, u, v, min(lam, n_levels - 1.0))
        return r, g, b, lam
    floor_minor = major / (max_aniso * max_aniso)
    if minor < floor_minor:
        # Widen along the minor eigenvector e2: add (floor - minor) e2 e2^T.
        if disc > 0.0:
            if a >= c:
                ex = b
                ey = minor - a
            else:
                ex = minor - c
                ey = b
            norm2 = ex * ex + ey * ey
            if norm2 > 0.0:
                k = (floor_minor - minor) / norm2
                a += k * ex * ex
                b += k * ex * ey
                c += k * ey * ey
        minor = floor_minor
    # The level where the minor axis (standard deviation times sqrt 12, i.e. in pixels' worth
    # of texels) is one texel.
    natural = 0.5 * math.log2(minor / EWA_PIXEL_VARIANCE) if minor > 0.0 else -math.inf
    wanted = clamp_lod(tex_lod, tex, natural)
    top = n_levels - 1
    lam = min(max(wanted, 0.0), np.float64(top))
    if lam < natural:
        # A level finer than the footprint's (lod clamping, a negative bias, or the pass that
        # has only the base level): shrink the footprint to one texel across on that level, as
        # trilinear then samples 2 x 2 texels. The work per pixel stays bounded; the result
        # aliases as a clamped lod does on a GPU.
        k = 4.0 ** (lam - natural)
        a *= k
        b *= k
        c *= k
    d = int(math.floor(lam))
    f = lam - d
    r = 0.0
    g = 0.0
    bl = 0.0
    for step in range(2):
        lv = d + step
        weight_level = 1.0 - f if step == 0 else f
        if weight_level == 0.0 or lv > top:
            continue
        offset = levels[first + lv, 0]
        w = levels[first + lv, 1]
        h = levels[first + lv, 2]
        sx = w / W0
        sy = h / H0
        la = a * sx * sx + EWA_TEXEL_VARIANCE
        lb = b * sx * sy
        lc = c * sy * sy + EWA_TEXEL_VARIANCE
        det = la * lc - lb * lb
        # Clamp keeps the true centre (its taps are clamped, not the position); the periodic
        # modes move it into one period.
        x = (u if abs(u) < 1e15 else 0.0) * w if ws == WRAP_CLAMP else _reduce(u, ws) * w
        y = (v if abs(v) < 1e15 else 0.0) * h if wt == WRAP_CLAMP else _reduce(v, wt) * h
        ru = math.sqrt(EWA_CUTOFF * la)
        rv = math.sqrt(EWA_CUTOFF * lc)
        i_lo = int(math.ceil(x - ru - 0.5))
        i_hi = int(math.floor(x + ru - 0.5))
        j_lo = int(math.ceil(y - rv - 0.5))
        j_hi = int(math.floor(y + rv - 0.5))
        inv_det = 1.0 / det
        sr = 0.0
        sg = 0.0
        sb = 0.0
        sw = 0.0
        for j in range(j_lo, j_hi + 1):
            dv = j + 0.5 - y
            row = offset + wrap_index(j, h, wt) * w
            for i in range(i_lo, i_hi + 1):
                du = i + 0.5 - x
                q = (lc * du * du - 2.0 * lb * du * dv + la * dv * dv) * inv_det
                if q < EWA_CUTOFF:
                    k = math.exp(-0.5 * q)
                    p = row + wrap_index(i, w, ws)
                    sr += k * texels[p, 0]
                    sg += k * texels[p, 1]
                    sb += k * texels[p, 2]
                    sw += k
        if sw > 0.0:
            scale = weight_level / sw
            r += sr * scale
            g += sg * scale
            bl += sb * scale
    return r, g, bl, wanted


@kernel(inline=True)
def footprint_in_texels(levels, first, dudx, dvdx, dudy, dvdy):
    """(ux, vx, uy, vy, px, py): the screen derivatives of (u, v) scaled to texels of the base
    level `first`, and the lengths of the footprint's two axes (along x and along y)."""
    W0 = np.float64(levels[first, 1])
    H0 = np.float64(levels[first, 2])
    ux = dudx * W0
    vx = dvdx * H0
    uy = dudy * W0
    vy = dvdy * H0
    return ux, vx, uy, vy, math.sqrt(ux * ux + vx * vx), math.sqrt(uy * uy + vy * vy)


@kernel(inline=True)
def trilinear_lod(tex_lod, tex, pmax):
    """Trilinear's level of detail for a footprint whose longer axis is pmax texels: GL's
    clamp(log2 pmax + bias, min lod, max lod). No footprint (0) magnifies; an infinite or NaN
    one (derivatives at the horizon) takes the coarsest level. (trilinear itself stops at
    the top packed level: callers pass min(lod, levels - 1).)"""
    if pmax > 0.0 and pmax < math.inf:
        lam = math.log2(pmax)
    elif pmax == 0.0:
        lam = -math.inf
    else:
        lam = math.inf
    return clamp_lod(tex_lod, tex, lam)


@kernel(inline=True)
def trilinear_weights(levels, tex_info, tex_lod, tex, dudx, dvdx, dudy, dvdy):
    """(packed level, blend weight) of sample_texture's trilinear path for texture `tex` and
    these screen derivatives of (u, v) (footprint_levels)."""
    first = tex_info[tex, TI_FIRST]
    _, _, _, _, px, py = footprint_in_texels(levels, first, dudx, dvdx, dudy, dvdy)
    return footprint_levels(tex_lod, tex, first, tex_info[tex, TI_LEVELS], max(px, py))


@kernel(inline=True)
def trilinear_blend_of(texels, levels, tex_info, tex, level, f, u, v):
    """trilinear_blend on texture `tex` (its wrap modes) at (u, v) and trilinear_weights."""
    return trilinear_blend(texels, levels, level, f, tex_info[tex, TI_WRAP_S],
                           tex_info[tex, TI_WRAP_T], u, v)


ALL_FILTERS = (1 << FILTER_NEAREST | 1 << FILTER_BILINEAR | 1 << FILTER_BICUBIC
               | 1 << FILTER_TRILINEAR | 1 << FILTER_ANISOTROPIC | 1 << FILTER_EWA)


@kernel(inline=True)
def uv_and_derivatives(b0, b1, b2, u0, u1, u2, v0, v1, v2, d1x, d2x, d1y, d2y):
    """(u, v, du/dx, dv/dx, du/dy, dv/dy) at barycentrics b0..b2 of the corner UVs (u_i, v_i),
    whose screen-space derivatives of b1 and b2 are d1x, d2x (along x) and d1y, d2y."""
    return (b0 * u0 + b1 * u1 + b2 * u2, b0 * v0 + b1 * v1 + b2 * v2,
            (u1 - u0) * d1x + (u2 - u0) * d2x, (v1 - v0) * d1x + (v2 - v0) * d2x,
            (u1 - u0) * d1y + (u2 - u0) * d2y, (v1 - v0) * d1y + (v2 - v0) * d2y)


@functools.lru_cache(maxsize=None)
def make_sample_texture(filters: int):
    """sample_texture compiled for the filters in the bit set `filters` (bit 1 << FILTER_*)
    only: a frame pays, in compile time and in branches, for the filters its textures use.
    A texture whose filter is not in the set is read with trilinear (the default filter)."""
    HAS_NEAREST = bool(filters & (1 << FILTER_NEAREST))
    HAS_BILINEAR = bool(filters & (1 << FILTER_BILINEAR))
    HAS_BICUBIC = bool(filters & (1 << FILTER_BICUBIC))
    HAS_ANISOTROPIC = bool(filters & (1 << FILTER_ANISOTROPIC))
    HAS_EWA = bool(filters & (1 << FILTER_EWA))
    # Branch conditions must be plain captured constants for Numba to prune them before typing.
    TRILINEAR_ONLY = not HAS_ANISOTROPIC
    MAGNIFY_ONLY = not (filters >> FIRST_MIP_FILTER)

    @kernel
    def sample_texture(texels, levels, tex_info, tex_lod, tex, u, v, dudx, dvdx, dudy, dvdy,
                       max_aniso):
        """Filtered linear RGB of texture `tex` at (u, v) with the filter in its tex_info row.

        u, v and their screen-space derivatives (per pixel) are float64 in texture space.
        Returns (r, g, b, wants_pyramid): the last is True when a mipmapped filter asked for a
        level above 0 while only the base level is packed (the colour is then the base
        level's). Frames never see it: flatten packs the pyramid of every texture drawn with a
        mipmapped filter.
        """
        first = tex_info[tex, TI_FIRST]
        n_levels = tex_info[tex, TI_LEVELS]
        ws = tex_info[tex, TI_WRAP_S]
        wt = tex_info[tex, TI_WRAP_T]
        mode = tex_info[tex, TI_FILTER]
        if HAS_NEAREST and mode == FILTER_NEAREST:
            r, g, b = nearest_level(texels, levels, first, ws, wt, u, v)
            return r, g, b, False
        if HAS_BILINEAR and mode == FILTER_BILINEAR:
            r, g, b = bilinear_level(texels, levels, first, ws, wt, u, v)
            return r, g, b, False
        if HAS_BICUBIC and mode == FILTER_BICUBIC:
            r, g, b = bicubic_level(texels, levels, first, ws, wt, u, v)
            return r, g, b, False
        if MAGNIFY_ONLY:  # a filter outside the set: the base level, bilinear
            r, g, b = bilinear_level(texels, levels, first, ws, wt, u, v)
            return r, g, b, False
        ux, vx, uy, vy, px, py = footprint_in_texels(levels, first, dudx, dvdx, dudy, dvdy)
        pmax = max(px, py)
        if HAS_EWA and mode == FILTER_EWA:
            # EWA is a minification filter: a footprint within one texel whose GL lambda is <= 0
            # takes the magnification filter, bilinear, as trilinear does.
            if pmax <= 1.0 and clamp_lod(
                    tex_lod, tex, math.log2(pmax) if pmax > 0.0 else -math.inf) <= 0.0:
                r, g, b = bilinear_level(texels, levels, first, ws, wt, u, v)
                return r, g, b, False
            r, g, b, lam = ewa(texels, levels, first, n_levels, ws, wt, u, v, ux, vx, uy, vy,
                               max_aniso, tex_lod, tex)
            return r, g, b, n_levels == 1 and tex_info[tex, TI_FULL_LEVELS] > 1 and lam > 0.0
        # Trilinear, and any filter on huge, inf or NaN derivatives (no probes, one lookup).
        if TRILINEAR_ONLY or mode == FILTER_TRILINEAR or not (pmax < HUGE_FOOTPRINT):
            lam = trilinear_lod(tex_lod, tex, pmax)
            wants = n_levels == 1 and tex_info[tex, TI_FULL_LEVELS] > 1 and lam > 0.0
            r, g, b = trilinear(texels, levels, first, n_levels, ws, wt, u, v,
                                min(lam, n_levels - 1.0))
            return r, g, b, wants
        # Anisotropic (EXT_texture_filter_anisotropic): N probes along the major axis, each a
        # trilinear lookup at the level of the footprint's extent divided by N.
        pmin = min(px, py)
        ratio = pmax / pmin if pmin > 0.0 else np.float64(max_aniso)
        n_probes = int(min(math.ceil(ratio), max_aniso)) if ratio > 1.0 else 1
        lam = clamp_lod(tex_lod, tex, math.log2(pmax / n_probes) if pmax > 0.0 else -math.inf)
        wants = n_levels == 1 and tex_info[tex, TI_FULL_LEVELS] > 1 and lam > 0.0
        lam = min(lam, n_levels - 1.0)
        if n_probes == 1:
            r, g, b = trilinear(texels, levels, first, n_levels, ws, wt, u, v, lam)
            return r, g, b, wants
        if px >= py:
            au = dudx
            av = dvdx
        else:
            au = dudy
            av = dvdy
        level, f = lod_levels(first, n_levels, lam)
        r, g, b = anisotropic_probes(texels, levels, level, f, ws, wt, u, v, au, av, n_probes)
        return r, g, b, wants

    return sample_texture


sample_texture = make_sample_texture(ALL_FILTERS)  # every filter: for tests and tools
