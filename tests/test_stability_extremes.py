"""Stability at the extremes: duplicate, zero-area and sliver triangles; shininess 1e4; a point
light exactly on the surface; pixel centres exactly on edges and vertices; UVs of 1e4.

Every test asserts that colour, depth and normal hold no NaN or Inf, plus a stated bound.
tests/test_accuracy.py already renders a mixed bag of degenerate triangles against the reference
(degenerate_scene); this file pins down what each extreme must produce exactly.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import renderer as rd
from reference_renderer import reference_render
from stability_scenes import assert_finite, frame_arrays, icosphere, unlit
from test_accuracy import assert_matches, compare, kernel_render

SHADINGS = ["flat", "gouraud", "phong"]
MIN_R2 = 1e-20    # renderer/kernels/shade.py: a light on the surface gives I / r^2 <= I / MIN_R2


def lit(rgb=(0.6, 0.5, 0.4), ks=0.3, shininess=20.0, **kw):
    return rd.Material(ambient=(0.05, 0.05, 0.05), diffuse=rgb, specular=(ks,) * 3, shininess=shininess, **kw)


# ----------------------------------------------------------------------------- pixel-exact geometry
# yfov = 90 degrees, W = H = 32 and an eye depth of 4: a vertex at pixel position (sx, sy) is the
# world point ((sx/16 - 1) * 4, (1 - sy/16) * 4, -4); every step from there to the snapped
# 1/256-pixel position is exact in float32 and float64 (tests/test_pipeline_options.py relies on
# the same), so the expected coverage can be computed exactly from the fill rule
# (docs/conventions.md#coverage-and-the-fill-rule).

EXACT_W = EXACT_H = 32
EXACT_DEPTH = 4.0


def exact_camera():
    return rd.Camera(pose=np.eye(4), yfov=math.pi / 2, znear=0.5, zfar=20.0)


def pixel_to_world(sx, sy):
    sx, sy = np.asarray(sx, float), np.asarray(sy, float)
    return np.stack([(sx / 16.0 - 1.0) * EXACT_DEPTH, (1.0 - sy / 16.0) * EXACT_DEPTH,
                     np.full(sx.shape, -EXACT_DEPTH)], axis=-1)


def expected_owner(screen_tris, width, height):
    """The coverage rule of docs/conventions.md#coverage-and-the-fill-rule in exact integer
    arithmetic (half-pixel units): a centre is inside when every edge function is > 0, or = 0 on
    a top edge (horizontal, interior below) or a left edge (interior to the right). Returns (owner (H, W) of the unique covering triangle or -1,
    count (H, W) of covering triangles)."""
    P = np.stack(np.meshgrid(2 * np.arange(width) + 1, 2 * np.arange(height) + 1), axis=-1).astype(np.int64)
    count = np.zeros((height, width), np.int64)
    owner = np.full((height, width), -1, np.int64)
    for t, tri in enumerate(screen_tris):
        v = np.round(np.asarray(tri, float) * 2).astype(np.int64)       # exact: vertices on half pixels
        s = np.sign((v[1, 0] - v[0, 0]) * (v[2, 1] - v[0, 1]) - (v[1, 1] - v[0, 1]) * (v[2, 0] - v[0, 0]))
        if s == 0:
            continue
        inside = np.ones((height, width), bool)
        for e in range(3):
            a, b = v[e], v[(e + 1) % 3]
            E = s * ((b[0] - a[0]) * (P[..., 1] - a[1]) - (b[1] - a[1]) * (P[..., 0] - a[0]))
            dEdx = -s * (b[1] - a[1])
            dEdy = s * (b[0] - a[0])
            top_left = dEdx > 0 or (dEdx == 0 and dEdy > 0)
            inside &= (E > 0) | ((E == 0) & top_left)
        count += inside
        owner[inside] = t
    owner[count != 1] = -1
    return owner, count


def fan_screen_triangles():
    """16 triangles around the vertex at the centre of pixel (16, 16), spokes along integer
    directions (horizontal, vertical, diagonals, slopes 1/2 and 2) that run through a pixel centre
    every 1-2 pixels, the rim through pixel centres too; counter-clockwise in NDC (front faces)."""
    dirs = [(1, 0), (2, 1), (1, 1), (1, 2), (0, 1), (-1, 2), (-1, 1), (-2, 1), (-1, 0), (-2, -1), (-1, -1),
            (-1, -2), (0, -1), (1, -2), (1, -1), (2, -1)]
    c = np.array([16.5, 16.5])
    ring = [c + 7 * np.array(d, float) for d in dirs]
    return [np.array([c, ring[(k + 1) % 16], ring[k]]) for k in range(16)]      # CCW in NDC


def aligned_grid_screen_triangles():
    """A grid of 3 x 3-pixel squares with corners on pixel centres, overhanging the image, each
    split along a random diagonal: horizontal and vertical edges through whole rows and columns of
    pixel centres (top and left edges), diagonals through every third centre."""
    rng = np.random.default_rng(4)
    tris = []
    for y in np.arange(-2.5, 33, 3.0):
        for x in np.arange(-2.5, 33, 3.0):
            a, b, c, d = (x, y), (x + 3, y), (x + 3, y + 3), (x, y + 3)
            if rng.random() < 0.5:                              # CCW in NDC (y up)
                tris += [np.array([a, c, b]), np.array([a, d, c])]
            else:
                tris += [np.array([a, d, b]), np.array([b, d, c])]
    return tris


@pytest.mark.parametrize("layout", ["fan", "aligned grid"])
def test_pixel_centres_exactly_on_edges_and_vertices(layout):
    """Every pixel shows exactly the triangle the top-left rule assigns it, for all 1024 pixels,
    in the z-buffer (lowest covering id wins the exact 1/w tie) and the painter's render (highest
    id wins): so no centre on an edge or at the shared vertex is drawn twice or dropped. Pixels
    outside the fan's rim are -1 in both. (Exact: no pixel may differ.)"""
    tris = fan_screen_triangles() if layout == "fan" else aligned_grid_screen_triangles()
    verts = np.concatenate([pixel_to_world(t[:, 0], t[:, 1]) for t in tris])
    faces = np.arange(len(verts)).reshape(-1, 3)
    owner, count = expected_owner(tris, EXACT_W, EXACT_H)
    assert count.max() == 1                                    # the rule itself: at most once
    on_edges = 0
    for k, tri in enumerate(tris):                             # how many centres lie on edges
        for e in range(3):
            a, b = 2 * tri[e], 2 * tri[(e + 1) % 3]
            Pj, Pi = np.mgrid[0:EXACT_H, 0:EXACT_W] * 2 + 1
            on_edges += int(np.sum(((b[0] - a[0]) * (Pj - a[1]) - (b[1] - a[1]) * (Pi - a[0])) == 0))
    assert on_edges > 100                                       # the test is about exact ties
    scene = rd.Scene(ambient=(1, 1, 1))
    scene.add(rd.Mesh(verts, faces, material=unlit((1, 1, 1))))
    cam = exact_camera()
    for visibility in ("zbuffer", "painter"):
        frame = rd.render(scene, cam, width=EXACT_W, height=EXACT_H, shading="flat", visibility=visibility)
        assert_finite(frame, layout)
        wrong = frame.triangle_id != owner
        assert not wrong.any(), (f"{visibility}: {wrong.sum()} pixels, e.g. (j, i) {np.argwhere(wrong)[:5].tolist()}: "
                                 f"got {frame.triangle_id[wrong][:5].tolist()}, rule says {owner[wrong][:5].tolist()}")
        np.testing.assert_array_equal(frame.depth[owner >= 0], np.float32(EXACT_DEPTH))


# ----------------------------------------------------------------------------- duplicates, zero area, slivers

def _degenerate_set():
    """Camera-facing triangles at depth 3 in front of a background quad at depth 5:
    ids 0-1 background; 2 = T; 3 = T again (same indices); 4 = T from duplicated vertices;
    5 = T reversed; 6 = a repeated-index triangle; 7 = a collinear one; 8 = a sliver 1e-7 wide."""
    verts = [[-2, -2, -5], [2, -2, -5], [2, 2, -5], [-2, 2, -5],
             [-0.8, -0.6, -3], [0.9, -0.4, -3], [0.1, 0.8, -3],               # T
             [-0.8, -0.6, -3], [0.9, -0.4, -3], [0.1, 0.8, -3],               # T's vertices again
             [-1.2, 0.9, -3], [-0.2, 1.1, -3], [0.8, 1.3, -3],                # collinear (slope 0.2)
             [-1.5, -1.1, -3], [1.4, -0.7, -3], [-1.5, -1.1 + 1e-7, -3]]      # sliver
    faces = [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 5, 6], [7, 8, 9], [4, 6, 5], [4, 4, 5], [10, 11, 12],
             [13, 14, 15]]
    return np.array(verts, float), np.array(faces)


@pytest.mark.parametrize("shading", SHADINGS)
def test_duplicate_zero_area_and_sliver_triangles(shading):
    """Exact duplicates tie bit for bit in 1/w, so on T's pixels the z-buffer shows id 2 (the
    first) and the painter id 5 (the last, the reversed copy); the z-buffer's colour, depth and
    normal there are bit-identical to a render of T alone. The repeated-index and collinear
    triangles draw 0 pixels; the sliver draws only pixel centres within 1/128 pixel of its long
    edge (snapping moves its third vertex at most sqrt(2)/512 px off that edge; here it snaps to
    zero area and draws none, but a rasteriser that smeared a degenerate triangle along its
    line, or over its bounding box, fails); all finite."""
    verts, faces = _degenerate_set()
    cam = rd.Camera(pose=np.eye(4), yfov=math.radians(60), znear=0.1, zfar=100)
    W, H = 64, 48

    def scene_of(f, normals=None):
        scene = rd.Scene(ambient=(1, 1, 1), background=(0.1, 0.1, 0.1))
        scene.add(rd.Mesh(verts, f, normals=normals, material=lit(shininess=1000.0)))
        scene.add(rd.PointLight((0.3, 0.2, 0.0), (5, 5, 5)))
        scene.add(rd.PointLight((0.0, 0.0, -3.0), (2, 2, 2)))       # in the plane of T
        return scene

    normals = np.tile([0.0, 0.0, 1.0], (len(verts), 1))              # T and its copies share them
    z = rd.render(scene_of(faces, normals), cam, width=W, height=H, shading=shading)
    assert_finite(z, "duplicates, z-buffer")
    z = frame_arrays(z)
    p = rd.render(scene_of(faces, normals), cam, width=W, height=H, shading=shading, visibility="painter")
    assert_finite(p, "duplicates, painter")
    p = frame_arrays(p)
    alone = frame_arrays(rd.render(scene_of(faces[[0, 1, 2]], normals), cam, width=W, height=H, shading=shading))
    t_pixels = alone["triangle_id"] == 2
    assert t_pixels.sum() > 150
    assert np.all(z["triangle_id"][t_pixels] == 2)
    assert np.all(p["triangle_id"][t_pixels] == 5)
    for name in ("color", "depth", "normal"):
        np.testing.assert_array_equal(z[name][t_pixels], alone[name][t_pixels], err_msg=name)
    for k in (6, 7):
        assert not np.any(z["triangle_id"] == k) and not np.any(p["triangle_id"] == k)
    # the sliver: only centres within 1/128 px of the segment from vertex 13 to vertex 14
    t = math.tan(math.radians(30))
    sx = (verts[[13, 14], 0] / 3 / (t * W / H) + 1) * 0.5 * W
    sy = (1 - verts[[13, 14], 1] / 3 / t) * 0.5 * H
    jj, ii = np.mgrid[0:H, 0:W] + 0.5
    a, b = np.array([sx[0], sy[0]]), np.array([sx[1], sy[1]])
    ab = b - a
    s = np.clip(((ii - a[0]) * ab[0] + (jj - a[1]) * ab[1]) / (ab @ ab), 0, 1)
    dist = np.hypot(ii - a[0] - s * ab[0], jj - a[1] - s * ab[1])
    sl = rd.render(scene_of(faces[[8]]), cam, width=W, height=H, shading=shading)
    assert_finite(sl, "sliver")
    sliver = sl.triangle_id == 0
    assert np.all(dist[sliver] <= 1 / 128), f"sliver covers centres {dist[sliver].max():.4f} px from its edge"


# ----------------------------------------------------------------------------- shininess 1e4

def shiny_scene(shininess):
    """A sphere (exact vertex normals) and a tilted plane, both with shininess p, under a narrow
    field of view so that the p = 1e4 highlight (|n.h| > 1 - 5e-4) spans several pixels."""
    v, f = icosphere(4)
    scene = rd.Scene(ambient=(0.1, 0.1, 0.1))
    scene.add(rd.Mesh(v, f, normals=v, material=lit((0.3, 0.3, 0.5), ks=0.8, shininess=shininess)))
    plane = np.array([[-3, -1.2, -3], [3, -1.2, -3], [3, -0.9, 3], [-3, -0.9, 3]], float)
    scene.add(rd.Mesh(plane, [[0, 2, 1], [0, 3, 2]], normals=np.tile([0.0, 1.0, 0.05], (4, 1)),
                      material=lit((0.4, 0.3, 0.2), ks=0.8, shininess=shininess)))
    scene.add(rd.PointLight((0.6, 0.9, 5.0), (8, 8, 8)))
    scene.add(rd.DirectionalLight((0.0, -0.3, -1.0), (0.6, 0.6, 0.6)))
    return scene


@pytest.mark.parametrize("shading", SHADINGS)
def test_shininess_1e4_matches_reference(shading):
    """p = 1e4 against the float64 reference: colour within 1e-3 on >= 99.5 % of pixels (the
    criteria of test_accuracy.py) AND on every pixel where both show the same triangle; all
    finite; in Phong the highlight is really there (peak > 0.5, >= 10 pixels above 0.2).
    Why 1e-3 holds everywhere: p multiplies the relative error of n.h (float32 normals and
    positions, ~1e-7) into ~1e-3 of the highlight's value (measured 1.4e-3 on a highlight of 1.3
    with a light of intensity 20); with intensity 8 the highlight peaks at ~0.55, so its error
    stays near 6e-4."""
    scene = shiny_scene(1e4)
    cam = rd.Camera.look_at(eye=(0.0, 0.3, 5.0), target=(0.0, 0.0, 0.0), yfov=math.radians(20), znear=0.1, zfar=50)
    W, H = 64, 64
    frame = kernel_render(scene, cam, W, H, shading)
    assert_finite(frame, "shininess 1e4")
    ref = reference_render(scene, cam, W, H, shading)
    stats = compare(frame, ref, f"shininess 1e4 {shading}")
    assert_matches(stats, f"shininess 1e4 {shading}")
    same = frame.triangle_id == ref["triangle_id"]
    err = np.abs(frame.color.astype(np.float64) - ref["color"]).max(axis=2)
    assert err[same].max() <= 1e-3, err[same].max()
    if shading == "phong":
        lum = frame.color.max(axis=2)
        assert lum.max() > 0.5 and np.sum(lum > 0.2) >= 10, (lum.max(), np.sum(lum > 0.2))


# ----------------------------------------------------------------------------- a light on the surface

def surface_light_scene(where):
    """A tilted 3 x 3-vertex grid (8 triangles) with a point light exactly on it: at corner vertex
    0 (used by triangles 0 and 1 only), or at the point of barycentrics (0.2, 0.3, 0.5) inside
    triangle 3."""
    u = np.array([2.6, -0.4, -0.6])
    w = np.array([0.3, 2.0, 0.5])
    origin = np.array([0.0, 0.0, -4.0])
    verts = np.array([origin + a * u + b * w for b in (-1, 0, 1) for a in (-1, 0, 1)])
    faces = []
    for r in range(2):
        for c in range(2):
            k = 3 * r + c
            faces += [[k, k + 1, k + 4], [k, k + 4, k + 3]]
    faces = np.array(faces)
    light = verts[0].copy() if where == "vertex" else 0.2 * verts[faces[3, 0]] + 0.3 * verts[faces[3, 1]] + 0.5 * verts[faces[3, 2]]
    scene = rd.Scene(ambient=(0.5, 0.5, 0.5))
    scene.add(rd.Mesh(verts, faces, material=lit((0.6, 0.5, 0.4), ks=0.5, shininess=30.0)))
    scene.add(rd.PointLight(light, (1.0, 1.0, 1.0)))
    scene.add(rd.DirectionalLight((0.0, 0.0, -1.0), (0.3, 0.3, 0.3)))
    return scene, verts, faces, light


def pixel_centre_light_scene():
    """The pixel-exact fan (camera-facing at depth 4) with the light at its centre vertex."""
    tris = fan_screen_triangles()
    verts = np.concatenate([pixel_to_world(t[:, 0], t[:, 1]) for t in tris])
    faces = np.arange(len(verts)).reshape(-1, 3)
    light = pixel_to_world(16.5, 16.5)
    scene = rd.Scene(ambient=(0.5, 0.5, 0.5))
    scene.add(rd.Mesh(verts, faces, material=lit((0.6, 0.5, 0.4), ks=0.5, shininess=30.0)))
    scene.add(rd.PointLight(light, (1.0, 1.0, 1.0)))
    scene.add(rd.DirectionalLight((0.0, 0.0, -1.0), (0.3, 0.3, 0.3)))
    return scene, verts, faces, light


@pytest.mark.parametrize("shading", SHADINGS)
@pytest.mark.parametrize("where", ["vertex", "inside", "pixel-centre vertex"])
def test_light_exactly_on_the_surface(where, shading):
    """No NaN or Inf anywhere, and every colour <= ka Ia + (kd + ks) (I / MIN_R2 + I_dir) (the
    kernel clamps r^2 at MIN_R2 = 1e-20). Away from the singularity the light is the ordinary
    Blinn-Phong one: against the float64 reference, colour within 1e-3 relative (of max(1, |c|))
    on every pixel whose shading point is >= 0.1 units from the light, excluding, for Gouraud with
    the light at a vertex, the two triangles that use that vertex (their vertex light is
    I / MIN_R2 there, the reference's is 0: r = 0 has no value; the kernel's then reaches ~6e15).
    Why 0.15: the light lies in the surface's plane, so n.l = 0 exactly in float64; float32
    positions (|p| ~ 4, error ~2^-24 |p| per coordinate) lift it off the plane by ~1e-6, which
    adds ~kd I 1e-6 / r^3 of diffuse light: measured 1.9e-3 at r = 0.05, 8e-4 at r = 0.1, so
    2.5e-4 at 0.15. "pixel-centre vertex": the light at the fan vertex of
    test_pixel_centres_exactly_on_edges_and_vertices, which is exactly a pixel centre, so that
    pixel shades a point at r ~ 0 (clamped: colour ~1e20 there, still finite and bounded)."""
    if where == "pixel-centre vertex":
        scene, verts, faces, light = pixel_centre_light_scene()
        cam, W, H = exact_camera(), EXACT_W, EXACT_H
        at_light = faces[:, 0] == faces[:, 0]                   # every fan triangle uses the centre
    else:
        scene, verts, faces, light = surface_light_scene(where)
        cam, W, H = rd.Camera(pose=np.eye(4), yfov=math.radians(70), znear=0.1, zfar=50), 64, 48
        at_light = np.any(np.all(verts[faces] == light, axis=2), axis=1)
    frame = kernel_render(scene, cam, W, H, shading)
    assert_finite(frame, f"light on surface {where}")
    bound = 0.05 * 0.5 + (0.6 + 0.5) * (1.0 / MIN_R2 + 0.3)
    assert frame.color.max() <= bound
    ref = reference_render(scene, cam, W, H, shading)
    tid = frame.triangle_id
    same = (tid == ref["triangle_id"]) & (tid >= 0)
    assert same.mean() > 0.2
    pts = np.einsum("hwk,hwkc->hwc", ref["barycentric"], verts[faces][np.maximum(ref["triangle_id"], 0)])
    check = same & (np.linalg.norm(pts - light, axis=2) >= 0.15)
    if shading == "gouraud":
        check &= ~np.isin(tid, np.flatnonzero(at_light))
    if shading == "gouraud" and where == "pixel-centre vertex":
        assert not check.any()              # every fan triangle uses the light's vertex: finite + bound only
        return
    assert check.sum() > 300
    err = np.abs(frame.color[check].astype(np.float64) - ref["color"][check])
    rel = err / np.maximum(1.0, np.abs(ref["color"][check]))
    print(f"\n[light on surface {where} {shading}] max colour {frame.color.max():.3e} (reference "
          f"{ref['color'].max():.3e}), compared {int(check.sum())} px, max rel err {rel.max():.2e}")
    assert rel.max() <= 1e-3


# ----------------------------------------------------------------------------- UVs of 1e4

def uv_plane(uv_offset, fraction, wrap):
    """A camera-facing quad lit so that colour = texel exactly (ka = 0, kd = 1, a directional light
    along the normal): uvs span 4 x 3 repeats of an 8 x 8 random float texture, starting at
    uv_offset + fraction."""
    rng = np.random.default_rng(11)
    texels = rng.uniform(0.0, 1.0, (8, 8, 3)).astype(np.float32)
    tex = rd.Texture(texels, colorspace="linear", wrap=wrap)
    verts = np.array([[-2.0, -1.5, -3.0], [2.0, -1.5, -3.0], [2.0, 1.5, -3.0], [-2.0, 1.5, -3.0]])
    base = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]]) + fraction
    scene = rd.Scene(ambient=(0, 0, 0))
    scene.add(rd.Mesh(verts, [[0, 1, 2], [0, 2, 3]], uvs=base + uv_offset,
                      material=rd.Material(ambient=(0, 0, 0), diffuse=(1, 1, 1), specular=(0, 0, 0),
                                           diffuse_texture=tex)))
    scene.add(rd.DirectionalLight((0.0, 0.0, -1.0), (1.0, 1.0, 1.0)))
    return scene, texels


UV_OFFSET = np.array([1e4, -2e4])


@pytest.mark.parametrize("texture_filter", ["bilinear", "trilinear"])
@pytest.mark.parametrize("wrap", ["repeat", "mirror"])
def test_uv_1e4_matches_the_plane_without_offset(wrap, texture_filter):
    """UVs offset by (1e4, -2e4), a whole number of periods (even, so mirror repeats too):
    - with corner fractions that float32 holds exactly at 1e4 (multiples of 2^-10: 0.25, 0.125)
      the image equals the un-offset plane's within 1e-5 (all interpolation is float64);
    - with fractions float32 must round there (0.3, 0.7: the float32 spacing at 1e4-2e4 is 2^-10
      and 2^-9), each corner uv moves by <= 2^-10 (half the spacing at 2e4), so the sampled
      point moves by <= 2^-10 * 8 texels per axis and the colour by <= 2^-10 * 8 * (Lu + Lv),
      L the largest jump between neighbouring texels of the texture (wrap included): asserted.
    Both un-offset planes match the float64 reference (bilinear): 1e-3 on >= 99.5 % of pixels."""
    cam = rd.Camera(pose=np.eye(4), yfov=math.radians(60), znear=0.1, zfar=50)
    W, H = 64, 48
    for fraction, exact in (((0.25, 0.125), True), ((0.3, 0.7), False)):
        s0, texels = uv_plane(np.zeros(2), np.array(fraction), wrap)
        s1, _ = uv_plane(UV_OFFSET, np.array(fraction), wrap)
        f0 = frame_arrays(kernel_render(s0, cam, W, H, "phong", texture_filter=texture_filter))
        f1 = kernel_render(s1, cam, W, H, "phong", texture_filter=texture_filter)
        assert_finite(f1, "uv 1e4")
        np.testing.assert_array_equal(f1.triangle_id, f0["triangle_id"])
        covered = f0["triangle_id"] >= 0
        assert covered.mean() > 0.6 and np.ptp(f0["color"][covered]) > 0.5      # texture visible
        err = np.abs(f1.color.astype(np.float64) - f0["color"]).max()
        t = np.concatenate([texels, texels[:1]], axis=0) if wrap == "repeat" else texels
        Lv = np.abs(np.diff(t, axis=0)).max()
        t = np.concatenate([texels, texels[:, :1]], axis=1) if wrap == "repeat" else texels
        Lu = np.abs(np.diff(t, axis=1)).max()
        bound = 1e-5 if exact else 2.0 ** -10 * 8 * (Lu + Lv)
        print(f"\n[uv 1e4 {wrap} {texture_filter} fraction {fraction}] max colour difference {err:.2e} "
              f"(bound {bound:.2e})")
        assert err <= bound
        if texture_filter == "bilinear":
            assert_matches(compare(kernel_render(s0, cam, W, H, "phong", texture_filter="bilinear"),
                                   reference_render(s0, cam, W, H, "phong"), "uv plane"), "uv plane")
