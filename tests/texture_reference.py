"""Independent float64 numpy references for texture sampling, written from the specifications
(docs/conventions.md, the GL 4.6 spec §8.14, EXT_texture_filter_anisotropic, VK_EXT_filter_cubic
and the EWA docstring of renderer/kernels/texture_sample.py), not from the kernel's code.

Coordinates are turned into texel space in exact rational arithmetic (fractions.Fraction of the
float64 u, times the integer size), so that the taps and weights of a sample at u = 1e4 + 0.3 are
those of the exact real number u, whatever the kernel's float arithmetic does.

Images are (h, w, 3) arrays with row 0 at v = 0 (rows bottom-up, as the kernel stores them).
"""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

REPEAT, CLAMP, MIRROR = 0, 1, 2
WRAPS = (REPEAT, CLAMP, MIRROR)
NEAREST, BILINEAR, BICUBIC, TRILINEAR, ANISOTROPIC, EWA = range(6)
FILTERS = (NEAREST, BILINEAR, BICUBIC, TRILINEAR, ANISOTROPIC, EWA)
TEX_INFO_FIELDS = 6  # first level, packed levels, full levels, wrap_s, wrap_t, filter


# ---------------------------------------------------------------------------------------------
# packing (the layout documented in renderer/kernels/texture_sample.py)

def pack(textures):
    """textures: list of dicts with keys
        levels   list of (h, w, 3) images, base first (only the packed ones)
        wrap_s, wrap_t, filter
        full     full pyramid level count (default: len(levels))
        lod      (bias, min, max) (default (0, 0, 1000))
    Returns texels (T, 3) float32, levels (L, 3) int64, tex_info (t, 6) int64, tex_lod (t, 3)."""
    chunks, rows = [], []
    info = np.zeros((len(textures), TEX_INFO_FIELDS), np.int64)
    lod = np.zeros((len(textures), 3), np.float64)
    offset = 0
    for t, spec in enumerate(textures):
        info[t] = (len(rows), len(spec["levels"]), spec.get("full", len(spec["levels"])),
                   spec["wrap_s"], spec["wrap_t"], spec["filter"])
        lod[t] = spec.get("lod", (0.0, 0.0, 1000.0))
        for img in spec["levels"]:
            h, w, _ = img.shape
            rows.append((offset, w, h))
            chunks.append(np.asarray(img, np.float32).reshape(-1, 3))
            offset += w * h
    texels = np.ascontiguousarray(np.concatenate(chunks), dtype=np.float32)
    return texels, np.array(rows, np.int64), info, lod


# ---------------------------------------------------------------------------------------------
# wrap modes, GL 4.6 §8.14.2 (on integer texel indices)

def wrap_ref(i, size, mode):
    i = int(i)
    if mode == REPEAT:
        return i - size * (i // size)  # Python's // floors, also for negative i
    if mode == CLAMP:
        return min(max(i, 0), size - 1)
    # MIRRORED_REPEAT: (size - 1) - mirror((i mod 2 size) - size), mirror(a) = a >= 0 ? a : -(1 + a)
    a = (i % (2 * size)) - size
    mirrored = a if a >= 0 else -(1 + a)
    return (size - 1) - mirrored


def _texel_space(u, size):
    """Exact u * size as a Fraction (u is a finite float)."""
    return Fraction(float(u)) * size


def _img64(img):
    return np.asarray(img, np.float64)


# ---------------------------------------------------------------------------------------------
# base-level filters

def nearest(img, ws, wt, u, v):
    h, w, _ = img.shape
    i = wrap_ref(math.floor(_texel_space(u, w)), w, ws)
    j = wrap_ref(math.floor(_texel_space(v, h)), h, wt)
    return _img64(img)[j, i].copy()


def bilinear(img, ws, wt, u, v):
    """GL LINEAR: tent weights of the two texel centres around the sample in each axis."""
    h, w, _ = img.shape
    x = _texel_space(u, w) - Fraction(1, 2)
    y = _texel_space(v, h) - Fraction(1, 2)
    i0, j0 = math.floor(x), math.floor(y)
    ax, ay = float(x - i0), float(y - j0)
    data = _img64(img)
    out = np.zeros(3)
    for dj, wy in ((0, 1.0 - ay), (1, ay)):
        for di, wx in ((0, 1.0 - ax), (1, ax)):
            out += wx * wy * data[wrap_ref(j0 + dj, h, wt), wrap_ref(i0 + di, w, ws)]
    return out


def catmull_rom_kernel(d):
    """Mitchell-Netravali with B = 0, C = 1/2 (Catmull-Rom), as a function of the distance d
    between the sample and a tap, in texels."""
    d = abs(d)
    if d < 1.0:
        return 1.5 * d ** 3 - 2.5 * d ** 2 + 1.0
    if d < 2.0:
        return -0.5 * d ** 3 + 2.5 * d ** 2 - 4.0 * d + 2.0
    return 0.0


def bicubic(img, ws, wt, u, v):
    """Catmull-Rom over the 4 x 4 texel centres nearest the sample (VK_EXT_filter_cubic)."""
    h, w, _ = img.shape
    x = _texel_space(u, w) - Fraction(1, 2)  # in texel-centre coordinates: centre k at k
    y = _texel_space(v, h) - Fraction(1, 2)
    i0, j0 = math.floor(x), math.floor(y)
    data = _img64(img)
    out = np.zeros(3)
    for j in range(j0 - 1, j0 + 3):
        wy = catmull_rom_kernel(float(y - j))
        for i in range(i0 - 1, i0 + 3):
            wx = catmull_rom_kernel(float(x - i))
            out += wx * wy * data[wrap_ref(j, h, wt), wrap_ref(i, w, ws)]
    return out


# ---------------------------------------------------------------------------------------------
# level of detail and the mipmapped filters

def footprint(W, H, dudx, dvdx, dudy, dvdy):
    """The two screen axes' footprint lengths in base-level texels
    (docs/conventions.md#level-of-detail)."""
    px = math.hypot(dudx * W, dvdx * H)
    py = math.hypot(dudy * W, dvdy * H)
    return px, py


def gl_clamp_lod(lam, bias, lo, hi):
    """GL: lambda = clamp(lambda_base + bias, min_lod, max_lod)."""
    return min(max(lam + bias, lo), hi)


def trilinear_at(pyr, ws, wt, u, v, lam):
    """LINEAR_MIPMAP_LINEAR at an already clamped lambda: magnification (lambda <= 0) is
    bilinear on the base; beyond the top level the top level; otherwise levels floor(lambda)
    and the next blended with weight 2^(lambda - d) - 1: linear in the footprint rho = 2^lambda
    between the levels' box widths 2^d and 2^(d + 1) (this renderer's choice, not GL's
    lambda - d; see renderer/kernels/texture_sample.trilinear)."""
    top = len(pyr) - 1
    if lam <= 0.0:
        return bilinear(pyr[0], ws, wt, u, v)
    if lam >= top:
        return bilinear(pyr[top], ws, wt, u, v)
    d = math.floor(lam)
    f = 2.0 ** lam / 2.0 ** d - 1.0
    a = bilinear(pyr[d], ws, wt, u, v)
    if f == 0.0:
        return a
    b = bilinear(pyr[d + 1], ws, wt, u, v)
    return (1.0 - f) * a + f * b


def trilinear(pyr, ws, wt, u, v, dudx, dvdx, dudy, dvdy, lod=(0.0, 0.0, 1000.0)):
    h, w, _ = pyr[0].shape
    rho = max(footprint(w, h, dudx, dvdx, dudy, dvdy))
    lam = math.log2(rho) if rho > 0 else -math.inf
    return trilinear_at(pyr, ws, wt, u, v, gl_clamp_lod(lam, *lod))


def anisotropic(pyr, ws, wt, u, v, dudx, dvdx, dudy, dvdy, max_aniso, lod=(0.0, 0.0, 1000.0)):
    """EXT_texture_filter_anisotropic: N = min(ceil(Pmax / Pmin), max_aniso) trilinear probes
    spread evenly over the major axis, at lambda = log2(Pmax / N); their mean."""
    h, w, _ = pyr[0].shape
    px, py = footprint(w, h, dudx, dvdx, dudy, dvdy)
    pmax, pmin = max(px, py), min(px, py)
    if pmax == 0.0:
        return trilinear_at(pyr, ws, wt, u, v, gl_clamp_lod(-math.inf, *lod))
    ratio = pmax / pmin if pmin > 0 else math.inf
    n = int(min(math.ceil(ratio), max_aniso))
    lam = gl_clamp_lod(math.log2(pmax / n), *lod)
    du, dv = (dudx, dvdx) if px >= py else (dudy, dvdy)
    acc = np.zeros(3)
    for i in range(n):
        t = (i + 0.5) / n - 0.5
        acc += trilinear_at(pyr, ws, wt, u + t * du, v + t * dv, lam)
    return acc / n


# EWA constants, as renderer/kernels/texture_sample.py's docstring defines the filter: the box pixel's
# variance (1/12 per axis) mapped by the Jacobian, plus the reconstruction filter's variance per
# axis -- the bilinear tent's 1/6 (the docstring's first version used the texel box's 1/12) --
# and a 3-sigma cutoff (squared Mahalanobis radius 9).
EWA_PIXEL_VARIANCE = 1.0 / 12.0
EWA_TEXEL_VARIANCE = 1.0 / 6.0
EWA_CUTOFF = 9.0


def ewa_covariance(ux, vx, uy, vy, max_aniso):
    """The footprint covariance in base texels: J (I / 12) J^T with J = [[ux, uy], [vx, vy]]
    (derivatives in base texels), its minor eigenvalue raised to major / max_aniso^2."""
    J = np.array([[ux, uy], [vx, vy]], np.float64)
    cov = J @ J.T * EWA_PIXEL_VARIANCE
    evals, evecs = np.linalg.eigh(cov)  # ascending
    evals = evals.copy()
    evals[0] = max(evals[0], evals[1] / max_aniso ** 2)
    return evecs @ np.diag(evals) @ evecs.T, evals[0]


def ewa_level(img, ws, wt, u, v, cov_base, base_size):
    """The normalised Gaussian average on one level: covariance cov_base scaled from base texels
    to this level's texels, plus the texel variance per axis; weights exp(-q/2) at every texel
    centre with q < 9 (3 sigma)."""
    h, w, _ = img.shape
    W0, H0 = base_size
    S = np.diag([w / W0, h / H0])
    cov = S @ cov_base @ S.T + np.eye(2) * EWA_TEXEL_VARIANCE
    inv = np.linalg.inv(cov)
    cx, cy = float(_texel_space(u, w)), float(_texel_space(v, h))
    rx = math.ceil(3.0 * math.sqrt(cov[0, 0])) + 2
    ry = math.ceil(3.0 * math.sqrt(cov[1, 1])) + 2
    ii = np.arange(math.floor(cx) - rx, math.floor(cx) + rx + 1)
    jj = np.arange(math.floor(cy) - ry, math.floor(cy) + ry + 1)
    I, Jg = np.meshgrid(ii, jj)
    du = I + 0.5 - cx
    dv = Jg + 0.5 - cy
    q = inv[0, 0] * du * du + 2.0 * inv[0, 1] * du * dv + inv[1, 1] * dv * dv
    inside = q < EWA_CUTOFF
    k = np.exp(-0.5 * q[inside])
    cols = np.array([wrap_ref(i, w, ws) for i in ii])
    rows = np.array([wrap_ref(j, h, wt) for j in jj])
    taps = np.asarray(img, np.float64)[rows[:, None], cols[None, :]][inside]  # (n, 3)
    return (k[:, None] * taps).sum(axis=0) / k.sum()


def ewa_natural_lod(W, H, dudx, dvdx, dudy, dvdy, max_aniso):
    """The level whose texels make the (capped) minor axis one texel long, where an axis's
    length is its standard deviation times sqrt(12) (a box pixel's width)."""
    _, minor = ewa_covariance(dudx * W, dvdx * H, dudy * W, dvdy * H, max_aniso)
    return math.log2(math.sqrt(minor / EWA_PIXEL_VARIANCE)) if minor > 0 else -math.inf


def ewa_lod(W, H, dudx, dvdx, dudy, dvdy, max_aniso, lod=(0.0, 0.0, 1000.0)):
    """The natural level, GL-clamped (bias, min, max)."""
    return gl_clamp_lod(ewa_natural_lod(W, H, dudx, dvdx, dudy, dvdy, max_aniso), *lod)


def ewa(pyr, ws, wt, u, v, dudx, dvdx, dudy, dvdy, max_aniso, lod=(0.0, 0.0, 1000.0)):
    """Two levels around the clamped lambda, blended linearly in lambda. When the level used is
    finer than the natural one (max lod, a negative bias, the top of the pyramid, a base-only
    pass), the kernel docstring's rule: the footprint shrinks to one texel across on that
    level (covariance times 4^(lambda - natural)), bounding the work. A footprint within one
    texel (rho <= 1) whose GL lambda (clamped log2(rho) + bias) is <= 0 is magnified: bilinear
    on the base level."""
    h, w, _ = pyr[0].shape
    rho = max(footprint(w, h, dudx, dvdx, dudy, dvdy))
    if rho <= 1.0 and gl_clamp_lod(math.log2(rho) if rho > 0 else -math.inf, *lod) <= 0.0:
        return bilinear(pyr[0], ws, wt, u, v)
    cov, _ = ewa_covariance(dudx * w, dvdx * h, dudy * w, dvdy * h, max_aniso)
    natural = ewa_natural_lod(w, h, dudx, dvdx, dudy, dvdy, max_aniso)
    top = len(pyr) - 1
    lam = min(max(gl_clamp_lod(natural, *lod), 0.0), top)
    if lam < natural:
        cov = cov * 4.0 ** (lam - natural)
    d = math.floor(lam)
    f = lam - d
    out = (1.0 - f) * ewa_level(pyr[d], ws, wt, u, v, cov, (w, h))
    if f > 0.0:
        out = out + f * ewa_level(pyr[d + 1], ws, wt, u, v, cov, (w, h))
    return out


# ---------------------------------------------------------------------------------------------
# mip pyramid (GL sizes, box filter by exact overlap)

def box_reduce_axis(img, axis):
    """n -> m = max(1, n // 2) texels along `axis`: destination texel i covers the source
    interval [i n / m, (i + 1) n / m). Repeating every source texel m times makes that interval
    exactly the block [i n, (i + 1) n) of the repeated axis; the block mean is the box average."""
    n = img.shape[axis]
    m = max(1, n // 2)
    rep = np.repeat(np.asarray(img, np.float64), m, axis=axis)  # length n m
    shape = list(rep.shape)
    shape[axis:axis + 1] = [m, n]
    return rep.reshape(shape).mean(axis=axis + 1)


def reference_pyramid(base):
    levels = [np.asarray(base, np.float64)]
    while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
        levels.append(box_reduce_axis(box_reduce_axis(levels[-1], 0), 1))
    return levels


def gl_level_sizes(w, h):
    sizes = [(w, h)]
    while sizes[-1] != (1, 1):
        a, b = sizes[-1]
        sizes.append((max(1, a // 2), max(1, b // 2)))
    return sizes
