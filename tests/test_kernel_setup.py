"""kernels.setup.setup_triangles against an independent integer implementation of the coverage
rule of docs/conventions.md#coverage-and-the-fill-rule (8-bit sub-pixel snapping, top-left rule in
y-down screen space), and against analytic values of the 1/w and b_i/w plane equations.

Coverage of the kernel is evaluated exactly as the raster stage does: E = A*(256 i + 128) +
B*(256 j + 128) + C >= 0 for all three edges.

Most tests place vertices on the 1/256 grid with power-of-two w and image sizes, so that the
float -> fixed-point conversion is exact and the expected snapped positions are known exactly.
"""
import numpy as np
import pytest

from renderer.kernels import setup as ksetup
from renderer.tile_threads import run_workers  # the kernels run as worker threads

SUB = 256


# ----------------------------------------------------------------------------- building inputs

def clip_from_screen(X, Y, w, width, height):
    """Clip coordinates (float64, as production clips at every quality) of vertices at snapped
    screen positions X, Y (1/256 pixel, y down) with the given w. Exact when w is a power of two
    and the sizes are too."""
    X = np.asarray(X, np.float64)
    Y = np.asarray(Y, np.float64)
    w = np.broadcast_to(np.asarray(w, np.float64), X.shape)
    ndc_x = 2.0 * (X / SUB) / width - 1.0
    ndc_y = 1.0 - 2.0 * (Y / SUB) / height
    clip = np.stack([ndc_x * w, ndc_y * w, np.zeros_like(w), w], axis=1)
    return clip


def run_setup(clip, faces, width, height, cull_back=False, sub_slot=None, clipped_clip=None,
              clipped_bary=None, sub_src=None, margin=0):
    clip = np.ascontiguousarray(clip, np.float64)
    faces = np.ascontiguousarray(np.asarray(faces).reshape(-1, 3), np.int32)
    if sub_src is None:
        sub_src = np.arange(len(faces), dtype=np.int32)
    sub_src = np.asarray(sub_src, np.int32)
    k = len(sub_src)
    if sub_slot is None:
        sub_slot = np.full(k, -1, np.int32)
    if clipped_clip is None:
        clipped_clip = np.zeros((0, 3, 4), np.float64)
        clipped_bary = np.zeros((0, 3, 3), np.float64)
    corners = np.zeros((k, 3, 2), np.int32)
    bbox = np.full((k, 4), -99, np.int32)
    planes = np.full((k, 4, 3), np.nan)
    run_workers(ksetup.setup_triangles, 2, clip, faces, sub_src, np.asarray(sub_slot, np.int32),
                           np.asarray(clipped_clip, np.float64), np.asarray(clipped_bary, np.float64),
                           width, height, np.full(len(faces), cull_back, np.uint8), margin, corners,
                           bbox, planes)
    # The edge functions exactly as the raster stage derives them from the corners.
    edges = np.zeros((k, 3, 3), np.int64)
    ksetup.triangle_edges(corners, edges)
    return edges, bbox, planes


def kernel_coverage(edges_k, width, height):
    """(H, W) bool: E >= 0 on all three edges at every pixel centre, as the raster evaluates it."""
    px = (SUB * np.arange(width, dtype=np.int64) + SUB // 2)[None, :]
    py = (SUB * np.arange(height, dtype=np.int64) + SUB // 2)[:, None]
    inside = np.ones((height, width), bool)
    for e in range(3):
        A, B, C = (int(v) for v in edges_k[e])
        inside &= (A * px + B * py + C) >= 0
    return inside


def kernel_mask(edges, bbox, k, width, height):
    """What the raster draws: coverage restricted to the bounding box."""
    cov = kernel_coverage(edges[k], width, height)
    x0, x1, y0, y1 = bbox[k]
    box = np.zeros_like(cov)
    if x0 <= x1 and y0 <= y1:
        box[y0:y1 + 1, x0:x1 + 1] = True
    return cov & box


# ----------------------------------------------------------------------------- the reference rule

def reference_coverage(V, width, height):
    """(H, W) bool coverage of the triangle with integer snapped vertices V (3, 2) (1/256 px,
    y down), written from the rule's words: inside when all three edge functions are > 0, or = 0
    on a top edge (horizontal, the triangle below it) or a left edge (the triangle to its right)."""
    V = [(int(x), int(y)) for x, y in V]
    px = (SUB * np.arange(width, dtype=np.int64) + SUB // 2)[None, :]
    py = (SUB * np.arange(height, dtype=np.int64) + SUB // 2)[:, None]
    (x0, y0), (x1, y1), (x2, y2) = V
    area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
    if area == 0:
        return np.zeros((height, width), bool)
    sign = 1 if area > 0 else -1
    inside = np.ones((height, width), bool)
    for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        (xa, ya), (xb, yb), (xc, yc) = V[a], V[b], V[c]
        e = sign * ((xb - xa) * (py - ya) - (yb - ya) * (px - xa))  # > 0 on the triangle's side
        if ya == yb:
            owns = yc > ya                         # top: the triangle lies below (y down)
        else:
            # left: the third vertex lies to the right of the edge's line at its own height
            owns = ((xc - xa) * (yb - ya) - (xb - xa) * (yc - ya)) * (yb - ya) > 0
        inside &= (e > 0) | ((e == 0) & owns)
    return inside


def cross2(a, b):
    return a[0] * b[1] - a[1] * b[0]


def centre_range(lo, hi, n):
    """Pixel indices whose centre 256 i + 128 lies in [lo, hi], clamped to [0, n)."""
    idx = [i for i in range(n) if lo <= SUB * i + SUB // 2 <= hi]
    return (idx[0], idx[-1]) if idx else None


# ----------------------------------------------------------------------------- coverage

@pytest.mark.parametrize("step", [256, 128, 64, 1])
def test_random_small_triangles_match_the_top_left_rule(step):
    # Vertices on a grid of `step` sub-pixel units: step 128 puts many vertices and edges exactly
    # on pixel centres, where the tie rule decides.
    rng = np.random.default_rng(step)
    width = height = 32
    n = 600
    base = rng.integers(4 * SUB, 28 * SUB, size=(n, 1, 2))
    offs = rng.integers(-6 * SUB // step, 6 * SUB // step + 1, size=(n, 3, 2)) * step
    V = base - base % step + offs  # on the grid of `step` (pixel centres are at 128 mod 256)
    w = 2.0 ** rng.integers(-2, 3, size=(n, 3))
    clip = clip_from_screen(V[..., 0].reshape(-1), V[..., 1].reshape(-1), w.reshape(-1), width, height)
    faces = np.arange(3 * n).reshape(-1, 3)
    edges, bbox, planes = run_setup(clip, faces, width, height)
    n_ties = 0
    n_both = [0, 0]
    for k in range(n):
        ref = reference_coverage(V[k], width, height)
        got = kernel_mask(edges, bbox, k, width, height)
        assert np.array_equal(got, ref), f"triangle {k}: {V[k].tolist()}"
        area = (V[k, 1, 0] - V[k, 0, 0]) * (V[k, 2, 1] - V[k, 0, 1]) - (V[k, 1, 1] - V[k, 0, 1]) * (V[k, 2, 0] - V[k, 0, 0])
        if area != 0:
            n_both[int(area > 0)] += 1
            # Edge functions on their own (without the bbox) already give exactly the triangle.
            assert np.array_equal(kernel_coverage(edges[k], width, height), ref)
        else:
            assert bbox[k, 0] > bbox[k, 1]
        # Count the ties exercised: pixel centres exactly on an edge line.
        for a, b in ((0, 1), (1, 2), (2, 0)):
            (xa, ya), (xb, yb) = V[k, a], V[k, b]
            px = SUB * np.arange(width) + 128
            py = SUB * np.arange(height)[:, None] + 128
            n_ties += int(np.sum((xb - xa) * (py - ya) - (yb - ya) * (px - xa) == 0))
    assert min(n_both) > 100  # both orientations
    if step >= 64:
        assert n_ties > 1000


def test_snapping_rounds_to_nearest_from_arbitrary_floats():
    # Off-grid positions, non-power-of-two sizes and w: the expected snapped positions are the
    # nearest multiples of 1/256 pixel of the float64 screen position of the clip vertex.
    rng = np.random.default_rng(7)
    width, height = 40, 24
    n = 400
    sx = rng.uniform(-3, width + 3, size=(n, 1)) + rng.uniform(-4, 4, size=(n, 3))
    sy = rng.uniform(-3, height + 3, size=(n, 1)) + rng.uniform(-4, 4, size=(n, 3))
    w = rng.uniform(0.3, 7.0, size=(n, 3))
    ndc = np.stack([2 * sx / width - 1, 1 - 2 * sy / height], axis=-1)
    clip = np.concatenate([ndc * w[..., None], np.zeros((n, 3, 1)), w[..., None]], axis=-1)
    clip = clip.reshape(-1, 4)
    c64 = clip
    ref_sx = (c64[:, 0] / c64[:, 3] + 1.0) * 0.5 * width
    ref_sy = (1.0 - c64[:, 1] / c64[:, 3]) * 0.5 * height
    X = np.floor(ref_sx * SUB + 0.5).astype(np.int64).reshape(n, 3)
    Y = np.floor(ref_sy * SUB + 0.5).astype(np.int64).reshape(n, 3)
    edges, bbox, planes = run_setup(clip, np.arange(3 * n).reshape(-1, 3), width, height)
    for k in range(n):
        V = np.stack([X[k], Y[k]], axis=1)
        assert np.array_equal(kernel_mask(edges, bbox, k, width, height),
                              reference_coverage(V, width, height)), k


@pytest.mark.parametrize("margin", [0, 16 * 4, 16 * 7])
def test_bbox_with_a_margin_holds_every_pixel_with_a_covered_sample(margin):
    """With samples up to `margin` sub-pixel units from the centre on each axis (MSAA), the
    bbox is exactly the pixels whose sample square can meet the triangle's snapped extent; it
    must contain every pixel with a covered sample at any offset in that square."""
    rng = np.random.default_rng(31 + margin)
    width, height = 24, 20
    n = 150
    sx = rng.uniform(-2, width + 2, size=(n, 1)) + rng.uniform(-3, 3, size=(n, 3))
    sy = rng.uniform(-2, height + 2, size=(n, 1)) + rng.uniform(-3, 3, size=(n, 3))
    ndc = np.stack([2 * sx / width - 1, 1 - 2 * sy / height], axis=-1)
    clip = np.concatenate([ndc, np.zeros((n, 3, 1)), np.ones((n, 3, 1))], axis=-1)
    edges, bbox, _ = run_setup(clip.reshape(-1, 4), np.arange(3 * n).reshape(-1, 3), width,
                               height, margin=margin)
    offsets = range(-margin, margin + 1, 16) if margin else [0]
    drawn = extra = 0  # pixels with a covered sample; of them, with an uncovered centre
    for k in range(n):
        any_sample = np.zeros((height, width), bool)
        for dx in offsets:
            for dy in offsets:
                shifted = edges[k].copy()
                shifted[:, 2] += shifted[:, 0] * dx + shifted[:, 1] * dy
                any_sample |= kernel_coverage(shifted, width, height)
        if bbox[k, 0] > bbox[k, 1]:
            continue  # degenerate, culled or off-screen: never drawn
        ys, xs = np.nonzero(any_sample)
        drawn += len(xs)
        extra += int((any_sample & ~kernel_coverage(edges[k], width, height)).sum())
        if len(xs):
            assert bbox[k, 0] <= xs.min() and xs.max() <= bbox[k, 1], k
            assert bbox[k, 2] <= ys.min() and ys.max() <= bbox[k, 3], k
    assert drawn > 200
    assert (extra > 50) if margin else (extra == 0)  # the margin matters


def _quad_split(Va, Vb, Vc, Vd, width, height, w=1.0):
    """Two triangles (a, b, c) and (a, c, d) sharing the diagonal a-c, both windings of the second."""
    V = np.array([Va, Vb, Vc, Vd])
    clip = clip_from_screen(V[:, 0], V[:, 1], w, width, height)
    return clip, V


@pytest.mark.parametrize("quad", [
    # the shared diagonal passes through many pixel centres (centres at 256 i + 128)
    [(128, 128), (128 + 256 * 12, 128), (128 + 256 * 12, 128 + 256 * 12), (128, 128 + 256 * 12)],
    [(128, 128), (128 + 256 * 9, 128 + 256 * 2), (128 + 256 * 12, 128 + 256 * 12), (128 + 256, 128 + 256 * 9)],
    # vertical and horizontal shared edges through centres
    [(128 + 256 * 5, 128), (128 + 256 * 12, 128 + 256 * 6), (128 + 256 * 5, 128 + 256 * 13), (128, 128 + 256 * 6)],
    [(128, 128 + 256 * 5), (128 + 256 * 6, 128), (128 + 256 * 13, 128 + 256 * 5), (128 + 256 * 6, 128 + 256 * 12)],
])
@pytest.mark.parametrize("second_winding", ["same", "reversed"])
def test_shared_edge_pixels_drawn_exactly_once(quad, second_winding):
    width = height = 16
    clip, V = _quad_split(*quad, width, height)
    # b and d on opposite sides of the diagonal a-c: the two triangles do not overlap.
    assert cross2(V[2] - V[0], V[1] - V[0]) * cross2(V[2] - V[0], V[3] - V[0]) < 0
    f2 = (0, 2, 3) if second_winding == "same" else (0, 3, 2)
    edges, bbox, _ = run_setup(clip, [(0, 1, 2), f2], width, height)
    m0 = kernel_mask(edges, bbox, 0, width, height)
    m1 = kernel_mask(edges, bbox, 1, width, height)
    assert not np.any(m0 & m1)
    # The union is the quad's own coverage: nothing lost on the diagonal.
    quad_ref = reference_coverage(V[[0, 1, 2]], width, height) | reference_coverage(V[[0, 2, 3]], width, height)
    assert np.array_equal(m0 | m1, quad_ref)
    # The diagonal really passes through pixel centres that one of them owns.
    (xa, ya), (xc, yc) = V[0], V[2]
    px = SUB * np.arange(width) + 128
    py = SUB * np.arange(height)[:, None] + 128
    on_diag = ((xc - xa) * (py - ya) - (yc - ya) * (px - xa)) == 0
    on_diag &= (np.minimum(xa, xc) <= px) & (px <= np.maximum(xa, xc))
    on_diag &= (np.minimum(ya, yc) <= py) & (py <= np.maximum(ya, yc))
    on_diag_inner = on_diag.copy()
    on_diag_inner[(ya - 128) // SUB, (xa - 128) // SUB] = False
    on_diag_inner[(yc - 128) // SUB, (xc - 128) // SUB] = False
    assert on_diag_inner.sum() >= 3
    assert np.all((m0 | m1)[on_diag_inner])


@pytest.mark.parametrize("n_fan", [4, 6, 8, 12])
@pytest.mark.parametrize("reverse", [False, True])
def test_fan_around_a_vertex_on_a_pixel_centre(n_fan, reverse):
    width = height = 16
    cx, cy = 256 * 8 + 128, 256 * 8 + 128
    ang = 2 * np.pi * np.arange(n_fan) / n_fan + (0.0 if n_fan % 4 == 0 else 0.3)
    rim = np.stack([cx + np.round(6.3 * 256 * np.cos(ang)), cy + np.round(5.7 * 256 * np.sin(ang))], axis=1)
    V = np.concatenate([[[cx, cy]], rim]).astype(np.int64)
    clip = clip_from_screen(V[:, 0], V[:, 1], 1.0, width, height)
    faces = [(0, 1 + i, 1 + (i + 1) % n_fan) for i in range(n_fan)]
    if reverse:
        faces = [(a, c, b) for a, b, c in faces]
    edges, bbox, _ = run_setup(clip, faces, width, height)
    count = sum(kernel_mask(edges, bbox, k, width, height).astype(int) for k in range(n_fan))
    assert count[8, 8] == 1  # the shared vertex's pixel belongs to exactly one triangle
    assert count.max() == 1
    union_ref = np.zeros((height, width), bool)
    for f in faces:
        union_ref |= reference_coverage(V[list(f)], width, height)
    assert np.array_equal(count == 1, union_ref)


# ----------------------------------------------------------------------------- bounding boxes

def test_bbox_holds_the_covered_pixels_within_the_vertex_box():
    rng = np.random.default_rng(3)
    width, height = 32, 16
    n = 400
    # Some triangles reach off-screen on every side.
    V = rng.integers(-8 * SUB, 40 * SUB, size=(n, 1, 2)) + rng.integers(-12 * SUB, 12 * SUB, size=(n, 3, 2))
    V[::3] = V[::3] - V[::3] % 128  # many on the half-pixel grid
    clip = clip_from_screen(V[..., 0].reshape(-1), V[..., 1].reshape(-1), 1.0, width, height)
    edges, bbox, _ = run_setup(clip, np.arange(3 * n).reshape(-1, 3), width, height)
    n_empty = n_clamped = 0
    for k in range(n):
        ref = reference_coverage(V[k], width, height)
        x0, x1, y0, y1 = bbox[k]
        if ref.any():
            ys, xs = np.nonzero(ref)
            assert x0 <= xs.min() and xs.max() <= x1 and y0 <= ys.min() and ys.max() <= y1, k
        # Tight: exactly the pixel centres inside the snapped vertices' box, clamped to the screen.
        rx = centre_range(V[k, :, 0].min(), V[k, :, 0].max(), width)
        ry = centre_range(V[k, :, 1].min(), V[k, :, 1].max(), height)
        area = cross2(V[k, 1] - V[k, 0], V[k, 2] - V[k, 0])
        if rx is None or ry is None or area == 0:
            assert x0 > x1 or y0 > y1, k
            assert not ref.any()
            n_empty += 1
        else:
            # Never beyond the pixel centres of the snapped vertices' box (clamped); the
            # kernel's box is exactly that range (tighter would be allowed by its docstring,
            # "first and last covered pixel", as long as it still holds every covered pixel).
            assert rx[0] <= x0 and x1 <= rx[1] and ry[0] <= y0 and y1 <= ry[1], k
            assert 0 <= x0 and x1 < width and 0 <= y0 and y1 < height
            n_clamped += (V[k, :, 0].min() < 0) or (V[k, :, 1].max() > SUB * height)
    assert n_empty > 10 and n_clamped > 50


def test_degenerate_after_snapping_gets_an_empty_bbox():
    width = height = 16
    # Collinear; and three distinct float positions within 1/512 px of one sub-pixel point.
    V = np.array([(300, 300), (1300, 1300), (2300, 2300)], np.float64)
    clip_a = clip_from_screen(V[:, 0], V[:, 1], 1.0, width, height)
    X = 2000 + np.array([0.0, 0.3, -0.2])
    Y = 1000 + np.array([0.1, -0.4, 0.45])
    clip_b = clip_from_screen(X, Y, 1.0, width, height)
    # A huge thin one: 20 pixels long, but its vertices snap onto one line.
    X = np.array([1000.0, 6000.0, 3500.2])
    Y = np.array([1000.0, 1000.0, 1000.3])
    clip_c = clip_from_screen(X, Y, 1.0, width, height)
    clip = np.concatenate([clip_a, clip_b, clip_c])
    _, bbox, _ = run_setup(clip, [(0, 1, 2), (3, 4, 5), (6, 7, 8)], width, height)
    assert np.all(bbox[:, 0] > bbox[:, 1])


def test_back_face_cull_in_setup():
    width = height = 16
    # CCW in NDC (y up) = front; its mirror image is CW.
    V = np.array([(500, 3500), (3500, 3500), (2000, 500)], np.float64)  # y down: a, b on the bottom
    clip = clip_from_screen(V[:, 0], V[:, 1], 1.0, width, height)
    ndc = clip[:, :2] / clip[:, 3:]
    ccw = cross2(ndc[1] - ndc[0], ndc[2] - ndc[0]) > 0
    front, back = ((0, 1, 2), (0, 2, 1)) if ccw else ((0, 2, 1), (0, 1, 2))
    _, bbox_keep, _ = run_setup(clip, [front, back], width, height, cull_back=False)
    _, bbox_cull, _ = run_setup(clip, [front, back], width, height, cull_back=True)
    assert np.all(bbox_keep[:, 0] <= bbox_keep[:, 1])
    assert bbox_cull[0, 0] <= bbox_cull[0, 1]
    assert bbox_cull[1, 0] > bbox_cull[1, 1]


# ----------------------------------------------------------------------------- plane equations

def _eval(plane, x, y):
    return plane[0] * x + plane[1] * y + plane[2]


@pytest.mark.parametrize("seed", [0, 1])
def test_planes_at_the_snapped_vertices(seed):
    rng = np.random.default_rng(seed)
    width, height = 48, 40
    n = 200
    sx = rng.uniform(0, width, size=(n, 1)) + rng.uniform(-6, 6, size=(n, 3))
    sy = rng.uniform(0, height, size=(n, 1)) + rng.uniform(-6, 6, size=(n, 3))
    w = rng.uniform(0.2, 50.0, size=(n, 3))
    ndc = np.stack([2 * sx / width - 1, 1 - 2 * sy / height], axis=-1)
    # z: the eye-space depth (clip_transform), here unrelated to w so that d/w is a plane of its own.
    z = rng.uniform(0.1, 60.0, size=(n, 3, 1))
    clip = np.concatenate([ndc * w[..., None], z, w[..., None]], axis=-1)
    clip = clip.reshape(-1, 4)
    c64 = clip.reshape(n, 3, 4)
    X = np.floor((c64[..., 0] / c64[..., 3] + 1) * 0.5 * width * SUB + 0.5)
    Y = np.floor((1 - c64[..., 1] / c64[..., 3]) * 0.5 * height * SUB + 0.5)
    edges, bbox, planes = run_setup(clip, np.arange(3 * n).reshape(-1, 3), width, height)
    checked = 0
    for k in range(n):
        area = (X[k, 1] - X[k, 0]) * (Y[k, 2] - Y[k, 0]) - (Y[k, 1] - Y[k, 0]) * (X[k, 2] - X[k, 0])
        if area == 0 or bbox[k, 0] > bbox[k, 1]:
            continue
        iw = 1.0 / c64[k, :, 3]
        for j in range(3):
            x, y = X[k, j] / SUB, Y[k, j] / SUB
            scale = iw.max()
            np.testing.assert_allclose(_eval(planes[k, 0], x, y), iw[j], rtol=0, atol=1e-9 * scale)
            np.testing.assert_allclose(_eval(planes[k, 1], x, y), iw[j] * (j == 1), rtol=0, atol=1e-9 * scale)
            np.testing.assert_allclose(_eval(planes[k, 2], x, y), iw[j] * (j == 2), rtol=0, atol=1e-9 * scale)
            dw = c64[k, :, 2] / c64[k, :, 3]
            np.testing.assert_allclose(_eval(planes[k, 3], x, y), dw[j], rtol=0, atol=1e-9 * dw.max())
        # Inside: perspective-correct barycentrics from the screen-space ones.
        lam = rng.dirichlet((1, 1, 1), size=20)
        px = lam @ (X[k] / SUB)
        py = lam @ (Y[k] / SUB)
        b_ref = lam * iw
        b_ref /= b_ref.sum(axis=1, keepdims=True)
        d = _eval(planes[k, 0], px, py)
        np.testing.assert_allclose(_eval(planes[k, 1], px, py) / d, b_ref[:, 1], atol=1e-9)
        np.testing.assert_allclose(_eval(planes[k, 2], px, py) / d, b_ref[:, 2], atol=1e-9)
        checked += 1
    assert checked > 150


def test_planes_of_clipped_subtriangles_use_the_stored_barycentrics():
    width = height = 32
    # A sub-triangle whose vertices carry barycentrics in a (fictitious) source triangle.
    Vs = np.array([(1000.0, 1200.0), (6000.0, 2000.0), (3000.0, 7000.0)])
    w = np.array([0.5, 2.0, 8.0])
    cc = clip_from_screen(Vs[:, 0], Vs[:, 1], w, width, height)[None]  # (1, 3, 4)
    bary = np.array([[[0.2, 0.3, 0.5], [0.0, 0.9, 0.1], [0.6, 0.0, 0.4]]], np.float64)
    dummy_clip = np.zeros((3, 4), np.float64)
    for order in ((0, 1, 2), (0, 2, 1)):  # both windings
        cco = cc[:, list(order)]
        bo = bary[:, list(order)]
        edges, bbox, planes = run_setup(dummy_clip, [(0, 1, 2)], width, height, sub_src=[0],
                                        sub_slot=[0], clipped_clip=cco, clipped_bary=bo)
        assert bbox[0, 0] <= bbox[0, 1]
        for jj, j in enumerate(order):
            x, y = Vs[j] / SUB
            iw = 1.0 / w[j]
            np.testing.assert_allclose(_eval(planes[0, 0], x, y), iw, rtol=1e-12)
            np.testing.assert_allclose(_eval(planes[0, 1], x, y), bary[0, j, 1] * iw, rtol=1e-12, atol=1e-15)
            np.testing.assert_allclose(_eval(planes[0, 2], x, y), bary[0, j, 2] * iw, rtol=1e-12, atol=1e-15)
        # Coverage is the sub-triangle's own.
        ref = reference_coverage(Vs.astype(np.int64), width, height)
        assert np.array_equal(kernel_mask(edges, bbox, 0, width, height), ref)


def test_depth_plane_is_exactly_one_in_perspective_and_the_depth_in_orthographic():
    """Plane 3 is d/w (d = clip z, the eye-space depth). A perspective camera has z = w, so the
    plane is exactly (0, 0, 1) and the raster's 1/d is plane 0 untouched; an orthographic one
    has w = 1, so plane 3 is the depth plane itself and plane 0 the constant 1."""
    rng = np.random.default_rng(5)
    width, height, n = 40, 30, 100
    sx = rng.uniform(0, width, size=(n, 1)) + rng.uniform(-5, 5, size=(n, 3))
    sy = rng.uniform(0, height, size=(n, 1)) + rng.uniform(-5, 5, size=(n, 3))
    ndc = np.stack([2 * sx / width - 1, 1 - 2 * sy / height], axis=-1)
    w = rng.uniform(0.2, 50.0, size=(n, 3, 1))
    faces = np.arange(3 * n).reshape(-1, 3)
    persp = np.concatenate([ndc * w, w, w], axis=-1).reshape(-1, 4)
    _, bbox, planes = run_setup(persp, faces, width, height)
    drawn = bbox[:, 0] <= bbox[:, 1]
    assert drawn.sum() > 50
    assert np.all(planes[drawn, 3] == (0.0, 0.0, 1.0))
    d = rng.uniform(0.5, 20.0, size=(n, 3, 1))
    ortho = np.concatenate([ndc, d, np.ones((n, 3, 1))], axis=-1).reshape(-1, 4)
    _, bbox, planes = run_setup(ortho, faces, width, height)
    drawn = bbox[:, 0] <= bbox[:, 1]
    assert np.all(planes[drawn, 0] == (0.0, 0.0, 1.0))
    X = np.floor(sx * SUB + 0.5) / SUB
    Y = np.floor(sy * SUB + 0.5) / SUB
    for k in np.nonzero(drawn)[0]:
        np.testing.assert_allclose(_eval(planes[k, 3], X[k], Y[k]), d[k, :, 0], rtol=1e-12)
