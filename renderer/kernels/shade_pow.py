"""A vectorisable x^p for x in [0, 1], the specular lobe max(0, n.h)^p of Blinn-Phong.

libm's pow is a scalar call that stops LLVM from vectorising the lighting loop, and costs more
than the rest of a point light's evaluation. This computes 2^(p log2 x) on whole arrays with
integer bit fields (exponent and mantissa) and two short polynomials, in float64:
  log2 x: x = 2^e m with m in [sqrt(1/2), sqrt(2)), log m = 2 atanh(t), t = (m - 1)/(m + 1),
          |t| < 0.172, the series to t^15: truncation below 3e-14;
  2^y:    y = n + f with n = round(y), |f| <= 1/2, e^(f ln 2) as Taylor to degree 12:
          truncation below 1e-14; 2^n built in the exponent field.
The relative error is below 1e-12 for |p log2 x| < 1000 and grows as 1e-15 |p log2 x| beyond
(tests/test_kernel_shade_pow.py checks it against math.pow). Results under 2^-1022 flush to 0.
"""
import numpy as np
from .jit import kernel

LN2 = 0.6931471805599453
INV_LN2_X2 = 2.0 / LN2
SQRT2 = 1.4142135623730951
MANTISSA = 0x000FFFFFFFFFFFFF
ONE_BITS = 0x3FF0000000000000


@kernel(inline=True)
def pow_unit(x, p, out, n, scratch_i, scratch_f):
    """out[i] = x[i] ** p[i] for i < n, with x in [0, 1] and p >= 0 (float64 arrays);
    0 ** 0 = 1 as in math.pow. scratch_i (int64) and scratch_f (float64) hold n entries each."""
    xi = x.view(np.int64)
    mf = scratch_i.view(np.float64)
    # Split x = 2^e * m; zeros and subnormals are handled after the polynomials.
    for i in range(n):
        b = xi[i]
        scratch_f[i] = np.float64(((b >> 52) & 0x7FF) - 1023)
        scratch_i[i] = (b & MANTISSA) | ONE_BITS
    for i in range(n):
        m = mf[i]
        e = scratch_f[i]
        big = m > SQRT2
        m = m * 0.5 if big else m
        e = e + 1.0 if big else e
        t = (m - 1.0) / (m + 1.0)
        t2 = t * t
        series = t * (1.0 + t2 * (1.0 / 3 + t2 * (1.0 / 5 + t2 * (1.0 / 7 + t2 * (1.0 / 9 + t2 * (
            1.0 / 11 + t2 * (1.0 / 13 + t2 * (1.0 / 15))))))))
        y = p[i] * (e + INV_LN2_X2 * series)
        y = max(y, -1022.0)
        k = np.floor(y + 0.5)
        z = (y - k) * LN2
        poly = 1.0 + z * (1.0 + z * (1.0 / 2 + z * (1.0 / 6 + z * (1.0 / 24 + z * (1.0 / 120 + z * (
            1.0 / 720 + z * (1.0 / 5040 + z * (1.0 / 40320 + z * (1.0 / 362880 + z * (
                1.0 / 3628800 + z * (1.0 / 39916800 + z * (1.0 / 479001600))))))))))))
        out[i] = poly
        scratch_f[i] = k
    for i in range(n):
        scratch_i[i] = (np.int64(scratch_f[i]) + 1023) << 52
    for i in range(n):
        v = out[i] * mf[i]
        if scratch_f[i] <= -1022.0 or x[i] < 2.2250738585072014e-308:
            v = 0.0
        if p[i] == 0.0:
            v = 1.0
        out[i] = v
