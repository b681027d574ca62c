"""Blending in the tile kernel: a blended triangle's shaded pixels composited over the frame.

The tile kernel (renderer/kernels/tiles.py) draws a tile's ALPHA_BLEND triangles after its
opaque and masked ones, back to front (the lecture notes' painter's algorithm, where it
belongs), one at a time: each is rasterised alone against the opaque depth, gathered and lit as
the opaque pixels are, and composited here with "over". Blended surfaces write no depth.

Under MSAA the composite is per sample: each sample of a span keeps its own colour (and
coverage), starting from its pixel's resolved opaque colour, and a blended triangle changes
only the samples it covers; the pixel is their mean. A surface split into several triangles
then blends once at every sample, where compositing each triangle's share of the pixel would
blend twice along their shared edges.
"""
from .jit import kernel
from .layout import M_KA, M_KS
from .shade import F_ALPHA, F_AO, F_DR, F_ER, F_KR, F_SR
from .setup import SUBPIXEL


@kernel(inline=True)
def _shaded(F, i, c, mat, materials, ambient, additive, occlusion):
    """Channel c of gathered pixel i's shading: ka Ia (times F_AO) + kd D + ks S (+ F_ER..)."""
    ao = F[F_AO, i] if occlusion else 1.0
    value = (materials[mat, M_KA + c] * ambient[c] * ao + F[F_KR + c, i] * F[F_DR + c, i]
             + materials[mat, M_KS + c] * F[F_SR + c, i])
    if additive:
        value += F[F_ER + c, i]
    return value


@kernel
def blend_over(n, y, F, xs, mats, materials, ambient, additive, occlusion, color, alpha, aov_alpha):
    """Composite the n gathered pixels of row y over color (H, W, 3): c = a s + (1 - a) c,
    s the pixel's shading and a its alpha (the F_ALPHA row, clamped to [0, 1]). With
    `aov_alpha`, the coverage alpha (H, W) becomes a + (1 - a) alpha, so that the colour stays
    the surfaces over the background in proportion (Frame.rgba takes the background back out).
    materials: the (q, MATERIAL_FIELDS) table."""
    for i in range(n):
        x = xs[i]
        mat = mats[i]
        a = min(max(F[F_ALPHA, i], 0.0), 1.0)
        for c in range(3):
            s = _shaded(F, i, c, mat, materials, ambient, additive, occlusion)
            color[y, x, c] = a * s + (1.0 - a) * color[y, x, c]
        if aov_alpha:
            alpha[y, x] = a + (1.0 - a) * alpha[y, x]


@kernel
def start_samples(y0, y1, ox, ox1, stride, plane, n_samples, color, alpha, aov_alpha,
                  sample_color, sample_alpha):
    """Every sample of the span's pixels [ox, ox1) x [y0, y1) starts from its pixel's colour
    (and coverage, with aov_alpha): sample q of pixel (x, y) at q * plane + (y - y0) * stride
    + x - ox of sample_color (S * plane, 3) float64 and sample_alpha (S * plane,) float64."""
    for y in range(y0, y1):
        for q in range(n_samples):
            at = q * plane + (y - y0) * stride - ox
            for x in range(ox, ox1):
                for c in range(3):
                    sample_color[at + x, c] = color[y, x, c]
                if aov_alpha:
                    sample_alpha[at + x] = alpha[y, x]


@kernel
def triangle_samples(xc, xe, zbuf, sid, row_base, plane, sample_offsets, one_sid, one_dx,
                     one_dy, bits):
    """The samples one blended triangle covers in pixels [xc, xe) of a row (sample q of pixel x
    at sid[q * plane + row_base + x]): per pixel (indexed by x - xc) the triangle (one_sid,
    -1: none), the centroid of its samples in pixels from the centre (one_dx, one_dy), where it
    is shaded, and the bit set of its samples (bits). Clears the samples read."""
    S = sample_offsets.shape[0]
    for x in range(xc, xe):
        i = x - xc
        mask = 0
        count = 0
        sx = 0
        sy = 0
        s = -1
        for q in range(S):
            at = q * plane + row_base + x
            if sid[at] >= 0:
                s = sid[at]
                mask |= 1 << q
                count += 1
                sx += sample_offsets[q, 0]
                sy += sample_offsets[q, 1]
            sid[at] = -1
            zbuf[at] = 0.0
        one_sid[i] = s
        bits[i] = mask
        if count > 0:
            one_dx[i] = sx / (count * SUBPIXEL)
            one_dy[i] = sy / (count * SUBPIXEL)


@kernel
def blend_over_samples(n, y, xc, row_base, plane, n_samples, F, xs, mats, materials, ambient,
                       additive, occlusion, bits, sample_color, sample_alpha, color, alpha,
                       aov_alpha):
    """blend_over per sample: the samples of each gathered pixel that its triangle covers
    (bits, indexed by x - xc) composite its shading over their own colour (sample_color, as
    start_samples lays it out, row_base locating row y) and coverage; the pixel's colour
    (and alpha) is then the mean of its samples."""
    inv = 1.0 / n_samples
    for i in range(n):
        x = xs[i]
        mat = mats[i]
        a = min(max(F[F_ALPHA, i], 0.0), 1.0)
        mask = bits[x - xc]
        s0 = _shaded(F, i, 0, mat, materials, ambient, additive, occlusion)
        s1 = _shaded(F, i, 1, mat, materials, ambient, additive, occlusion)
        s2 = _shaded(F, i, 2, mat, materials, ambient, additive, occlusion)
        r = 0.0; g = 0.0; b = 0.0; coverage = 0.0
        for q in range(n_samples):
            at = q * plane + row_base + x
            if mask & (1 << q):
                sample_color[at, 0] = a * s0 + (1.0 - a) * sample_color[at, 0]
                sample_color[at, 1] = a * s1 + (1.0 - a) * sample_color[at, 1]
                sample_color[at, 2] = a * s2 + (1.0 - a) * sample_color[at, 2]
                if aov_alpha:
                    sample_alpha[at] = a + (1.0 - a) * sample_alpha[at]
            r += sample_color[at, 0]; g += sample_color[at, 1]; b += sample_color[at, 2]
            if aov_alpha:
                coverage += sample_alpha[at]
        color[y, x, 0] = r * inv
        color[y, x, 1] = g * inv
        color[y, x, 2] = b * inv
        if aov_alpha:
            alpha[y, x] = coverage * inv
