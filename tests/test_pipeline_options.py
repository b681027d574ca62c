"""Render options through the public API (renderer.render, docs/conventions.md#public-api), each
against an analytic expectation: visibility ("zbuffer" / "painter"), cull, ssaa, tile_size,
threads, precision far from the origin, depth-buffer semantics and triangle-id numbering.

Most scenes use unlit materials (ambient only, Ia = 1), so a pixel's colour is its material's ka
and the triangle id tells which surface won.
"""
import math

import numba
import numpy as np
import pytest

import renderer as rd

FOV = math.radians(90.0)  # tan(fov / 2) = 1: NDC = (x, y) / depth for a square image


def unlit(rgb):
    return rd.Material(ambient=rgb, diffuse=(0, 0, 0), specular=(0, 0, 0), shininess=1.0)


def flat_scene(*meshes):
    scene = rd.Scene(ambient=(1, 1, 1), background=(0, 0, 0))
    for m in meshes:
        scene.add(m)
    return scene


def camera_at_origin(znear=0.1, zfar=100.0):
    return rd.Camera(pose=np.eye(4), yfov=FOV, znear=znear, zfar=zfar)


def pixel_ndc(width, height):
    """(H, W) NDC x and y of every pixel centre (docs/conventions.md#pixels-and-pixel-centres)."""
    i = np.arange(width)
    j = np.arange(height)
    x = 2.0 * (i + 0.5) / width - 1.0
    y = 1.0 - 2.0 * (j + 0.5) / height
    return np.meshgrid(x, y)


def ndc_margin(tri_ndc, px, py):
    """Signed distance-like margin (NDC units) of pixel centres to a triangle: > 0 inside."""
    a = np.asarray(tri_ndc, np.float64)
    area = (a[1, 0] - a[0, 0]) * (a[2, 1] - a[0, 1]) - (a[2, 0] - a[0, 0]) * (a[1, 1] - a[0, 1])
    s = np.sign(area)
    best = np.full(px.shape, np.inf)
    for k in range(3):
        p, q = a[k], a[(k + 1) % 3]
        e = q - p
        best = np.minimum(best, s * (e[0] * (py - p[1]) - e[1] * (px - p[0])) / np.hypot(*e))
    return best


def inside_ndc(tri_ndc, px, py, margin):
    """Pixels whose NDC centre lies inside the triangle by more than `margin` (NDC units)."""
    return ndc_margin(tri_ndc, px, py) > margin


SNAP = 1.0 / 512.0  # the largest vertex displacement of 8-bit sub-pixel snapping, per axis


def depth_tolerance(depth):
    """Relative depth tolerance at every pixel: 1e-5 plus what snapping the vertices explains.
    1/depth of a plane is linear in screen space; moving each vertex by at most 1/512 pixel moves
    1/depth at a pixel by at most (|d/dx| + |d/dy|)(1/depth) / 512
    (docs/conventions.md#coverage-and-the-fill-rule; the same bound as tests/test_accuracy.py)."""
    inv = 1.0 / depth
    gy, gx = np.gradient(inv)  # per pixel; exact for a linear function
    return 1e-5 + 1.01 * depth * (np.abs(gx) + np.abs(gy)) * SNAP


def assert_depth(got, expected, tol, where):
    rel = np.abs(got[where].astype(np.float64) - expected[where]) / expected[where]
    assert np.all(rel <= tol[where]), f"max rel err {rel.max():.3e}, max ratio {np.max(rel / tol[where]):.3f}"


def project(points):
    """NDC of eye-space points for camera_at_origin with a square image."""
    p = np.asarray(points, np.float64)
    return p[:, :2] / -p[:, 2:3]


# ----------------------------------------------------------------------------- visibility

@pytest.mark.parametrize("visibility", ["zbuffer", "painter"])
def test_near_triangle_listed_first_wins(visibility):
    near = rd.Mesh([(-1, -1, -2), (1, -1, -2), (0, 1, -2)], [(0, 1, 2)], material=unlit((1, 0, 0)))
    far = rd.Mesh([(-4, -4, -5), (4, -4, -5), (0, 4, -5)], [(0, 1, 2)], material=unlit((0, 0, 1)))
    W = H = 64
    frame = rd.render(flat_scene(near, far), camera_at_origin(), width=W, height=H,
                      visibility=visibility)
    px, py = pixel_ndc(W, H)
    m = 2.5 * 2 / W
    in_near = inside_ndc(project(near.vertices), px, py, m)
    out_near = ndc_margin(project(near.vertices), px, py) < -m
    in_far = inside_ndc(project(far.vertices), px, py, m)
    assert in_near.sum() > 100 and (in_far & out_near).sum() > 100
    assert np.all(frame.triangle_id[in_near] == 0)
    assert np.all(frame.triangle_id[in_far & out_near] == 1)
    np.testing.assert_array_equal(frame.color[in_near], np.tile([1, 0, 0], (in_near.sum(), 1)))
    np.testing.assert_allclose(frame.depth[in_near], 2.0, rtol=1e-6)


def _intersecting_pair():
    """A: the plane depth 3. B: the tilted plane z = -3 - 0.25 x, nearer than A for x < 0 and
    farther for x > 0; they intersect along x = 0, i.e. NDC x = 0. B's centroid lies at x < 0,
    so its centroid is nearer and a painter draws it last, over A everywhere."""
    a = np.array([(-6, -6, -3), (6, -6, -3), (0, 6, -3)], np.float64)
    bx = np.array([-10.0, 10.0, -1.0])
    by = np.array([-8.0, -8.0, 8.0])
    b = np.stack([bx, by, -3.0 - 0.25 * bx], axis=1)
    return a, b


def test_intersecting_triangles_zbuffer_and_painter():
    a, b = _intersecting_pair()
    assert b[:, 2].mean() > a[:, 2].mean()  # B's centroid is nearer (less negative z)
    scene = flat_scene(rd.Mesh(a, [(0, 1, 2)], material=unlit((1, 0, 0))),
                       rd.Mesh(b, [(0, 1, 2)], material=unlit((0, 1, 0))))
    W = H = 64
    px, py = pixel_ndc(W, H)
    both = inside_ndc(project(a), px, py, 0.1) & inside_ndc(project(b), px, py, 0.1)
    depth_a = np.full(px.shape, 3.0)
    depth_b = 3.0 / (1.0 - 0.25 * px)  # depth = -z = 3 + 0.25 x with x = px * depth
    away = np.abs(px) > 3 * 2.0 / W     # more than 3 pixels from the intersection line
    left = both & away & (px < 0)
    right = both & away & (px > 0)
    assert left.sum() > 200 and right.sum() > 200
    assert np.all(depth_b[left] < depth_a[left]) and np.all(depth_b[right] > depth_a[right])

    z = rd.render(scene, camera_at_origin(), width=W, height=H, visibility="zbuffer")
    assert np.all(z.triangle_id[left] == 1) and np.all(z.triangle_id[right] == 0)
    nearest = np.minimum(depth_a, depth_b)
    tol = np.where(depth_b < depth_a, depth_tolerance(depth_b), depth_tolerance(depth_a))
    assert_depth(z.depth, nearest, tol, both & away)
    # Along every row the switch from B to A happens at the pixel where the depths cross.
    for j in np.nonzero(both.any(axis=1))[0]:
        cols = np.nonzero(both[j])[0]
        expected = np.where(depth_b[j, cols] < depth_a[j, cols], 1, 0)
        ties = np.abs(depth_b[j, cols] - depth_a[j, cols]) < 1e-6
        assert np.all((z.triangle_id[j, cols] == expected) | ties)

    p = rd.render(scene, camera_at_origin(), width=W, height=H, visibility="painter")
    # The painter's algorithm is right on the left and wrong, in the expected way, on the right:
    # B covers A there although A is nearer.
    assert np.all(p.triangle_id[left] == 1)
    assert np.all(p.triangle_id[right] == 1)
    assert_depth(p.depth, depth_b, depth_tolerance(depth_b), right)
    assert np.all(p.depth[right] > z.depth[right])


def test_painter_without_overlap_equals_zbuffer():
    # Triangles at different depths that do not overlap on screen: sorting must not renumber.
    rng = np.random.default_rng(4)
    meshes = []
    for k in range(6):
        cx, cy = -0.6 + 0.24 * k, 0.4 * (-1) ** k
        d = rng.uniform(2, 9)
        tri = np.array([(cx - 0.1, cy - 0.1, -1), (cx + 0.1, cy - 0.1, -1), (cx, cy + 0.1, -1)]) * d
        meshes.append(rd.Mesh(tri, [(0, 1, 2)], material=unlit((k / 6, 1, 0))))
    scene = flat_scene(*meshes)
    z = rd.render(scene, camera_at_origin(), width=64, height=64, visibility="zbuffer")
    p = rd.render(scene, camera_at_origin(), width=64, height=64, visibility="painter")
    assert len(np.unique(z.triangle_id)) == 7
    np.testing.assert_array_equal(p.triangle_id, z.triangle_id)
    np.testing.assert_array_equal(p.color, z.color)
    np.testing.assert_array_equal(p.depth, z.depth)


# ----------------------------------------------------------------------------- culling

def _quad_ccw_and_cw():
    v = [(-2, -2, -3), (2, -2, -3), (2, 2, -3), (-2, 2, -3)]
    # Face 0 is counter-clockwise as seen from the origin camera, face 1 clockwise.
    return rd.Mesh(v, [(0, 1, 2), (0, 3, 2)], material=unlit((1, 1, 1)))


def test_cull_back_removes_exactly_the_clockwise_triangles():
    scene = flat_scene(_quad_ccw_and_cw())
    W = H = 48
    none = rd.render(scene, camera_at_origin(), width=W, height=H, cull="none")
    back = rd.render(scene, camera_at_origin(), width=W, height=H, cull="back")
    assert (none.triangle_id == 0).sum() > 200 and (none.triangle_id == 1).sum() > 200
    np.testing.assert_array_equal(back.triangle_id == 0, none.triangle_id == 0)
    assert not np.any(back.triangle_id == 1)
    hole = none.triangle_id == 1
    assert np.all(back.depth[hole] == 0) and np.all(back.color[hole] == 0)
    # Seen from behind, the other triangle is the front face.
    behind = rd.Camera.look_at(eye=(0, 0, -6), target=(0, 0, -3), yfov=FOV, znear=0.1, zfar=100)
    none_b = rd.render(scene, behind, width=W, height=H, cull="none")
    back_b = rd.render(scene, behind, width=W, height=H, cull="back")
    np.testing.assert_array_equal(back_b.triangle_id == 1, none_b.triangle_id == 1)
    assert not np.any(back_b.triangle_id == 0)


def test_cull_back_of_a_triangle_crossing_the_near_plane():
    # A front-facing floor triangle that reaches behind the camera: still drawn with cull="back";
    # the same triangle with reversed winding is culled.
    v = [(-5, -1, -20), (5, -1, -20), (0, -1, 5)]
    cam = camera_at_origin()
    # Seen from above (camera at y = 0 > -1), the floor's CCW face is the one whose normal is +y.
    up = rd.Mesh(v, [(0, 2, 1)], material=unlit((1, 1, 1)))
    down = rd.Mesh(v, [(0, 1, 2)], material=unlit((1, 1, 1)))
    n_up = np.cross(np.subtract(v[2], v[0]), np.subtract(v[1], v[0]))
    assert n_up[1] > 0
    f_up = rd.render(flat_scene(up), cam, width=32, height=32, cull="back")
    f_down = rd.render(flat_scene(down), cam, width=32, height=32, cull="back")
    f_none = rd.render(flat_scene(down), cam, width=32, height=32, cull="none")
    assert (f_up.triangle_id == 0).sum() > 100
    np.testing.assert_array_equal(f_up.triangle_id, f_none.triangle_id)
    assert not np.any(f_down.triangle_id >= 0)


def test_equal_depth_first_drawn_wins():
    # The same triangle twice (an exact depth tie at every pixel), plus a coplanar overlapping
    # one: under the z-buffer the first in scene order keeps every tied pixel, whatever the tile
    # size or thread count (the bins keep drawing order).
    v = [(-1.5, -1.5, -3), (1.5, -1.5, -3), (0, 1.5, -3), (-0.5, -1.5, -3), (2.5, -1.5, -3), (1, 1.5, -3)]
    scene = flat_scene(rd.Mesh(v, [(0, 1, 2), (0, 1, 2), (3, 4, 5)], material=unlit((1, 1, 1))))
    before = numba.get_num_threads()
    try:
        for tile_size, threads in ((64, 1), (8, 2), (5, 2)):
            f = rd.render(scene, camera_at_origin(), width=48, height=48, tile_size=tile_size,
                          threads=min(threads, numba.config.NUMBA_NUM_THREADS))
            ids = set(np.unique(f.triangle_id).tolist())
            assert 1 not in ids and {0, 2} <= ids
            px, py = pixel_ndc(48, 48)
            in0 = inside_ndc(project(v[:3]), px, py, 2 * 2 / 48)
            assert np.all(f.triangle_id[in0] == 0)
    finally:
        numba.set_num_threads(before)


@pytest.mark.parametrize("tile_size", [64, 8])
def test_raster_coverage_is_the_top_left_rule(tile_size):
    # Vertices whose screen positions lie exactly on the 1/256 grid (power-of-two depths, a
    # square image, a 90 degree field of view): the snapped positions are known exactly, and
    # the raster's pixels must be those of the independent rule in tests/test_kernel_setup.py,
    # including the many ties of a half-pixel grid.
    from test_kernel_setup import reference_coverage

    W = H = 32
    rng = np.random.default_rng(tile_size)
    cam = camera_at_origin(znear=0.5, zfar=100.0)
    n_ties_checked = 0
    for k in range(150):
        step = 128 if k % 2 == 0 else 1
        base = rng.integers(-2 * 256, 34 * 256, size=2)
        base -= base % step
        V = base + rng.integers(-8 * 256 // step, 8 * 256 // step + 1, size=(3, 2)) * step
        depth = 2.0 ** rng.integers(0, 4, size=3)
        ndc = np.stack([2 * V[:, 0] / 256 / W - 1, 1 - 2 * V[:, 1] / 256 / H], axis=1)
        verts = np.concatenate([ndc * depth[:, None], -depth[:, None]], axis=1)
        scene = flat_scene(rd.Mesh(verts, [(0, 1, 2)], material=unlit((1, 1, 1))))
        f = rd.render(scene, cam, width=W, height=H, tile_size=tile_size)
        ref = reference_coverage(V, W, H)
        got = f.triangle_id == 0
        assert np.array_equal(got, ref), (k, V.tolist(), depth.tolist())
        n_ties_checked += step == 128 and ref.any()
    assert n_ties_checked > 30


# ----------------------------------------------------------------------------- supersampling

def _lit_scene():
    scene = rd.Scene(ambient=(0.2, 0.2, 0.2), background=(0.1, 0.2, 0.3))
    mat = rd.Material(ambient=(0.1, 0.1, 0.1), diffuse=(0.6, 0.5, 0.4), specular=(0.5, 0.5, 0.5),
                      shininess=20.0)
    scene.add(rd.Mesh([(-2.3, -1.7, -4), (1.9, -2.1, -5), (0.3, 2.2, -3.5)], [(0, 1, 2)], material=mat))
    scene.add(rd.PointLight(position=(1, 2, 1), intensity=(20, 20, 20)))
    return scene


def test_ssaa_is_the_box_average_of_the_supersampled_render():
    scene = _lit_scene()
    W = H = 40
    lo = rd.render(scene, camera_at_origin(), width=W, height=H, ssaa=2)
    hi = rd.render(scene, camera_at_origin(), width=2 * W, height=2 * H, ssaa=1)
    hc = hi.color.astype(np.float64)
    mean = hc.reshape(H, 2, W, 2, 3).mean(axis=(1, 3))
    np.testing.assert_allclose(lo.color, mean, rtol=1e-6, atol=1e-7)
    # Edge pixels really are partial: 1, 2 or 3 of 4 samples covered.
    covered = (hi.triangle_id >= 0).reshape(H, 2, W, 2).sum(axis=(1, 3))
    partial = (covered > 0) & (covered < 4)
    assert partial.sum() > 30
    bg = np.array([0.1, 0.2, 0.3], np.float32)
    assert np.all(np.any(np.abs(lo.color[partial] - bg) > 1e-3, axis=1))
    # Depth, normal and id are those of one sample of the block (not averaged).
    ids = hi.triangle_id.reshape(H, 2, W, 2).transpose(0, 2, 1, 3).reshape(H, W, 4)
    deps = hi.depth.reshape(H, 2, W, 2).transpose(0, 2, 1, 3).reshape(H, W, 4)
    match = (ids == lo.triangle_id[..., None]) & (deps == lo.depth[..., None])
    assert np.all(match.any(axis=-1))


def test_ssaa_tent_is_the_tent_resolve_of_the_supersampled_render():
    from test_kernel_resolve import tent_reference

    scene = _lit_scene()
    W = H = 40
    lo = rd.render(scene, camera_at_origin(), width=W, height=H, ssaa=3, ssaa_filter="tent")
    box = rd.render(scene, camera_at_origin(), width=W, height=H, ssaa=3)
    hi = rd.render(scene, camera_at_origin(), width=3 * W, height=3 * H)
    np.testing.assert_allclose(lo.color, tent_reference(hi.color.astype(np.float64), 3),
                               rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(lo.triangle_id, box.triangle_id)  # AOVs: one sample, as box
    assert np.abs(lo.color - box.color).max() > 1e-2  # the filters really differ at the edges
    with pytest.raises(ValueError, match="ssaa_filter"):
        rd.render(scene, camera_at_origin(), width=8, height=8, ssaa=2, ssaa_filter="gauss")


@pytest.mark.parametrize("ssaa", [1, 2])
# Each AOV on and off, with the others both on and off, in two subsets: each subset is a variant
# of its own to compile, so not every one of the eight.
@pytest.mark.parametrize("aovs", [(), ("depth",), ("normal", "triangle_id")])
def test_aovs_not_asked_for_are_none_and_the_rest_unchanged(aovs, ssaa):
    scene = _random_scene(seed=11)
    cam = camera_at_origin()
    full = rd.render(scene, cam, width=96, height=64, ssaa=ssaa)
    full = dict(zip(("color", "depth", "normal", "triangle_id"), _frame_arrays(full)))
    part = rd.render(scene, cam, width=96, height=64, ssaa=ssaa, aovs=aovs)
    np.testing.assert_array_equal(part.color, full["color"])
    for name in ("depth", "normal", "triangle_id"):
        got = getattr(part, name)
        if name in aovs:
            np.testing.assert_array_equal(got, full[name], err_msg=name)
        else:
            assert got is None, name
    assert (full["triangle_id"] >= 0).mean() > 0.3  # the comparison covers real geometry


@pytest.mark.parametrize("bad", [("colour",), ("depth", "id"), 3])
def test_unknown_aov_is_a_value_error(bad):
    with pytest.raises(ValueError, match="aovs"):
        rd.render(_lit_scene(), camera_at_origin(), width=8, height=8, aovs=bad)


# ----------------------------------------------------------------------------- tiles and threads

def _random_scene(n=150, seed=3):
    rng = np.random.default_rng(seed)
    scene = rd.Scene(ambient=(0.1, 0.1, 0.1), background=(0.05, 0.05, 0.05))
    centres = rng.uniform([-3, -3, -9], [3, 3, -2], size=(n, 1, 3))
    verts = (centres + rng.normal(scale=0.8, size=(n, 3, 3))).reshape(-1, 3)
    mat = rd.Material(ambient=(0.2, 0.2, 0.2), diffuse=(0.7, 0.3, 0.2), specular=(0.4, 0.4, 0.4),
                      shininess=30.0)
    scene.add(rd.Mesh(verts, np.arange(3 * n).reshape(-1, 3), material=mat))
    scene.add(rd.PointLight(position=(2, 3, 0), intensity=(10, 10, 10)))
    scene.add(rd.DirectionalLight(direction=(-1, -1, -1), intensity=(0.5, 0.5, 0.5)))
    return scene


def _frame_arrays(frame):
    return [frame.color.copy(), frame.depth.copy(), frame.normal.copy(), frame.triangle_id.copy()]


def test_tile_sizes_give_identical_frames():
    scene = _random_scene()
    cam = camera_at_origin()
    ref = _frame_arrays(rd.render(scene, cam, width=100, height=72, tile_size=64))
    assert len(np.unique(ref[3])) > 50
    for ts in (16, 32, 100, 7):
        got = _frame_arrays(rd.render(scene, cam, width=100, height=72, tile_size=ts))
        for a, b, name in zip(got, ref, ("color", "depth", "normal", "triangle_id")):
            np.testing.assert_array_equal(a, b, err_msg=f"{name}, tile_size={ts}")


def test_thread_counts_give_bit_identical_frames():
    scene = _random_scene(seed=5)
    cam = camera_at_origin()
    before = numba.get_num_threads()
    try:
        one = _frame_arrays(rd.render(scene, cam, width=96, height=96, threads=1))
        # render() accepts 1..NUMBA_NUM_THREADS: on one core, a second 1-thread frame (repeatable).
        counts = sorted({min(2, numba.config.NUMBA_NUM_THREADS), numba.config.NUMBA_NUM_THREADS})
        for t in counts:
            got = _frame_arrays(rd.render(scene, cam, width=96, height=96, threads=t))
            for a, b, name in zip(got, one, ("color", "depth", "normal", "triangle_id")):
                np.testing.assert_array_equal(a, b, err_msg=f"{name}, threads={t}")
    finally:
        numba.set_num_threads(before)


# ----------------------------------------------------------------------------- far from the origin

def test_scene_far_from_the_origin_renders_as_at_the_origin():
    offset = np.array([1e6, -1e6, 1e6])

    def build(shift):
        scene = rd.Scene(ambient=(0.1, 0.1, 0.1), background=(0, 0, 0))
        mat = rd.Material(ambient=(0.2, 0.2, 0.2), diffuse=(0.6, 0.6, 0.6), specular=(0.8, 0.8, 0.8),
                          shininess=80.0)
        # A small tessellated sphere, 2 units across.
        n_lat, n_lon = 12, 24
        verts = []
        for i in range(n_lat + 1):
            th = math.pi * i / n_lat
            for j in range(n_lon):
                ph = 2 * math.pi * j / n_lon
                verts.append((math.sin(th) * math.cos(ph), math.cos(th), math.sin(th) * math.sin(ph)))
        faces = []
        for i in range(n_lat):
            for j in range(n_lon):
                a, b = i * n_lon + j, i * n_lon + (j + 1) % n_lon
                c, d = a + n_lon, b + n_lon
                faces += [(a, b, c), (b, d, c)]  # outward
        pose = np.eye(4)
        pose[:3, 3] = shift
        scene.add(rd.Mesh(np.array(verts), faces, material=mat), pose=pose)
        scene.add(rd.PointLight(position=shift + (3, 4, 5), intensity=(30, 30, 30)))
        cam = rd.Camera.look_at(eye=shift + (0.5, 0.8, 4.0), target=shift, yfov=math.radians(40),
                                znear=0.1, zfar=50)
        return scene, cam

    s0, c0 = build(np.zeros(3))
    s1, c1 = build(offset)
    f0 = rd.render(s0, c0, width=64, height=64)
    f1 = rd.render(s1, c1, width=64, height=64)
    same = f0.triangle_id == f1.triangle_id
    assert (f0.triangle_id >= 0).sum() > 1000
    assert same.mean() > 0.999
    np.testing.assert_allclose(f1.color[same], f0.color[same], atol=1e-4)
    hit = same & (f0.triangle_id >= 0)
    np.testing.assert_allclose(f1.depth[hit], f0.depth[hit], rtol=1e-5)
    np.testing.assert_allclose(f1.normal[hit], f0.normal[hit], atol=1e-4)
    assert f0.color.max() > 0.5  # a real highlight was compared


# ----------------------------------------------------------------------------- depth semantics

def test_depth_is_eye_space_z_of_the_analytic_plane():
    # A tilted plane through (0, 0, 0) with normal n, seen by a rotated camera off the origin.
    n = np.array([0.2, 1.0, 0.3])
    n /= np.linalg.norm(n)
    t1 = np.cross(n, [0, 0, 1.0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    s = 6.0
    quad = np.array([s * (a * t1 + b * t2) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    scene = flat_scene(rd.Mesh(quad, [(0, 1, 2), (0, 2, 3)], material=unlit((1, 1, 1))))
    eye = np.array([1.0, 6.0, 4.0])
    yfov = math.radians(60)
    cam = rd.Camera.look_at(eye=eye, target=(0.5, 0.0, -1.0), yfov=yfov, znear=0.1, zfar=200)
    W, H = 80, 60
    frame = rd.render(scene, cam, width=W, height=H)
    px, py = pixel_ndc(W, H)
    tan = math.tan(yfov / 2)
    d_cam = np.stack([px * tan * W / H, py * tan, -np.ones_like(px)], axis=-1)
    d_world = d_cam @ cam.pose[:3, :3].T
    t = -(eye @ n) / (d_world @ n)   # eye + t d on the plane; -z_eye = t as d_cam.z = -1
    q = eye + np.where(t > 0, t, 0)[..., None] * d_world
    qa, qb = q @ t1 / s, q @ t2 / s
    hit = (t > 0) & (np.abs(qa) < 1) & (np.abs(qb) < 1)
    assert 0.3 < hit.mean() < 0.9  # the quad's edges are in view
    ok = hit & (np.abs(qa) < 0.95) & (np.abs(qb) < 0.95)  # inside the quad by a margin
    assert ok.sum() > 1000
    tol = depth_tolerance(np.where(t > 0, t, 1.0))
    assert_depth(frame.depth, t, tol, ok)
    assert np.median(tol[ok]) < 4e-5  # the tolerance stays tight
    assert np.all(frame.triangle_id[ok] >= 0)
    # The depth is not the distance along the ray (they differ by |d_cam| > 1 off-centre).
    dist = t * np.linalg.norm(d_cam, axis=-1)
    assert np.max(np.abs(dist[ok] - t[ok]) / t[ok]) > 0.1
    # Background: depth 0, id -1, normal 0.
    sky = (t < 0) | (np.abs(qa) > 1.05) | (np.abs(qb) > 1.05)
    assert sky.sum() > 100
    assert np.all(frame.depth[sky] == 0) and np.all(frame.triangle_id[sky] == -1)
    assert np.all(frame.normal[sky] == 0)


def test_depth_exact_when_vertices_need_no_snapping():
    # Vertices at power-of-two depths whose projections lie on the 1/256-pixel grid: snapping is
    # exact, so the depth of the tilted plane must match to float32 precision.
    W = H = 64
    rng = np.random.default_rng(12)
    for _ in range(5):
        depth = 2.0 ** rng.integers(1, 5, size=3)
        X = rng.integers(0, W * 256, size=3)
        Y = rng.integers(0, H * 256, size=3)
        ndc = np.stack([2 * X / 256 / W - 1, 1 - 2 * Y / 256 / H], axis=1)
        e1, e2 = ndc[1] - ndc[0], ndc[2] - ndc[0]
        if abs(e1[0] * e2[1] - e1[1] * e2[0]) < 0.3:
            continue
        v = np.concatenate([ndc * depth[:, None], -depth[:, None]], axis=1)
        frame = rd.render(flat_scene(rd.Mesh(v, [(0, 1, 2)], material=unlit((1, 1, 1)))),
                          camera_at_origin(znear=0.5, zfar=100.0), width=W, height=H)
        px, py = pixel_ndc(W, H)
        # 1/depth is the screen-linear interpolation of the vertices' 1/depth.
        A = np.c_[ndc, np.ones(3)]
        coef = np.linalg.solve(A, 1.0 / depth)
        expected = 1.0 / (coef[0] * px + coef[1] * py + coef[2])
        inside = frame.triangle_id == 0
        assert inside.sum() > 50
        np.testing.assert_allclose(frame.depth[inside], expected[inside], rtol=3e-7)


# ----------------------------------------------------------------------------- triangle ids

def _tri_at(cx, cy, depth, size=0.12):
    """Eye-space vertices of a small CCW triangle whose NDC centroid is (cx, cy)."""
    base = np.array([(cx - size, cy - size), (cx + size, cy - size), (cx, cy + size)])
    return np.concatenate([base * depth, np.full((3, 1), -depth)], axis=1)


@pytest.mark.parametrize("visibility, cull", [("zbuffer", "none"), ("painter", "none"), ("zbuffer", "back")])
def test_triangle_ids_follow_scene_order_across_meshes(visibility, cull):
    rng = np.random.default_rng(8)
    centres = [(-0.7 + 0.35 * (k % 5), 0.6 - 0.45 * (k // 5)) for k in range(11)]
    depths = rng.uniform(2, 8, size=11)
    tris = [_tri_at(cx, cy, d) for (cx, cy), d in zip(centres, depths)]
    scene = flat_scene()
    # Mesh 0: triangles 0-1; mesh 1: 2-4 (placed by a translation); mesh 2: 5 (placed by a
    # mirroring pose: the winding flip must not renumber); mesh 3: 6-10, its vertices stored in shuffled order.
    scene.add(rd.Mesh(np.concatenate(tris[0:2]), [(0, 1, 2), (3, 4, 5)], material=unlit((1, 0, 0))))
    shift = np.array([0.3, -0.2, 0.5])
    pose = np.eye(4)
    pose[:3, 3] = shift
    scene.add(rd.Mesh(np.concatenate(tris[2:5]) - shift, np.arange(9).reshape(3, 3),
                      material=unlit((0, 1, 0))), pose=pose)
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0])
    scene.add(rd.Mesh(tris[5] * [-1, 1, 1], [(0, 2, 1)], material=unlit((0, 0, 1))), pose=mirror)
    v3 = np.concatenate(tris[6:11])
    order = rng.permutation(15)  # vertices stored in a shuffled order
    inv = np.argsort(order)
    f3 = inv[np.arange(15).reshape(5, 3)]
    scene.add(rd.Mesh(v3[order], f3, material=unlit((1, 1, 0))))
    assert scene.triangle_count == 11
    W = H = 64
    frame = rd.render(scene, camera_at_origin(), width=W, height=H, visibility=visibility, cull=cull)
    for k, (cx, cy) in enumerate(centres):
        cxn = cx + 0.0
        cyn = cy - 0.12 / 3  # the centroid of the triangle's NDC vertices
        i = int((cxn + 1) / 2 * W)
        j = int((1 - cyn) / 2 * H)
        assert frame.triangle_id[j, i] == k, (k, frame.triangle_id[j, i])
        np.testing.assert_allclose(frame.depth[j, i], depths[k], rtol=1e-5)
    assert set(np.unique(frame.triangle_id).tolist()) == set(range(-1, 11))


def test_sizes_beyond_the_fixed_point_bound_are_refused():
    """Screen coordinates must stay below 2^21 pixels for the int64 edge functions: a side over
    32768 samples (including supersampling) is a clear ValueError, not an overflow."""
    scene = rd.Scene()
    with pytest.raises(ValueError, match="32768"):
        rd.render(scene, rd.Camera(), 32769, 1)
    with pytest.raises(ValueError, match="32768"):
        rd.render(scene, rd.Camera(), 20000, 1, ssaa=2)


def test_threads_applies_to_one_frame_only():
    """render(threads=1) must not leave the process-wide Numba thread count at 1."""
    before = numba.get_num_threads()
    scene = rd.Scene()
    scene.add(rd.Mesh([[-1, -1, -3], [1, -1, -3], [0, 1, -3]], [[0, 1, 2]]))
    rd.render(scene, rd.Camera(), 16, 16, threads=1)
    assert numba.get_num_threads() == before


# ----------------------------------------------------------------------------- work skipped

def _layers(n_layers, nearest_first, cells=6):
    """n_layers camera-facing grids (2 cells^2 triangles each) covering the whole view, at
    depths 2..2 + n_layers, drawn nearest first or farthest first, each its own colour."""
    scene = rd.Scene(ambient=(1, 1, 1), background=(0, 0, 0))
    depths = np.arange(n_layers, dtype=np.float64) + 2.0
    if not nearest_first:
        depths = depths[::-1]
    g = np.linspace(-1.0, 1.0, cells + 1)
    X, Y = np.meshgrid(g, g)
    i = np.arange(cells)
    a = (i[:, None] * (cells + 1) + i[None, :]).ravel()
    faces = np.concatenate([np.stack([a, a + 1, a + cells + 2], 1),
                            np.stack([a, a + cells + 2, a + cells + 1], 1)])
    for k, d in enumerate(depths):
        verts = np.stack([X.ravel() * 3 * d, Y.ravel() * 3 * d, np.full(X.size, -d)], 1)
        scene.add(rd.Mesh(verts, faces, material=unlit((0.1 * k, 0.5, 1.0 - 0.1 * k))))
    return scene


@pytest.mark.parametrize("nearest_first", [True, False])
@pytest.mark.parametrize("msaa", [1, 4])
def test_hierarchical_z_skips_hidden_triangles_without_changing_the_image(nearest_first, msaa):
    scene = _layers(8, nearest_first)
    cam = camera_at_origin(zfar=100.0)
    frames = {}
    for hiz in (False, True):
        frames[hiz] = rd.render(scene, cam, width=96, height=80, tile_size=16, msaa=msaa,
                                hierarchical_z=hiz)
    for name in ("color", "depth", "normal", "triangle_id"):
        np.testing.assert_array_equal(getattr(frames[True], name), getattr(frames[False], name))
    assert frames[False].stats["hidden_by_hiz"] == 0
    near_colour = np.array([0.0, 0.5, 1.0], np.float32) if nearest_first else np.array([0.7, 0.5, 0.3], np.float32)
    np.testing.assert_allclose(frames[True].color, np.broadcast_to(near_colour, (80, 96, 3)), atol=1e-6)
    hidden = frames[True].stats["hidden_by_hiz"]
    if nearest_first:  # every layer behind the first is hidden in most tiles
        assert hidden > 0.5 * frames[True].stats["binned"] * msaa
    else:
        # Drawn far to near, each layer is nearer than the bound; only a layer's own later
        # triangles in a tile it already covers can go (a tie the depth test refuses anyway).
        assert hidden < frames[True].stats["binned"] * msaa / 8


def test_a_scene_without_specular_matches_one_whose_specular_path_runs():
    """ks = 0 everywhere skips the specular half of the light loop; adding an off-screen mesh
    with ks > 0 turns it back on and must not change a pixel."""
    scene = _lit_scene()
    for mesh, _ in scene.meshes:
        mesh.material.specular = np.zeros(3)
    cam = camera_at_origin()
    plain = rd.render(scene, cam, width=40, height=40)
    shiny = rd.Material(ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(1, 1, 1), shininess=5.0)
    scene.add(rd.Mesh([(0, 0, 50), (1, 0, 50), (0, 1, 50)], [(0, 1, 2)], material=shiny))  # behind the camera
    both = rd.render(scene, cam, width=40, height=40)
    np.testing.assert_allclose(both.color, plain.color, rtol=1e-6, atol=1e-7)
    assert (plain.triangle_id >= 0).mean() > 0.1


def test_scene_ambient_and_background_are_checked_on_assignment():
    # As in the constructor: a tuple or a number becomes a (3,) float64 array, bad values fail.
    scene = rd.Scene()
    scene.ambient = (0.1, 0.2, 0.3)
    scene.background = 0.5
    assert scene.ambient.dtype == np.float64 and scene.ambient.tolist() == [0.1, 0.2, 0.3]
    assert scene.background.tolist() == [0.5, 0.5, 0.5]
    with pytest.raises(ValueError, match="ambient must be three finite numbers"):
        scene.ambient = (1.0, 2.0)
    with pytest.raises(ValueError, match="background must be three finite numbers"):
        scene.background = (0.0, float("nan"), 0.0)
