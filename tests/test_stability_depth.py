"""Stability: depth fighting. The closest separation of two parallel, camera-facing planes that
the z-buffer still orders correctly, at distances 1 to 1e4.

Two screen-filling quads, the near one at eye depth d (red) and the far one at d + s (green), are
drawn in both orders (near first, near second) with znear = 0.01 and zfar = None (infinite) or
1e5. "Correct" means every pixel shows the near quad in both orders. Correctness is monotone in
s (rounding is monotone), so the smallest correct s is found by bisection, to 0.1 %.

The bound: the buffer holds 1/w in float32 (README, "Depth precision"; renderer/kernels/tiles.py), w the
float32 clip w. The far plane is told apart once float32(1/w_far) < float32(1/w_near). The
float32 spacing of 1/w is at most 2^-23 (1/d) relative, so w_far - w_near >= 2^-23 d (to first
order) always separates them; w_near = float32(d) and w_far = float32(d + s) are each within half
a float32 spacing, <= 2^-24 d, of the exact depths. So s = 2^-23 d + 2 * 2^-24 d = 2^-22 d
(~2.4e-7 d) is always enough: the found s is asserted <= 2^-22 d at every distance, for zfar None
and 1e5. The README's "about 2^-23 d" is this guarantee up to the rounding of w; the measured
values are 0.3-0.5 of 2^-23 d (a typical pair of roundings, not the worst). For comparison, a
float32 buffer of NDC z would need ~6e-8 d^2 / znear, 0.06 at d = 100 (tests/test_accuracy.py).

Measured (this machine; the same for zfar None and 1e5, since 1/w does not depend on zfar, and
equal to the float32 model's prediction):

| d     | found s   | s / d    | s / (2^-23 d) | bound 2^-22 d |
|-------|-----------|----------|---------------|---------------|
| 1     | 5.966e-08 | 5.97e-08 | 0.50          | 2.38e-07      |
| 10    | 4.771e-07 | 4.77e-08 | 0.40          | 2.38e-06      |
| 100   | 3.818e-06 | 3.82e-08 | 0.32          | 2.38e-05      |
| 1000  | 3.055e-05 | 3.06e-08 | 0.26          | 2.38e-04      |
| 10000 | 4.885e-04 | 4.89e-08 | 0.41          | 2.38e-03      |

(The values printed by the test with -s are the authoritative ones.)
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import renderer as rd
from stability_scenes import unlit

DISTANCES = [1.0, 10.0, 100.0, 1e3, 1e4]
ZNEAR = 0.01
W = H = 16
YFOV = math.radians(60)
NEAR_RGB = np.float32([1, 0, 0])


def quad(depth, rgb):
    """A camera-facing square at eye depth `depth`, overhanging the view by half its width."""
    e = 1.5 * math.tan(YFOV / 2) * depth
    verts = [[-e, -e, -depth], [e, -e, -depth], [e, e, -depth], [-e, e, -depth]]
    return rd.Mesh(verts, [[0, 1, 2], [0, 2, 3]], material=unlit(rgb))


def shows_near(d, s, zfar):
    """True when the near quad (depth d) wins every pixel over the far one (d + s), in both
    drawing orders."""
    cam = rd.Camera(pose=np.eye(4), yfov=YFOV, znear=ZNEAR, zfar=zfar)
    for near_first in (True, False):
        scene = rd.Scene(ambient=(1, 1, 1))
        near, far = quad(d, (1, 0, 0)), quad(d + s, (0, 1, 0))
        for m in ((near, far) if near_first else (far, near)):
            scene.add(m)
        frame = rd.render(scene, cam, width=W, height=H, shading="flat", threads=1)   # tiny frames
        near_ids = (0, 1) if near_first else (2, 3)
        if not (np.isin(frame.triangle_id, near_ids).all() and np.all(frame.color == NEAR_RGB)):
            return False
        np.testing.assert_allclose(frame.depth, d, rtol=2e-7)      # the depth of the near plane
    return True


def float32_model(d, s):
    """The prediction from float32 1/w alone: w rounded to float32, 1/w in float64, rounded."""
    inv = lambda depth: np.float32(1.0 / np.float64(np.float32(depth)))
    return inv(d) > inv(d + s)


def smallest_separation(d, correct):
    lo, hi = 0.0, d * 1e-3
    assert correct(d, hi) and not correct(d, lo)                 # a tie (s = 0) shows the first drawn
    while hi - lo > 1e-3 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if correct(d, mid) else (mid, hi)
    return hi


@pytest.fixture(scope="module")
def separation_table():
    table = {}
    for zfar in (None, 1e5):
        for d in DISTANCES:
            table[zfar, d] = smallest_separation(d, lambda d_, s: shows_near(d_, s, zfar))
    predicted = {d: smallest_separation(d, float32_model) for d in DISTANCES}
    lines = ["", "[depth fighting] smallest separation that renders correctly (znear 0.01, both orders):",
             "| d | found s (zfar None) | found s (zfar 1e5) | s / d | s / (2^-23 d) | float32 model |",
             "|---|---|---|---|---|---|"]
    for d in DISTANCES:
        s = table[None, d]
        lines.append(f"| {d:g} | {s:.3e} | {table[1e5, d]:.3e} | {s / d:.3e} | {s / (2.0 ** -23 * d):.2f} | "
                     f"{predicted[d]:.3e} |")
    print("\n".join(lines))
    return table, predicted


@pytest.mark.parametrize("d", DISTANCES)
def test_depth_separation_is_within_float32_precision_of_1_over_w(separation_table, d):
    """At distance d the smallest separation ordered correctly in both drawing orders is
    <= 2^-22 d (2.4e-7 d: 2.4e-5 at d = 100, 2.4e-3 at 1e4), for zfar None and zfar 1e5; every
    probe of the bisection also checks the near plane's depth (rtol 2e-7)."""
    table, predicted = separation_table
    bound = 2.0 ** -22 * d
    for zfar in (None, 1e5):
        s = table[zfar, d]
        assert s <= bound, f"d = {d:g}, zfar = {zfar}: needs s = {s:.3e} > 2^-22 d = {bound:.3e}"
    assert predicted[d] <= bound                                 # the model agrees with the bound


def test_depth_separation_does_not_depend_on_zfar(separation_table):
    """1/w is independent of the projection's z terms: the table is identical for zfar None and
    zfar 1e5 (to the bisection's 0.1 %)."""
    table, _ = separation_table
    for d in DISTANCES:
        a, b = table[None, d], table[1e5, d]
        assert abs(a - b) <= 2e-3 * max(a, b), (d, a, b)
