"""Shared helpers of the numerical-stability suite (tests/test_stability_*.py).

Geometry builders (icosphere, convex hulls, jittered grids, height fields), exact coverage
counting through the public API (vertex-colouring groups), an exact emulation of the kernel's
sub-pixel snapping (so that a float64 ray caster can be pointed at the very triangles the
rasteriser draws), and float64 edge distances used to exclude genuine ties.

Nothing here imports renderer/kernels/ or the renderer's internals: scenes go through rd.render only.
"""
from __future__ import annotations

import math

import numpy as np

import renderer as rd
from reference_renderer import cast

SUBPIXEL = 256                      # 8 sub-pixel bits: docs/conventions.md#coverage-and-the-fill-rule
SNAP = 1.0 / 512.0                  # the largest vertex displacement of snapping, per axis


# ----------------------------------------------------------------------------- materials, frames

def unlit(rgb):
    """A material whose colour is ka (with scene ambient 1): the colour tells which surface won."""
    return rd.Material(ambient=rgb, diffuse=(0, 0, 0), specular=(0, 0, 0), shininess=1.0)


def frame_arrays(frame):
    """Private copies of a Frame's buffers (the driver recycles output arrays once dropped)."""
    return {"color": frame.color.copy(), "depth": frame.depth.copy(), "normal": frame.normal.copy(),
            "triangle_id": frame.triangle_id.copy()}


def assert_finite(frame, label=""):
    for name in ("color", "depth", "normal"):
        arr = getattr(frame, name)
        bad = ~np.isfinite(arr)
        assert not bad.any(), f"{label}: {name} has {int(bad.sum())} NaN/Inf entries, e.g. at {np.argwhere(bad)[:3].tolist()}"


# ----------------------------------------------------------------------------- geometry

def ground_grid(y0: float, half: float, cells: int):
    """A ground plane y = y0 of side 2 * half as cells x cells quads, counter-clockwise seen from
    above: vertices (n, 3) float64 and faces (m, 3) int64."""
    k = np.linspace(-half, half, cells + 1)
    X, Z = np.meshgrid(k, k)
    verts = np.column_stack([X.ravel(), np.full(X.size, float(y0)), Z.ravel()])
    faces = []
    for r in range(cells):
        for c in range(cells):
            a = r * (cells + 1) + c
            b, d, e = a + 1, a + cells + 1, a + cells + 2
            faces += [[a, d, e], [a, e, b]]
    return verts, np.array(faces, np.int64)


def icosphere(subdivisions: int = 2):
    """Unit icosphere: vertices (n, 3) float64 and counter-clockwise (outward) faces (m, 3)."""
    t = (1.0 + math.sqrt(5.0)) / 2.0
    verts = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t),
             (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
             (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
             (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(v, float) / np.linalg.norm(v) for v in verts]
    for _ in range(subdivisions):
        cache = {}

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]

        new = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    return np.array(verts), np.array(faces, np.int64)


def convex_hull_mesh(points: np.ndarray):
    """The convex hull of `points` as a closed mesh with outward (counter-clockwise) faces."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(points)
    faces = hull.simplices.copy()
    tri = points[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centre = points[hull.vertices].mean(axis=0)
    inward = np.sum(n * (tri[:, 0] - centre), axis=1) < 0
    faces[inward] = faces[inward][:, [0, 2, 1]]
    return points, faces


def vertex_colouring(faces: np.ndarray) -> list[np.ndarray]:
    """Split the faces into groups in which no two triangles share a vertex (greedy colouring of
    the vertex-adjacency graph). Two triangles that share neither an edge nor a vertex are
    disjoint in a proper tessellation, so the coverage of a group rendered alone counts each of
    its triangles separately: summing the groups' coverage counts the mesh's coverage per pixel."""
    faces = np.asarray(faces)
    n_vertices = int(faces.max()) + 1 if faces.size else 0
    colour = np.full(len(faces), -1, np.int64)
    used_at_vertex: list[set] = [set() for _ in range(n_vertices)]
    for t, f in enumerate(faces):
        taken = set().union(*(used_at_vertex[v] for v in f))
        c = 0
        while c in taken:
            c += 1
        colour[t] = c
        for v in f:
            used_at_vertex[v].add(c)
    return [np.flatnonzero(colour == c) for c in range(int(colour.max()) + 1 if len(faces) else 0)]


def screen_disjoint_groups(vertices, faces, camera, width: int, height: int, pose=None) -> list[np.ndarray]:
    """Split the faces into groups whose triangles pairwise share no vertex AND have disjoint
    on-screen pixel bounding boxes (float64 projection, grown by a pixel): triangles of one group
    can then never cover the same pixel, even where the surface folds over itself (where two
    front faces that share no vertex overlap in projection, vertex_colouring's groups would let
    the z-buffer hide one of them). A triangle crossing the near plane gets a group of its own;
    one wholly off screen or behind the near plane joins the first group whose vertices it does
    not use."""
    faces = np.asarray(faces)
    pose = np.eye(4) if pose is None else np.asarray(pose, float)
    world = np.asarray(vertices, float) @ pose[:3, :3].T + pose[:3, 3]
    view = np.linalg.inv(camera.pose)
    eye = world @ view[:3, :3].T + view[:3, 3]
    d = -eye[:, 2]
    tan_y = math.tan(camera.yfov / 2.0)
    tan_x = tan_y * width / height
    with np.errstate(divide="ignore", invalid="ignore"):
        sx = (eye[:, 0] / d / tan_x + 1.0) * 0.5 * width
        sy = (1.0 - eye[:, 1] / d / tan_y) * 0.5 * height
    masks: list[np.ndarray] = []
    used: list[set] = []
    members: list[list] = []
    for t, f in enumerate(faces):
        behind = d[f] <= camera.znear * 1.001
        near = bool(behind.any() and not behind.all())
        if behind.all():
            box = (0, -1, 0, -1)                 # wholly behind the near plane: covers nothing
        elif near:
            box = (0, width - 1, 0, height - 1)
        else:
            box = (max(int(math.floor(sx[f].min())) - 1, 0), min(int(math.ceil(sx[f].max())) + 1, width - 1),
                   max(int(math.floor(sy[f].min())) - 1, 0), min(int(math.ceil(sy[f].max())) + 1, height - 1))
        on_screen = box[0] <= box[1] and box[2] <= box[3]
        for g in range(len(masks) + 1):
            if g == len(masks):
                masks.append(np.zeros((height, width), bool))
                used.append(set())
                members.append([])
            if used[g].intersection(f.tolist()):
                continue
            if on_screen and masks[g][box[2]:box[3] + 1, box[0]:box[1] + 1].any():
                continue
            if near and members[g]:
                continue
            break
        if on_screen:
            masks[g][box[2]:box[3] + 1, box[0]:box[1] + 1] = True
        used[g].update(f.tolist())
        members[g].append(t)
    return [np.array(m, np.int64) for m in members]


def coverage_count(vertices, faces, camera, width, height, cull="back", groups=None, pose=None):
    """(count, owner): how many of the mesh's triangles the renderer draws at each pixel (counted
    exactly, group by group, see vertex_colouring) and, where count >= 1, the id (into `faces`)
    of one triangle drawing it. Every group is rendered alone with the z-buffer and `cull`, on one
    thread (many tiny frames: a parallel launch costs more than the frame; which thread renders
    a tile does not change its pixels, tests/test_pipeline_options.py)."""
    faces = np.asarray(faces)
    groups = vertex_colouring(faces) if groups is None else groups
    count = np.zeros((height, width), np.int64)
    owner = np.full((height, width), -1, np.int64)
    for idx in groups:
        scene = rd.Scene(ambient=(1, 1, 1))
        scene.add(rd.Mesh(vertices, faces[idx], material=unlit((1, 1, 1))), pose=pose)
        tid = rd.render(scene, camera, width=width, height=height, shading="flat", cull=cull,
                        threads=1).triangle_id
        hit = tid >= 0
        count += hit
        owner[hit] = idx[tid[hit]]
    return count, owner


def interior(mask: np.ndarray) -> np.ndarray:
    """Pixels of `mask` whose four neighbours are in `mask` too (image border: replicated).
    For a convex region, such a pixel centre lies at least 1/sqrt(2) px inside the boundary
    (a neighbour along the outward normal would otherwise cross the tangent line), far more than
    snapping moves an edge (sqrt(2)/512 px)."""
    m = np.pad(mask, 1, mode="edge")
    return m[1:-1, 1:-1] & m[:-2, 1:-1] & m[2:, 1:-1] & m[1:-1, :-2] & m[1:-1, 2:]


def look_at_pose(eye, target, up):
    return rd.Camera.look_at(eye=eye, target=target, up=up).pose


def camera_facing_grid(width, height, yfov, depth, cells, rng, jitter=0.2, degenerate=0.0,
                       rotation=0.0):
    """A planar grid at eye depth `depth` (camera at the origin looking down -Z), overhanging the
    view by at least a cell on every side, in-plane rotated by `rotation` radians.

    Interior vertices are jittered by up to `jitter` of a cell per axis (below 0.25 keeps every
    quad convex: a proper tessellation), and each quad's diagonal is chosen at random. A fraction
    `degenerate` of the interior vertices is then moved exactly onto the midpoint of the diagonal
    of one of its quads that does not end at it, which makes that quad's other triangle
    zero-area (a sub-pixel sliver after snapping, or exactly zero); a move that would fold a
    neighbouring triangle over is undone, so the result stays a tessellation (no negative area,
    asserted)."""
    n = cells
    t = math.tan(yfov / 2)
    half_w = t * (width / height) * depth
    half_h = t * depth
    r = math.hypot(half_w, half_h) * (1.0 + 2.5 / (n - 2))      # covers the view under any rotation
    step = 2 * r / n
    ii, jj = np.meshgrid(np.arange(n + 1), np.arange(n + 1))
    x = -r + ii * step
    y = -r + jj * step
    inner = (ii > 0) & (ii < n) & (jj > 0) & (jj < n)
    x = x + np.where(inner, rng.uniform(-jitter, jitter, x.shape) * step, 0.0)
    y = y + np.where(inner, rng.uniform(-jitter, jitter, y.shape) * step, 0.0)
    flip = rng.integers(0, 2, size=(n, n))
    faces = []
    for row in range(n):
        for col in range(n):
            a = row * (n + 1) + col
            b, d, e = a + 1, a + n + 1, a + n + 2
            # flip: diagonal a-e, else b-d (a = (col, row), e = (col + 1, row + 1))
            faces += [[a, b, e], [a, e, d]] if flip[row, col] else [[a, b, d], [b, e, d]]
    faces = np.array(faces, np.int64)
    P = np.stack([x.ravel(), y.ravel()], axis=1)

    def signed_areas(P):
        p = P[faces]
        return (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1]) - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0])

    if degenerate > 0:
        for j, i in np.argwhere(inner & (rng.random(x.shape) < degenerate)):
            v = j * (n + 1) + i
            # the quads with corner v, and the diagonal of each that does not end at v
            options = []
            for row, col in ((j - 1, i - 1), (j - 1, i), (j, i - 1), (j, i)):
                a = row * (n + 1) + col
                b, d, e = a + 1, a + n + 1, a + n + 2
                diag = (a, e) if flip[row, col] else (b, d)
                if v not in diag:
                    options.append(diag)
            if not options:
                continue
            p, q = options[rng.integers(len(options))]
            old = P[v].copy()
            P[v] = 0.5 * (P[p] + P[q])
            if np.any(signed_areas(P) < -1e-12 * step * step):      # (the new zero: +-rounding)
                P[v] = old
    assert np.all(signed_areas(P) >= -1e-12 * step * step), "folded triangles: not a tessellation"
    c, s = math.cos(rotation), math.sin(rotation)
    xr, yr = c * P[:, 0] - s * P[:, 1], s * P[:, 0] + c * P[:, 1]
    verts = np.column_stack([xr, yr, np.full(len(P), -float(depth))])
    return verts, faces


def height_field(cells, half, amplitude, rng, frequency=(0.1, 0.6)):
    """An open grid y = h(x, z) over [-half, half]^2 (counter-clockwise seen from above, +Y),
    |h| <= amplitude: four random sine products (angular frequencies in `frequency`, per unit)
    plus per-vertex noise of 10 %, and random diagonals."""
    k = np.linspace(-half, half, cells + 1)
    X, Z = np.meshgrid(k, k)
    h = np.zeros_like(X)
    total = 0.0
    for _ in range(4):
        fx, fz = rng.uniform(*frequency, 2)
        ph = rng.uniform(0, 2 * math.pi, 2)
        a = rng.uniform(0.3, 1.0)
        total += a
        h += a * np.sin(fx * X + ph[0]) * np.cos(fz * Z + ph[1])
    h = amplitude * (0.9 * h / total + rng.uniform(-0.1, 0.1, X.shape))
    verts = np.column_stack([X.ravel(), h.ravel(), Z.ravel()])
    faces = []
    flip = rng.integers(0, 2, size=(cells, cells))
    for r in range(cells):
        for c in range(cells):
            a = r * (cells + 1) + c
            b, d, e = a + 1, a + cells + 1, a + cells + 2
            # a = (x_c, z_r), d = (x_c, z_{r+1}): seen from +Y with +Z towards the viewer,
            # a -> d -> e is counter-clockwise.
            faces += [[a, d, e], [a, e, b]] if flip[r, c] else [[a, d, b], [b, d, e]]
    return verts, np.array(faces, np.int64)


# ----------------------------------------------------------------------------- exact snapping

def kernel_snapped_screen(world: np.ndarray, camera, width: int, height: int):
    """The snapped screen positions the rasteriser computes for world points (n, 3), emulated
    bit for bit: camera-relative in float64, clip = float32(VP @ p) in the same operation order,
    then x / w in float64 and floor(s * 256 + 0.5) (renderer/render.py, renderer/kernels/vertex.py,
    renderer/kernels/setup.py). Returns (X, Y) int64 in 1/256 pixel and w (float32 clip w)."""
    view = np.eye(4)
    view[:3, :3] = camera.pose[:3, :3].T
    m = camera.projection_matrix(width / height) @ view
    p = np.asarray(world, np.float64) - camera.pose[:3, 3]
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    clip = [(m[r, 0] * x + m[r, 1] * y + m[r, 2] * z + m[r, 3]).astype(np.float32) for r in range(4)]
    cx, cy, cw = (np.float64(c) for c in (clip[0], clip[1], clip[3]))
    inv = 1.0 / cw
    sx = (cx * inv + 1.0) * 0.5 * width
    sy = (1.0 - cy * inv) * 0.5 * height
    X = np.floor(sx * SUBPIXEL + 0.5).astype(np.int64)
    Y = np.floor(sy * SUBPIXEL + 0.5).astype(np.int64)
    return X, Y, clip[3]


def snapped_eye_triangles(tris_world: np.ndarray, camera, width: int, height: int):
    """Eye-space triangles (T, 3, 3) whose projections are exactly the kernel's snapped screen
    triangles (each vertex moved within its own eye-depth plane), and the snapped screen
    vertices (T, 3, 2) in 1/256 pixel. For triangles wholly beyond znear only."""
    T = len(tris_world)
    X, Y, _ = kernel_snapped_screen(tris_world.reshape(-1, 3), camera, width, height)
    view = np.linalg.inv(camera.pose)
    eye = tris_world.reshape(-1, 3) @ view[:3, :3].T + view[:3, 3]
    d = -eye[:, 2]
    tan_y = math.tan(camera.yfov / 2.0)
    tan_x = tan_y * width / height
    sx = X / SUBPIXEL
    sy = Y / SUBPIXEL
    out = np.empty_like(eye)
    out[:, 0] = (2.0 * sx / width - 1.0) * tan_x * d
    out[:, 1] = (1.0 - 2.0 * sy / height) * tan_y * d
    out[:, 2] = -d
    return out.reshape(T, 3, 3), np.stack([X, Y], axis=1).reshape(T, 3, 2)


def edge_distance_px(snapped: np.ndarray, width: int, height: int) -> np.ndarray:
    """(T, H, W) distance in pixels from every pixel centre to the nearest edge *segment* of each
    snapped triangle (snapped: (T, 3, 2) int64 in 1/256 pixel). A centre exactly on an edge (the
    top-left rule's territory) has distance 0, computed exactly from integers."""
    T = len(snapped)
    px = (np.arange(width) * SUBPIXEL + SUBPIXEL // 2).astype(np.float64)
    py = (np.arange(height) * SUBPIXEL + SUBPIXEL // 2).astype(np.float64)
    PX, PY = np.meshgrid(px, py)
    out = np.full((T, height, width), np.inf)
    for t in range(T):
        for e in range(3):
            a = snapped[t, e].astype(np.float64)
            b = snapped[t, (e + 1) % 3].astype(np.float64)
            ab = b - a
            L2 = ab @ ab
            if L2 == 0:
                d = np.hypot(PX - a[0], PY - a[1])
            else:
                s = np.clip(((PX - a[0]) * ab[0] + (PY - a[1]) * ab[1]) / L2, 0.0, 1.0)
                d = np.hypot(PX - (a[0] + s * ab[0]), PY - (a[1] + s * ab[1]))
                # exact zero for centres on the segment (the cross product is an exact integer)
                cross = ab[0] * (PY - a[1]) - ab[1] * (PX - a[0])
                d = np.where((cross == 0) & (s > 0) & (s < 1), 0.0, d)
            out[t] = np.minimum(out[t], d / SUBPIXEL)
    return out


def per_triangle_depths(tris_eye: np.ndarray, camera, width: int, height: int) -> np.ndarray:
    """(T, H, W) eye depth of every triangle's ray hit at every pixel (inf where the ray misses
    it), by the reference ray caster run on one triangle at a time."""
    out = np.full((len(tris_eye), height, width), np.inf)
    for t in range(len(tris_eye)):
        tid, depth, _, _ = cast(tris_eye[t:t + 1], camera, width, height)
        out[t][tid == 0] = depth[tid == 0]
    return out


# ----------------------------------------------------------------------------- the no-JIT selection

def nojit_cases():
    """(name, build) pairs for tests/test_stability_nojit.py: small frames of the stability
    scenes, build() -> (scene, camera, width, height, render kwargs). Deterministic (fixed seeds),
    so that a subprocess with NUMBA_DISABLE_JIT=1 builds exactly the same scenes."""
    import test_stability_clip as clip_cases
    import test_stability_extremes as extremes
    import test_stability_far as far
    import test_stability_soup as soups

    def grid(visibility):
        def build():
            rng = np.random.default_rng(5)
            yfov = math.radians(50)
            v, f = camera_facing_grid(24, 20, yfov, 3.0, 8, rng, jitter=0.24, degenerate=0.3, rotation=0.3)
            scene = rd.Scene(ambient=(1, 1, 1))
            scene.add(rd.Mesh(v, f, material=unlit((0.2, 0.7, 0.4))))
            cam = rd.Camera(pose=np.eye(4), yfov=yfov, znear=0.1, zfar=10.0)
            return scene, cam, 24, 20, dict(shading="flat", visibility=visibility, tile_size=8)
        return build

    def hull():
        rng = np.random.default_rng(9)
        base, _ = icosphere(2)
        v, f = convex_hull_mesh(base * (1 + rng.uniform(-0.1, 0.1, (len(base), 1))))
        scene = rd.Scene(ambient=(0.1, 0.1, 0.1))
        scene.add(rd.Mesh(v, f, material=rd.Material(diffuse=(0.7, 0.4, 0.3), specular=(0.6,) * 3, shininess=60)))
        scene.add(rd.PointLight((2.0, 3.0, 4.0), (20, 20, 20)))
        cam = rd.Camera.look_at(eye=(1.0, 1.5, 3.0), target=(0, 0, 0), yfov=math.radians(50), znear=0.05, zfar=20)
        return scene, cam, 32, 32, dict(shading="phong", cull="back")

    def near():
        cam = rd.Camera(pose=np.eye(4), yfov=math.radians(60), znear=0.1, zfar=50.0)
        return clip_cases.near_plane_scene(0.1), cam, 32, 24, dict(shading="gouraud")

    def ground():
        cam = rd.Camera(pose=clip_cases.pitched(-8.0), yfov=math.radians(60), znear=0.05, zfar=None)
        return clip_cases.huge_ground(1, 5e6), cam, 32, 24, dict(shading="phong")

    def uv():
        scene, _ = extremes.uv_plane(extremes.UV_OFFSET, np.array([0.3, 0.7]), "repeat")
        cam = rd.Camera(pose=np.eye(4), yfov=math.radians(60), znear=0.1, zfar=50)
        return scene, cam, 24, 20, dict(shading="phong", texture_filter="trilinear")

    def shiny():
        cam = rd.Camera.look_at(eye=(0.0, 0.3, 5.0), target=(0, 0, 0), yfov=math.radians(20), znear=0.1, zfar=50)
        return extremes.shiny_scene(1e4), cam, 24, 24, dict(shading="phong")

    def light_on_pixel():
        scene, *_ = extremes.pixel_centre_light_scene()
        return scene, extremes.exact_camera(), 32, 32, dict(shading="phong")

    def far_scene():
        scene, cam = far.build((1e6, -1e6, 1e6))
        return scene, cam, 32, 24, dict(shading="phong", texture_filter="bilinear")

    def soup_ssaa():
        rng = np.random.default_rng(21)
        cam = rd.Camera(pose=np.eye(4), yfov=math.radians(60), znear=0.1, zfar=100.0)
        scene = rd.Scene(ambient=(0.3, 0.3, 0.3), background=(0.05, 0.05, 0.05))
        for t in soups.soup(rng, 20, cam.yfov):
            scene.add(rd.Mesh(t, [[0, 1, 2]], normals=rng.normal(size=(3, 3)),
                              material=rd.Material(diffuse=tuple(rng.uniform(0.1, 0.9, 3)), shininess=20)))
        scene.add(rd.PointLight((1.0, 2.0, 0.0), (5, 5, 5)))
        return scene, cam, 16, 16, dict(shading="phong", ssaa=2)

    return [("grid zbuffer", grid("zbuffer")), ("grid painter", grid("painter")), ("convex hull", hull),
            ("near plane", near), ("ground 1e7", ground), ("uv 1e4 trilinear", uv),
            ("shininess 1e4", shiny), ("light on a pixel centre", light_on_pixel),
            ("far (1e6, -1e6, 1e6)", far_scene), ("soup ssaa 2", soup_ssaa)]
