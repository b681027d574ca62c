"""MSAA in the tile kernel: the samples of a row sorted into shading passes, each pixel's
partly covered background, and the weighted sum of the passes.

Each pixel shades each triangle that covers any of its samples once, at the centroid of the
samples it covers (inside the triangle, as GL's centroid sampling), weighted by its share of
the samples.
"""
import functools

from .gather import make_environment_lookups
from .jit import kernel
from .layout import M_KA, M_KS
from .setup import SUBPIXEL
from .shade import F_AO, F_DR, F_ER, F_KR, F_SR


@kernel
def combine(n, y, xc, first, F, xs, mats, materials, ambient, additive, occlusion, weight, bg_w,
            color):
    """Add each gathered pixel's shading (ka Ia + kd D + ks S, + the additive rows F_ER..F_EB,
    the environment's reflection, emission and unlit colour, when `additive`; ka Ia times the
    F_AO row when `occlusion`) times its triangle's share of the samples (weight, indexed by x - xc);
    the first pass starts from the background's share of what partial_background wrote
    (nothing where no sample is empty). materials: the (q, MATERIAL_FIELDS) table."""
    for i in range(n):
        x = xs[i]
        mat = mats[i]
        w = weight[x - xc]
        ao = F[F_AO, i] if occlusion else 1.0
        for c in range(3):
            value = (materials[mat, M_KA + c] * ambient[c] * ao + F[F_KR + c, i] * F[F_DR + c, i]
                     + materials[mat, M_KS + c] * F[F_SR + c, i])
            if additive:
                value += F[F_ER + c, i]
            if not first:
                color[y, x, c] += w * value
            elif bg_w[x - xc] > 0.0:
                color[y, x, c] = bg_w[x - xc] * color[y, x, c] + w * value
            else:
                color[y, x, c] = w * value


@functools.lru_cache(maxsize=None)
def make_partial_background(environment_format: int):
    """partial_background compiled for a flat background (environment_format -1) or an
    environment of that layout."""
    ENVIRONMENT = environment_format >= 0
    environment_row = make_environment_lookups(environment_format)[0] if ENVIRONMENT else None

    @kernel
    def partial_background(y, xc, xe, pass_sid, bg_w, grid, environment, background, color):
        """The background (flat or the environment) of the pixels of row y in [xc, xe) that
        are partly covered, for combine to weight (wholly empty pixels are the gather's)."""
        x = xc
        while x < xe:
            if not (bg_w[x - xc] > 0.0 and pass_sid[0, x - xc] >= 0):
                x += 1
                continue
            run_end = x + 1
            while run_end < xe and bg_w[run_end - xc] > 0.0 and pass_sid[0, run_end - xc] >= 0:
                run_end += 1
            if ENVIRONMENT:
                environment_row(y, x, run_end, grid, environment, color)
            else:
                for r in range(x, run_end):
                    for c in range(3):
                        color[y, r, c] = background[c]
            x = run_end

    return partial_background


@kernel
def sort_passes(xc, xe, zbuf, sid, row_base, plane, sample_offsets, pass_sid, pass_w, pass_dx,
                pass_dy, bg_w, found):
    """Sort the samples of pixels [xc, xe) of one row (sample q of pixel x at sid[q * plane +
    row_base + x]) into passes: pass p holds, for every pixel, the triangle covering its p-th
    most samples (-1: none), with its share of the samples (pass_w) and the centroid of those
    samples in pixels from the centre (pass_dx, pass_dy), where the triangle is shaded: inside
    it, as GL's centroid sampling. bg_w: each pixel's share of empty samples. Clears the
    samples read. found (4, S) int64 is scratch. Returns the number of passes needed (>= 1)."""
    S = sample_offsets.shape[0]
    inv_s = 1.0 / S
    n_pass = 1
    for x in range(xc, xe):
        i = x - xc
        distinct = 0
        empty = 0
        for q in range(S):
            at = q * plane + row_base + x
            s = sid[at]
            sid[at] = -1
            zbuf[at] = 0.0
            if s < 0:
                empty += 1
                continue
            j = 0
            while j < distinct and found[0, j] != s:
                j += 1
            if j == distinct:
                found[0, j] = s
                found[1, j] = 0
                found[2, j] = 0
                found[3, j] = 0
                distinct += 1
            found[1, j] += 1
            found[2, j] += sample_offsets[q, 0]
            found[3, j] += sample_offsets[q, 1]
        # Most samples first: the first pass writes the AOVs.
        for p in range(distinct):
            best = p
            for j in range(p + 1, distinct):
                if found[1, j] > found[1, best]:
                    best = j
            for r in range(4):
                found[r, p], found[r, best] = found[r, best], found[r, p]
            count = found[1, p]
            pass_sid[p, i] = found[0, p]
            pass_w[p, i] = count * inv_s
            pass_dx[p, i] = found[2, p] / (count * SUBPIXEL)
            pass_dy[p, i] = found[3, p] / (count * SUBPIXEL)
        for p in range(distinct, S):
            pass_sid[p, i] = -1
        bg_w[i] = empty * inv_s
        n_pass = max(n_pass, distinct)
    return n_pass
