"""Environment maps (renderer.environment, renderer/kernels/environment_sample.py) against independent
float64 numpy references written here:

- the cube face table is written out below as face frames (S, T, M) with sc = S·d, tc = T·d,
  |ma| = M·d (OpenGL 4.6 §8.13, table 8.19); seamless bilinear is checked against faces padded
  with a one-texel border obtained by FOLDING the unfolded cube along its edges (the kernel
  instead projects each tap's direction from the centre), corners as the mean of three;
- lat-long and sphere-map coordinates are the formulas of docs/conventions.md#environment-maps,
  evaluated here;
- levels of detail are checked against finite differences of those coordinates;
- cross layouts are checked to be nets of the cube under the face table, independently of the
  loader, and the loader against them;
- Radiance .hdr files are written by hand here (flat RGBE); OpenEXR files by the OpenEXR
  library (tests/test_image_decode.py tests both decoders in depth).

"Probe" images hold their own texel coordinates (R = column + 0.5, G = row from the top + 0.5),
so a bilinear lookup returns the sampled position in texels exactly.
"""
from __future__ import annotations

import math
import sys

import imageio.v3 as iio
import numpy as np
import pytest

from renderer.kernels import environment_sample as ks
from renderer.environment import Environment

N = 8
FACE_NAMES = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")
# (S, T, M) per face, GL order: sc = S·d, tc = T·d, |ma| = M·d.
FRAMES = np.array([
    [(0, 0, -1), (0, -1, 0), (1, 0, 0)],    # +X: sc = -rz, tc = -ry
    [(0, 0, 1), (0, -1, 0), (-1, 0, 0)],    # -X: sc = +rz, tc = -ry
    [(1, 0, 0), (0, 0, 1), (0, 1, 0)],      # +Y: sc = +rx, tc = +rz
    [(1, 0, 0), (0, 0, -1), (0, -1, 0)],    # -Y: sc = +rx, tc = -rz
    [(1, 0, 0), (0, -1, 0), (0, 0, 1)],     # +Z: sc = +rx, tc = -ry
    [(-1, 0, 0), (0, -1, 0), (0, 0, -1)],   # -Z: sc = -rx, tc = -ry
], dtype=np.float64)
AXES = np.array([(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)], np.float64)


# ------------------------------------------------------------------------------------------------
# references


def ref_face(d):
    ax, ay, az = np.abs(d)
    if az >= ay and az >= ax:
        return 4 if d[2] >= 0 else 5
    if ay >= ax:
        return 2 if d[1] >= 0 else 3
    return 0 if d[0] >= 0 else 1


def ref_face_uv(d, face=None):
    d = np.asarray(d, np.float64)
    f = ref_face(d) if face is None else face
    S, T, M = FRAMES[f]
    ma = M @ d
    return f, 0.5 * (S @ d / ma + 1.0), 0.5 * (T @ d / ma + 1.0)


def face_point(f, sc, tc):
    S, T, M = FRAMES[f]
    return sc * S + tc * T + M


def fold_texel(faces, f, i, j):
    """The texel across an edge for a tap (i, j) off exactly one edge of face f: its centre on
    the unfolded plane of f, folded over the cube's edge onto the neighbouring face."""
    n = faces[0].shape[0]
    sc = 2.0 * (i + 0.5) / n - 1.0
    tc = 2.0 * (j + 0.5) / n - 1.0
    S, T, M = FRAMES[f]
    if abs(sc) > 1.0:
        out, edge = abs(sc) - 1.0, np.sign(sc) * S
        q = np.sign(sc) * S + tc * T + M
    else:
        out, edge = abs(tc) - 1.0, np.sign(tc) * T
        q = sc * S + np.sign(tc) * T + M
    p = q - out * M  # folded onto the neighbour, whose outward axis is `edge`
    g = int(np.flatnonzero(np.all(FRAMES[:, 2] == edge, axis=1))[0])
    Sg, Tg, _ = FRAMES[g]
    ig = min(max(int(math.floor((Sg @ p + 1.0) / 2.0 * n)), 0), n - 1)
    jg = min(max(int(math.floor((Tg @ p + 1.0) / 2.0 * n)), 0), n - 1)
    return faces[g][jg, ig]


def padded_faces(faces):
    """(6, n + 2, n + 2, 3): each face (rows by t) with its one-texel border from the folded
    neighbours; a corner of the border is the mean of the three texels at that cube corner."""
    faces = [np.asarray(f, np.float64) for f in faces]
    n = faces[0].shape[0]
    pad = np.zeros((6, n + 2, n + 2, 3))
    for f in range(6):
        pad[f, 1:-1, 1:-1] = faces[f]
        for k in range(n):
            for i, j in ((-1, k), (n, k), (k, -1), (k, n)):
                pad[f, j + 1, i + 1] = fold_texel(faces, f, i, j)
        for i in (-1, n):
            for j in (-1, n):
                ic, jc = min(max(i, 0), n - 1), min(max(j, 0), n - 1)
                pad[f, j + 1, i + 1] = (faces[f][jc, ic] + pad[f, jc + 1, i + 1]
                                        + pad[f, j + 1, ic + 1]) / 3.0
    return pad


def ref_bilinear_padded(pad, f, s, t):
    n = pad.shape[1] - 2
    x, y = s * n - 0.5, t * n - 0.5
    i0, j0 = int(math.floor(x)), int(math.floor(y))
    ax, ay = x - i0, y - j0
    p = pad[f]
    return ((1 - ax) * (1 - ay) * p[j0 + 1, i0 + 1] + ax * (1 - ay) * p[j0 + 1, i0 + 2]
            + (1 - ax) * ay * p[j0 + 2, i0 + 1] + ax * ay * p[j0 + 2, i0 + 2])


def ref_cube_bilinear(pad, d):
    f, s, t = ref_face_uv(d)
    return ref_bilinear_padded(pad, f, s, t)


def ref_clamped_cube_bilinear(faces, d):
    """A cube lookup that is NOT seamless (taps clamped to the face): the continuity test must
    catch it."""
    f, s, t = ref_face_uv(d)
    img = np.asarray(faces[f], np.float64)
    n = img.shape[0]
    x, y = s * n - 0.5, t * n - 0.5
    i0, j0 = int(math.floor(x)), int(math.floor(y))
    ax, ay = x - i0, y - j0
    c = lambda k: min(max(k, 0), n - 1)  # noqa: E731
    return ((1 - ax) * (1 - ay) * img[c(j0), c(i0)] + ax * (1 - ay) * img[c(j0), c(i0 + 1)]
            + (1 - ax) * ay * img[c(j0 + 1), c(i0)] + ax * ay * img[c(j0 + 1), c(i0 + 1)])


def ref_latlong_uv(d):
    d = np.asarray(d, np.float64)
    d = d / np.linalg.norm(d)
    return 0.5 + math.atan2(d[0], -d[2]) / (2 * math.pi), 0.5 + math.asin(d[1]) / math.pi


def ref_spheremap_uv(d):
    r = np.asarray(d, np.float64)
    r = r / np.linalg.norm(r)
    m = 2.0 * math.sqrt(r[0] ** 2 + r[1] ** 2 + (r[2] + 1.0) ** 2)
    return r[0] / m + 0.5, r[1] / m + 0.5


def ref_image_bilinear(img, u, v, wrap_u):
    """Bilinear on an image stored top row first, at (u, v) with v = 1 the top row."""
    img = np.asarray(img, np.float64)
    h, w = img.shape[:2]
    x, y = u * w - 0.5, (1.0 - v) * h - 0.5
    i0, j0 = int(math.floor(x)), int(math.floor(y))
    ax, ay = x - i0, y - j0
    ci = (lambda k: k % w) if wrap_u else (lambda k: min(max(k, 0), w - 1))
    cj = lambda k: min(max(k, 0), h - 1)  # noqa: E731
    return ((1 - ax) * (1 - ay) * img[cj(j0), ci(i0)] + ax * (1 - ay) * img[cj(j0), ci(i0 + 1)]
            + (1 - ax) * ay * img[cj(j0 + 1), ci(i0)] + ax * ay * img[cj(j0 + 1), ci(i0 + 1)])


def rot_y(degrees):
    a = math.radians(degrees)
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def probe(h, w, b=0.0):
    img = np.zeros((h, w, 3), np.float32)
    img[:, :, 0] = np.arange(w)[None, :] + 0.5
    img[:, :, 1] = np.arange(h)[:, None] + 0.5
    img[:, :, 2] = b
    return img


def random_faces(n=N, seed=1):
    rng = np.random.default_rng(seed)
    return [rng.random((n, n, 3)).astype(np.float32) for _ in range(6)]


def unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


# ------------------------------------------------------------------------------------------------
# cube face selection and coordinates


def test_axis_directions_hit_face_centres():
    for f, d in enumerate(AXES):
        face, s, t = ks.cube_face_uv(*d)
        assert (face, s, t) == (f, 0.5, 0.5)
        assert ref_face_uv(d) == (f, 0.5, 0.5)
    env = Environment([probe(N, N, b=k) for k in range(6)], format="faces")
    got = env.sample(AXES)
    assert np.array_equal(got, np.array([[N / 2, N / 2, k] for k in range(6)]))


def test_face_uv_matches_the_gl_table():
    rng = np.random.default_rng(0)
    dirs = rng.normal(size=(2000, 3)) * rng.choice([1e-3, 1.0, 1e3], size=(2000, 1))
    for d in dirs:
        assert ks.cube_face_uv(*d) == pytest.approx(ref_face_uv(d), abs=1e-14)


def test_ties_go_z_over_y_over_x():
    cases = {(1, 1, 1): 4, (1, 1, -1): 5, (1, 1, 0): 2, (-1, -1, 0): 3, (0, -1, 1): 4,
             (-1, 0, -1): 5, (1, -1, 0): 3, (-1, 1, 0): 2}
    for d, face in cases.items():
        assert ks.cube_face_uv(*map(float, d))[0] == face, d


def test_t_runs_down_the_face_image_and_s_to_the_right():
    env = Environment([probe(N, N, b=k) for k in range(6)], format="faces")
    # Slightly up (+Y) from +Z reads nearer the top row; slightly +X reads to the right.
    up, right = env.sample([(0, 0.2, 1), (0.2, 0, 1)])
    assert up[2] == 4 and up[1] < N / 2 and up[0] == N / 2
    assert right[2] == 4 and right[0] > N / 2 and right[1] == N / 2
    # +Y face: +Z is at its bottom (t = 1) and +X at its right.
    toward_z, toward_x = env.sample([(0, 1, 0.2), (0.2, 1, 0)])
    assert toward_z[2] == 2 and toward_z[1] > N / 2
    assert toward_x[2] == 2 and toward_x[0] > N / 2


# ------------------------------------------------------------------------------------------------
# seamless bilinear


def _edge_directions(count, spread, rng):
    """Random directions within `spread` (in face units) of a cube edge or corner."""
    dirs = []
    for _ in range(count):
        a = rng.choice([-1.0, 1.0], size=3)
        k = rng.integers(3)
        a[k] = rng.uniform(-1, 1)  # along an edge
        if rng.random() < 0.3:
            a[k] = np.sign(a[k])  # at a corner
        dirs.append(a + rng.uniform(-spread, spread, size=3))
    return np.array(dirs)


def test_seamless_bilinear_matches_folded_reference():
    faces = random_faces()
    pad = padded_faces(faces)
    env = Environment(faces, format="faces")
    rng = np.random.default_rng(3)
    dirs = np.vstack([rng.normal(size=(500, 3)), _edge_directions(1500, 0.2, rng),
                      _edge_directions(500, 0.02, rng)])
    got = env.sample(dirs)
    want = np.array([ref_cube_bilinear(pad, d) for d in dirs])
    assert np.max(np.abs(got - want)) < 1e-6


def test_cube_corners_read_the_mean_of_their_three_texels():
    faces = random_faces()
    env = Environment(faces, format="faces")
    # Texel centre directions of every face, to find the three texels nearest each corner.
    centres, values = [], []
    c = 2.0 * (np.arange(N) + 0.5) / N - 1.0
    for f in range(6):
        for j in range(N):
            for i in range(N):
                centres.append(face_point(f, c[i], c[j]))
                values.append(faces[f][j, i])
    centres, values = unit(np.array(centres)), np.array(values, np.float64)
    for corner in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T:
        nearest = np.argsort(-(centres @ unit(corner)))[:3]
        assert np.allclose(env.sample([corner])[0], values[nearest].mean(axis=0), atol=1e-6)


EDGES = [(a, b, sa, sb) for a, b in ((0, 1), (0, 2), (1, 2)) for sa in (-1, 1) for sb in (-1, 1)]


def _sweep(a, b, sa, sb, h, steps=4001):
    """Directions crossing the edge between faces sa·e_a and sb·e_b at height h along the
    third axis, from well inside one face to well inside the other."""
    c = 3 - a - b
    tau = np.linspace(-0.4, 0.4, steps)
    d = np.zeros((steps, 3))
    d[:, a] = sa * (1.0 + tau)
    d[:, b] = sb * (1.0 - tau)
    d[:, c] = h
    return d


def _max_jump(values, dirs, n):
    """The largest step between neighbouring samples, and the largest allowed by the bilinear
    slope: |Δf| <= (value range) * (|Δx| + |Δy|) in texels, taken between samples on one face."""
    steps = np.abs(np.diff(values, axis=0)).max(axis=1)
    uv = [ref_face_uv(d) for d in dirs]
    texel_steps = [n * (abs(p[1] - q[1]) + abs(p[2] - q[2])) for p, q in zip(uv, uv[1:])
                   if p[0] == q[0]]
    return steps.max(), max(texel_steps)


@pytest.mark.parametrize("a, b, sa, sb", EDGES)
def test_bilinear_is_continuous_across_each_of_the_12_edges(a, b, sa, sb):
    faces = random_faces(seed=7)
    env = Environment(faces, format="faces")
    value_range = 1.0
    for h in (0.05, -0.5, 0.93):
        dirs = _sweep(a, b, sa, sb, h)
        faces_hit = {ref_face(d) for d in dirs}
        assert len(faces_hit) == 2  # the sweep does cross this edge
        jump, texel_step = _max_jump(env.sample(dirs), dirs, N)
        assert jump <= 1.05 * value_range * texel_step, (h, jump, texel_step)
        # The same check flags a sampler that clamps at face edges (it has teeth).
        naive = np.array([ref_clamped_cube_bilinear(faces, d) for d in dirs])
        naive_jump, _ = _max_jump(naive, dirs, N)
        assert naive_jump > 5 * value_range * texel_step


def test_one_texel_faces_and_coarse_levels_stay_seamless():
    faces = [np.full((1, 1, 3), k, np.float32) for k in range(6)]
    env = Environment(faces, format="faces")
    pad = padded_faces(faces)
    rng = np.random.default_rng(5)
    dirs = rng.normal(size=(300, 3))
    assert np.allclose(env.sample(dirs), [ref_cube_bilinear(pad, d) for d in dirs], atol=1e-6)


# ------------------------------------------------------------------------------------------------
# lat-long and sphere maps


def test_latlong_known_directions():
    h, w = 16, 32
    env = Environment(probe(h, w), format="latlong")
    centre, up, plus_x, minus_x, down = env.sample([(0, 0, -1), (0, 1, 0), (1, 0, 0), (-1, 0, 0),
                                                    (0, -1, 0)])
    assert tuple(centre[:2]) == (w / 2, h / 2)       # the image centre looks down -Z
    assert up[1] == 0.5                              # straight up: the top row
    assert down[1] == h - 0.5                        # straight down: the bottom row
    assert plus_x[:2] == pytest.approx((0.75 * w, h / 2), abs=1e-9)
    assert minus_x[:2] == pytest.approx((0.25 * w, h / 2), abs=1e-9)
    assert ks.latlong_uv(1.0, 0.0, 0.0) == pytest.approx((0.75, 0.5), abs=1e-15)
    assert ks.latlong_uv(-1.0, 0.0, 0.0) == pytest.approx((0.25, 0.5), abs=1e-15)
    assert ks.latlong_uv(0.0, 0.0, -1.0) == (0.5, 0.5)


def test_latlong_bilinear_matches_reference_and_wraps():
    rng = np.random.default_rng(11)
    img = rng.random((16, 32, 3)).astype(np.float32)
    env = Environment(img, format="latlong")
    dirs = np.vstack([rng.normal(size=(1000, 3)),
                      np.c_[rng.uniform(-0.05, 0.05, 200), rng.normal(size=200), np.ones(200)]])
    got = env.sample(dirs)
    want = [ref_image_bilinear(img, *ref_latlong_uv(d), wrap_u=True) for d in dirs]
    assert np.max(np.abs(got - want)) < 1e-6


def test_spheremap_known_directions_and_reference():
    h = w = 16
    env = Environment(probe(h, w), format="spheremap")
    back, plus_x, plus_y = env.sample([(0, 0, 1), (1, 0, 0), (0, 1, 0)])
    assert tuple(back[:2]) == (w / 2, h / 2)  # reflected straight back at the viewer: centre
    s = 1.0 / (2.0 * math.sqrt(2.0)) + 0.5
    assert plus_x[:2] == pytest.approx((s * w, h / 2), abs=1e-9)        # +X to the right
    assert plus_y[:2] == pytest.approx((w / 2, (1 - s) * h), abs=1e-9)  # +Y up
    assert ks.spheremap_uv(0.0, 0.0, -1.0) == (1.0, 0.5)  # -Z: a point of the rim
    rng = np.random.default_rng(12)
    img = rng.random((16, 16, 3)).astype(np.float32)
    env = Environment(img, format="spheremap")
    dirs = rng.normal(size=(1000, 3))
    want = [ref_image_bilinear(img, *ref_spheremap_uv(d), wrap_u=False) for d in dirs]
    assert np.max(np.abs(env.sample(dirs) - want)) < 1e-6


def _analytic(d):
    """A smooth environment: colour = 0.5 + 0.5 * (unit direction)."""
    return 0.5 + 0.5 * unit(d)


def test_all_formats_agree_on_one_environment():
    """Each format built from one analytic environment, by its own inverse mapping written
    here, reads that environment back along any direction."""
    n, h, w = 64, 64, 128
    c = 2.0 * (np.arange(n) + 0.5) / n - 1.0
    sc, tc = np.meshgrid(c, c)  # rows: t (faces) grows down
    faces = []
    for f in range(6):
        S, T, M = FRAMES[f]
        faces.append(_analytic(sc[..., None] * S + tc[..., None] * T + M).astype(np.float32))
    lon = ((np.arange(w) + 0.5) / w - 0.5) * 2 * np.pi
    lat = (0.5 - (np.arange(h) + 0.5) / h) * np.pi  # top row first: +Y
    lon, lat = np.meshgrid(lon, lat)
    latlong = _analytic(np.stack([np.cos(lat) * np.sin(lon), np.sin(lat),
                                  -np.cos(lat) * np.cos(lon)], axis=-1)).astype(np.float32)
    x, y = np.meshgrid(c, -c)  # the ball's normal, +Y up the picture
    nz = np.sqrt(np.clip(1.0 - x * x - y * y, 0.0, None))
    normal = np.stack([x, y, nz], axis=-1)
    r = np.array([0.0, 0.0, -1.0]) + 2.0 * nz[..., None] * normal  # the view (0, 0, -1) reflected
    sphere = _analytic(r).astype(np.float32)
    rng = np.random.default_rng(17)
    dirs = rng.normal(size=(2000, 3))
    want = _analytic(dirs)
    for env in (Environment(faces, format="faces"), Environment(latlong, format="latlong"),
                Environment(make_cross(faces, "vertical"), format="cross")):
        assert np.max(np.abs(env.sample(dirs) - want)) < 0.01, env
    front = unit(dirs)[:, 2] > -0.5  # away from the sphere map's rim
    got = Environment(sphere, format="spheremap").sample(dirs[front])
    assert np.max(np.abs(got - want[front])) < 0.02


def test_nearest_filter():
    env = Environment(probe(16, 32), format="latlong")
    got = env.sample([(0.3, 0.2, -1.0)], filter="nearest")[0]
    u, v = ref_latlong_uv((0.3, 0.2, -1.0))
    assert tuple(got[:2]) == (math.floor(u * 32) + 0.5, math.floor((1 - v) * 16) + 0.5)
    cube = Environment([probe(N, N, b=k) for k in range(6)], format="faces")
    f, s, t = ref_face_uv((1.0, 0.3, -0.2))
    got = cube.sample([(1.0, 0.3, -0.2)], filter="nearest")[0]
    assert tuple(got) == (math.floor(s * N) + 0.5, math.floor(t * N) + 0.5, f)


# ------------------------------------------------------------------------------------------------
# cross layouts

# The documented layouts: face -> (column, row from the top, turned 180 degrees).
LAYOUTS = {
    "horizontal": ((4, 3), {0: (2, 1, False), 1: (0, 1, False), 2: (1, 0, False),
                            3: (1, 2, False), 4: (1, 1, False), 5: (3, 1, False)}),
    "vertical": ((3, 4), {0: (2, 1, False), 1: (0, 1, False), 2: (1, 0, False),
                          3: (1, 2, False), 4: (1, 1, False), 5: (1, 3, True)}),
}


def make_cross(faces, layout, fill=0.0):
    (cols, rows), cells = LAYOUTS[layout]
    n = faces[0].shape[0]
    img = np.full((rows * n, cols * n) + faces[0].shape[2:], fill, dtype=faces[0].dtype)
    for f, (col, row, turned) in cells.items():
        img[row * n:(row + 1) * n, col * n:(col + 1) * n] = faces[f][::-1, ::-1] if turned else faces[f]
    return img


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_documented_cross_layouts_are_nets_of_the_cube(layout):
    """Cells that touch in the image share that edge on the cube, under the face table: a point
    at cell-local position (x right, y down), in cell widths, is face (s, t) = (x, y), or
    (1 - x, 1 - y) for a turned cell."""
    (cols, rows), cells = LAYOUTS[layout]
    where = {(col, row): (f, turned) for f, (col, row, turned) in cells.items()}

    def point(cell, x, y):
        f, turned = where[cell]
        s, t = (1 - x, 1 - y) if turned else (x, y)
        return face_point(f, 2 * s - 1, 2 * t - 1)

    ys = np.linspace(0.05, 0.95, 7)
    shared = 0
    for (col, row) in where:
        right = ((col + 1) % cols, row) if layout == "horizontal" and row == 1 else (col + 1, row)
        if right in where:
            shared += 1
            for y in ys:
                assert np.allclose(point((col, row), 1.0, y), point(right, 0.0, y))
        if (col, row + 1) in where:
            shared += 1
            for x in ys:
                assert np.allclose(point((col, row), x, 1.0), point((col, row + 1), x, 0.0))
    assert shared == (6 if layout == "horizontal" else 5)


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_cross_round_trips(layout):
    faces = random_faces(n=6, seed=21)
    env = Environment(make_cross(faces, layout, fill=-1.0), format="cross")
    assert env.cross_layout == layout
    for got, want in zip(env.faces, faces):
        assert np.array_equal(got, want)


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_cross_of_solid_faces_from_a_png(tmp_path, layout):
    codes = np.array([[200, 30, 30], [30, 200, 30], [30, 30, 200], [200, 200, 30],
                      [30, 200, 200], [200, 30, 200]], np.uint8)
    faces = [np.broadcast_to(c, (4, 4, 3)).copy() for c in codes]
    path = tmp_path / f"cross_{layout}.png"
    iio.imwrite(path, make_cross(faces, layout))
    env = Environment(str(path), format="cross")
    c = codes / 255.0
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)  # sRGB decode
    assert np.allclose(env.sample(AXES), linear, atol=1e-6)
    # The same six faces given one by one, as files.
    paths = []
    for name, face in zip(("px", "nx", "py", "ny", "pz", "nz"), faces):
        paths.append(str(tmp_path / f"{name}.png"))
        iio.imwrite(paths[-1], face)
    assert np.allclose(Environment(paths, format="faces").sample(AXES), linear, atol=1e-6)


# ------------------------------------------------------------------------------------------------
# rotation and intensity


def test_rotation_by_90_degrees():
    h, w = 16, 32
    env = Environment(probe(h, w), format="latlong", rotation=90.0)
    # Counter-clockwise seen from above: what the map has at -Z appears at -X, and what it has
    # at +X appears at -Z.
    at_minus_x, at_minus_z = env.sample([(-1, 0, 0), (0, 0, -1)])
    assert tuple(at_minus_x[:2]) == (w / 2, h / 2)
    assert tuple(at_minus_z[:2]) == (0.75 * w, h / 2)
    assert np.allclose(rot_y(90) @ (0, 0, -1), (-1, 0, 0))  # the right-hand rule about +Y


@pytest.mark.parametrize("fmt", ["latlong", "faces"])
def test_rotation_matches_rotated_lookups(fmt):
    rng = np.random.default_rng(4)
    src = random_faces() if fmt == "faces" else rng.random((16, 32, 3)).astype(np.float32)
    plain = Environment(src, format=fmt)
    turned = Environment(src, format=fmt, rotation=37.0, intensity=2.5)
    dirs = rng.normal(size=(300, 3))
    ddx, ddy = rng.normal(size=(300, 3)) * 0.05, rng.normal(size=(300, 3)) * 0.05
    back = rot_y(-37.0)  # lookups read the map at R_y(-rotation) d
    want = 2.5 * plain.sample(dirs @ back.T, ddx @ back.T, ddy @ back.T)
    assert np.allclose(turned.sample(dirs, ddx, ddy), want, atol=1e-9)


# ------------------------------------------------------------------------------------------------
# mip levels


def _fd_lambda(uv, d, a, b, width, height, eps=1e-6):
    """log2 of the larger footprint, by central differences of uv(d) along a and b."""
    def deriv(v):
        p, q = np.array(uv(d + eps * v)), np.array(uv(d - eps * v))
        return (p - q) / (2 * eps) * (width, height)
    return math.log2(max(np.linalg.norm(deriv(a)), np.linalg.norm(deriv(b))))


def _arc_lambda(d, a, b, width, height, eps=1e-6):
    """log2 of the larger footprint on the sphere: central differences of the unit direction
    along a and b, split into east (along the parallel) and north parts, at width / 2π and
    height / π texels per radian."""
    n = unit(d)
    ring = math.hypot(n[0], n[2])
    east = np.array([-n[2], 0.0, n[0]]) / ring if ring > 1e-12 else np.zeros(3)

    def rho(v):
        dn = (unit(d + eps * v) - unit(d - eps * v)) / (2 * eps)
        e = dn @ east
        north = math.sqrt(max(dn @ dn - e * e, 0.0))
        return math.hypot(e * width / (2 * math.pi), north * height / math.pi)
    return math.log2(max(rho(a), rho(b)))


def test_lod_against_finite_differences():
    rng = np.random.default_rng(8)
    for _ in range(200):
        d = rng.normal(size=3)
        a, b = rng.normal(size=3) * 0.01, rng.normal(size=3) * 0.01
        f = ref_face(d)
        got = ks.cube_lod(*d, *a, *b, 64.0)
        want = _fd_lambda(lambda x: ref_face_uv(x, f)[1:], d, a, b, 64, 64)
        assert got == pytest.approx(want, abs=1e-5)
        got = ks.latlong_lod(*d, *a, *b, 256.0, 128.0)  # anywhere: poles and seam included
        assert got == pytest.approx(_arc_lambda(d, a, b, 256, 128), abs=1e-5)
        if unit(d)[2] > -0.9:
            got = ks.spheremap_lod(*d, *a, *b, 128.0, 128.0)
            assert got == pytest.approx(_fd_lambda(ref_spheremap_uv, d, a, b, 128, 128), abs=1e-5)


def test_lod_grows_by_one_when_the_derivative_doubles():
    rng = np.random.default_rng(9)
    for _ in range(50):
        d = rng.normal(size=3)
        a, b = rng.normal(size=3) * 0.01, rng.normal(size=3) * 0.01
        for lod, size in ((ks.cube_lod, (64.0,)), (ks.latlong_lod, (256.0, 128.0)),
                          (ks.spheremap_lod, (128.0, 128.0))):
            assert lod(*d, *(2 * a), *(2 * b), *size) - lod(*d, *a, *b, *size) == pytest.approx(1.0, abs=1e-12)


def test_latlong_lod_is_the_footprint_on_the_sphere_up_to_the_poles():
    # eps radians of arc east or north read the same level at every latitude (a 2:1 map has
    # width / 2π = height / π texels per radian), the poles themselves included: the texture's
    # du, eps / cos(latitude), would pick ever coarser levels there.
    eps = 1e-3
    want = math.log2(eps * 512 / math.pi)
    for lat in (0.0, 60.0, 89.0, 89.999, 90.0, -90.0):
        phi = math.radians(lat)
        d = np.array([0.0, math.sin(phi), -math.cos(phi)])
        east = np.array([eps, 0.0, 0.0])  # along the parallel (any tangent at the pole)
        north = np.array([0.0, math.cos(phi), math.sin(phi)]) * eps
        zero = np.zeros(3)
        assert ks.latlong_lod(*d, *east, *zero, 1024.0, 512.0) == pytest.approx(want, abs=1e-9)
        assert ks.latlong_lod(*d, *north, *zero, 1024.0, 512.0) == pytest.approx(want, abs=1e-9)


@pytest.mark.parametrize("fmt", ["latlong", "spheremap", "faces", "cross"])
def test_constant_environment_is_constant_at_any_lod(fmt):
    colour = np.array([0.25, 1.5, 3.0], np.float32)
    if fmt == "faces":
        src = [np.broadcast_to(colour, (7, 7, 3)).copy() for _ in range(6)]
    elif fmt == "cross":
        src = np.broadcast_to(colour, (15, 20, 3)).copy()
    else:
        src = np.broadcast_to(colour, (13, 26, 3)).copy()
    env = Environment(src, format=fmt)
    rng = np.random.default_rng(2)
    dirs = np.vstack([rng.normal(size=(100, 3)), AXES, [(0, 0, -1.0), (1, 1, 1)]])
    for scale in (0.0, 1e-4, 0.01, 0.3, 3.0, 1e30, np.inf, np.nan):
        ddx = rng.normal(size=dirs.shape) * scale
        ddy = rng.normal(size=dirs.shape) * scale
        assert np.allclose(env.sample(dirs, ddx, ddy), colour, rtol=1e-6), scale


def _level_constant_pack(fmt, base):
    """A hand-packed map whose level k is the constant k (to see which level a lookup reads)."""
    n_levels = int(base).bit_length()
    sizes = [(max(1, base >> k), max(1, (base // 2 if fmt == ks.ENV_LATLONG else base) >> k))
             for k in range(n_levels)]
    images = ([k for f in range(6) for k in range(n_levels)] if fmt == ks.ENV_CUBE
              else list(range(n_levels)))
    levels, chunks, offset = [], [], 0
    for k in images:
        w, h = sizes[k]
        levels.append((offset, w, h))
        chunks.append(np.full((w * h, 3), k, np.float32))
        offset += w * h
    info = np.array([fmt, n_levels], np.int64)
    params = np.array([1.0, 0.0, 1.0])
    return np.vstack(chunks), np.array(levels, np.int64), info, params


def test_trilinear_reads_the_level_of_its_lod():
    z = np.zeros(3)
    tex, lev, info, params = _level_constant_pack(ks.ENV_CUBE, 16)
    for lam in (0, 1, 2, 3):
        # At the -Z face centre, dd/dx = (e, 0, 0) moves s by e/2: 2^lam texels at e = 2^(lam+1)/16.
        e = 2.0 ** (lam + 1) / 16
        got = ks.sample_environment(tex, lev, info, params, 0.0, 0.0, -1.0, e, 0.0, 0.0, *z,
                                    ks.ENV_FILTER_TRILINEAR)
        assert got == (lam, lam, lam)
        half = ks.sample_environment(tex, lev, info, params, 0.0, 0.0, -1.0, 1.5 * e, 0.0, 0.0,
                                     *z, ks.ENV_FILTER_TRILINEAR)
        assert half[0] == pytest.approx(lam + 0.5)  # blend weight 2^(lam - d) - 1
    tex, lev, info, params = _level_constant_pack(ks.ENV_LATLONG, 64)
    for lam in (1, 2, 3):
        e = 2.0 ** lam * 2 * math.pi / 64  # texels of u per radian at the equator: 64 / 2π
        got = ks.sample_environment(tex, lev, info, params, 0.0, 0.0, -1.0, e, 0.0, 0.0, *z,
                                    ks.ENV_FILTER_TRILINEAR)
        assert got == pytest.approx((lam,) * 3, abs=1e-9)


def test_cube_trilinear_matches_reference():
    faces = random_faces(n=16, seed=13)
    env = Environment(faces, format="faces")
    pads = [padded_faces([env.pyramid()[f][k] for f in range(6)])
            for k in range(env.level_count)]
    rng = np.random.default_rng(14)
    dirs = np.vstack([rng.normal(size=(300, 3)), _edge_directions(300, 0.1, rng)])
    ddx = rng.normal(size=dirs.shape) * rng.choice([0.001, 0.03, 0.2, 2.0], size=(len(dirs), 1))
    ddy = rng.normal(size=dirs.shape) * 0.01
    got = env.sample(dirs, ddx, ddy)
    top = env.level_count - 1
    for d, a, b, g in zip(dirs, ddx, ddy, got):
        f, s, t = ref_face_uv(d)
        lam = _fd_lambda(lambda x: ref_face_uv(x, f)[1:], d, a, b, 16, 16)
        lam = min(max(lam, 0.0), top)
        k = min(int(math.floor(lam)), top)
        w = 2.0 ** (lam - k) - 1.0
        want = ref_bilinear_padded(pads[k], f, s, t)
        if k < top:
            want = want + w * (ref_bilinear_padded(pads[k + 1], f, s, t) - want)
        assert np.allclose(g, want, atol=1e-4)


def test_packed_layout():
    faces = random_faces(n=8)
    env = Environment(faces, format="faces")
    pk = env.packed()
    assert pk.texels.dtype == np.float32 and pk.levels.dtype == np.int64
    assert tuple(pk.info) == (ks.ENV_CUBE, 4)
    assert pk.levels.shape == (24, 3)
    for f in range(6):
        for k in range(4):
            off, w, h = pk.levels[f * 4 + k]
            assert w == h == 8 >> k
            level = pk.texels[off:off + w * h].reshape(h, w, 3)
            assert np.array_equal(level, env.pyramid()[f][k])  # row 0: the face's top row (t = 0)
    assert env.packed() is not pk and env.packed().texels is pk.texels  # cached arrays
    base = env.packed(mipmaps=False)
    assert tuple(base.info) == (ks.ENV_CUBE, 1) and base.levels.shape == (6, 3)
    img = np.random.default_rng(0).random((8, 16, 3)).astype(np.float32)
    ll = Environment(img, format="latlong", rotation=30.0, intensity=2.0).packed()
    off, w, h = ll.levels[0]
    assert np.array_equal(ll.texels[off:off + w * h].reshape(h, w, 3), img[::-1])  # bottom-up
    assert ll.params == pytest.approx([math.cos(math.pi / 6), math.sin(math.pi / 6), 2.0])


# ------------------------------------------------------------------------------------------------
# HDR files


def radiance_bytes(rgbe, width, height, resolution=None, fmt=b"32-bit_rle_rgbe"):
    """A Radiance picture with flat (not run-length encoded) RGBE pixels, rows top first."""
    res = resolution if resolution is not None else b"-Y %d +X %d" % (height, width)
    return (b"#?RADIANCE\nFORMAT=" + fmt + b"\n\n" + res + b"\n"
            + np.asarray(rgbe, np.uint8).tobytes())


def write_exr(path, rgb):
    """An OpenEXR file of FLOAT channels R, G, B written by the OpenEXR library itself."""
    import OpenEXR

    channels = {c: np.ascontiguousarray(rgb[:, :, k], np.float32) for k, c in enumerate("RGB")}
    OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
                 channels).write(str(path))


def _test_rgbe(width=8, height=4):
    """Pixels (i, j): R mantissa 128 + 16 i, G 128 + 32 j, B 128, exponent 129 (so R = 1 + i/8,
    G = 1 + j/4, B = 1 with the 2^(e - 136) scale)."""
    rgbe = np.zeros((height, width, 4), np.uint8)
    rgbe[..., 0] = 128 + 16 * np.arange(width)[None, :]
    rgbe[..., 1] = 128 + 32 * np.arange(height)[:, None]
    rgbe[..., 2] = 128
    rgbe[..., 3] = 129
    want = np.stack([1 + np.arange(width)[None, :] / 8 + 0 * np.arange(height)[:, None],
                     1 + np.arange(height)[:, None] / 4 + 0 * np.arange(width)[None, :],
                     np.ones((height, width))], axis=-1)
    return rgbe, want


def test_radiance_hdr_loads_linear_rgb_top_row_first(tmp_path):
    rgbe, want = _test_rgbe()
    path = tmp_path / "sky.hdr"
    path.write_bytes(radiance_bytes(rgbe, 8, 4))
    env = Environment(str(path), format="latlong")
    assert env.image.dtype == np.float32 and env.image.shape == (4, 8, 3)
    assert np.allclose(env.image, want, rtol=1 / 256)  # with or without a half-code offset
    assert env.sample([(0, 1, 0)])[0][1] == pytest.approx(want[0, 0, 1], rel=1 / 256)  # top row


def test_openexr_loads(tmp_path):
    rgb = np.random.default_rng(6).random((3, 6, 3)).astype(np.float32) * 10
    rgb[0, 0] = (100.0, 0.0, 0.5)
    path = tmp_path / "sky.exr"
    write_exr(path, rgb)
    env = Environment(str(path), format="latlong")
    assert np.array_equal(env.image, rgb)


def test_corrupt_hdr_files(tmp_path):
    rgbe, _ = _test_rgbe()
    cases = {
        "garbage.hdr": b"this is not a picture at all",
        "no_resolution.hdr": b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n",
        "bad_resolution.hdr": radiance_bytes(rgbe, 8, 4, resolution=b"-Y four +X 8"),
        "xyze.hdr": radiance_bytes(rgbe, 8, 4, fmt=b"32-bit_rle_xyze"),
        "huge.hdr": radiance_bytes(rgbe, 8, 4, resolution=b"-Y 100000 +X 200000"),
        "garbage.exr": b"\x76\x2f\x31\x01\x02\0\0\0channels\0chlist\0\xff\xff\xff\x7f",
    }
    for name, data in cases.items():
        path = tmp_path / name
        path.write_bytes(data)
        with pytest.raises(ValueError, match="cannot read image|exceeds") as info:
            Environment(str(path))
        assert str(path) in str(info.value)
    with pytest.raises(FileNotFoundError):
        Environment(str(tmp_path / "missing.hdr"))


def test_truncated_hdr_pixels(tmp_path):
    rgbe, _ = _test_rgbe()
    path = tmp_path / "truncated.hdr"
    path.write_bytes(radiance_bytes(rgbe, 8, 4)[:-40])
    with pytest.raises(ValueError, match="cannot read image .*truncated.hdr"):
        Environment(str(path))
    whole = tmp_path / "whole.exr"
    write_exr(whole, np.ones((3, 6, 3), np.float32))
    exr = tmp_path / "truncated.exr"
    exr.write_bytes(whole.read_bytes()[:-30])
    with pytest.raises(ValueError, match="cannot read image .*truncated.exr"):
        Environment(str(exr))


def test_hdr_needs_no_optional_package_and_exr_names_its_package(tmp_path, monkeypatch):
    rgbe, want = _test_rgbe()
    path = tmp_path / "sky.hdr"
    path.write_bytes(radiance_bytes(rgbe, 8, 4))
    exr = tmp_path / "sky.exr"
    write_exr(exr, want.astype(np.float32))
    monkeypatch.setitem(sys.modules, "cv2", None)  # `import cv2` (or OpenEXR) now raises
    monkeypatch.setitem(sys.modules, "OpenEXR", None)
    assert np.allclose(Environment(str(path)).image, want, rtol=1 / 256)
    with pytest.raises(ImportError, match=r"OpenEXR package: pip install 'OpenEXR>=3.4.14'"):
        Environment(str(exr))


# ------------------------------------------------------------------------------------------------
# bad input


def test_cross_that_does_not_divide(tmp_path):
    with pytest.raises(ValueError, match="10x7"):
        Environment(np.zeros((7, 10, 3), np.float32), format="cross")
    with pytest.raises(ValueError, match="40x40"):
        Environment(np.zeros((40, 40, 3), np.float32), format="cross")
    with pytest.raises(ValueError, match="41x30"):  # 4:3 in cells would need 40x30
        Environment(np.zeros((30, 41, 3), np.float32), format="cross")
    path = tmp_path / "odd_cross.png"
    iio.imwrite(path, np.zeros((50, 64, 3), np.uint8))
    with pytest.raises(ValueError, match=r"odd_cross\.png.*64x50"):
        Environment(str(path), format="cross")


def test_bad_faces():
    good = [np.zeros((4, 4, 3), np.float32)] * 6
    with pytest.raises(ValueError, match="six"):
        Environment(good[:5], format="faces")
    with pytest.raises(ValueError, match="six"):
        Environment(good + good[:1], format="faces")
    with pytest.raises(ValueError, match="six"):
        Environment("sky.png", format="faces")
    with pytest.raises(ValueError, match=r"-Y.*4x5.*square"):
        Environment(good[:3] + [np.zeros((5, 4, 3), np.float32)] + good[4:], format="faces")
    with pytest.raises(ValueError, match=r"differ.*\+Z.*8x8"):
        Environment(good[:4] + [np.zeros((8, 8, 3), np.float32)] + good[5:], format="faces")
    with pytest.raises(ValueError, match="format='faces'"):
        Environment(good, format="latlong")
    stacked = Environment(np.stack(good), format="faces")  # a (6, N, N, 3) array is six faces
    assert len(stacked.faces) == 6 and stacked.faces[0].shape == (4, 4, 3)
    with pytest.raises(ValueError, match="six"):
        Environment(np.stack(good[:5]), format="faces")


def test_bad_arguments():
    img = np.zeros((4, 8, 3), np.float32)
    with pytest.raises(ValueError, match="format"):
        Environment(img, format="cubemap")
    with pytest.raises(ValueError, match="rotation"):
        Environment(img, rotation=float("nan"))
    with pytest.raises(ValueError, match="intensity"):
        Environment(img, intensity=-1.0)
    with pytest.raises(ValueError, match="filter"):
        Environment(img).sample([(0, 0, 1)], filter="ewa")


def test_non_finite_and_zero_directions_read_black():
    env = Environment(np.ones((4, 8, 3), np.float32))
    got = env.sample([(0, 0, 0), (np.nan, 0, 1), (np.inf, 0, 0)])
    assert np.array_equal(got, np.zeros((3, 3)))


def test_integer_images_are_srgb_decoded_and_float_linear():
    codes = np.full((2, 4, 3), 128, np.uint8)
    c = 128 / 255
    want = ((c + 0.055) / 1.055) ** 2.4
    assert np.allclose(Environment(codes).image, want)
    assert np.allclose(Environment(codes, colorspace="linear").image, c)
    assert np.allclose(Environment((codes.astype(np.uint16) * 257)).image, want)
    assert np.all(Environment(np.full((2, 4, 3), 7.5, np.float32)).image == 7.5)
