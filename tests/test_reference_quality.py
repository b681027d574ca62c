"""render(quality="reference") against analytic results: the exact box-filtered coverage of a
straight edge, the exact pixel-averaged Blinn-Phong of a lit sphere, and depth that float32
cannot resolve. The reference is the truth the accuracy benchmark measures every mode against,
so it is checked here against nothing but mathematics.
"""
import math

import numpy as np
import pytest

import renderer as rd
from renderer.render import REFERENCE_SAMPLES

FOV90 = math.radians(90.0)


def unlit_scene():
    scene = rd.Scene(ambient=(1, 1, 1), background=(0, 0, 0))
    return scene, rd.Material(ambient=(1, 1, 1), diffuse=(0, 0, 0), specular=(0, 0, 0),
                              shininess=1.0)


def pixel_area_inside(a, b, c, x0, y0):
    """Area of the pixel square [x0, x0 + 1] x [y0, y0 + 1] where a x + b y + c >= 0 (float64):
    the square clipped by the half-plane (Sutherland-Hodgman), then the shoelace formula."""
    square = [(x0, y0), (x0 + 1, y0), (x0 + 1, y0 + 1), (x0, y0 + 1)]
    out = []
    for k in range(4):
        p, q = square[k], square[(k + 1) % 4]
        fp = a * p[0] + b * p[1] + c
        fq = a * q[0] + b * q[1] + c
        if fp >= 0:
            out.append(p)
        if (fp >= 0) != (fq >= 0):
            t = fp / (fp - fq)
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    area = 0.0
    for k in range(len(out)):
        (x1, y1), (x2, y2) = out[k], out[(k + 1) % len(out)]
        area += x1 * y2 - x2 * y1
    return abs(area) / 2.0


@pytest.mark.parametrize("k", [4, REFERENCE_SAMPLES])
@pytest.mark.parametrize("slope", [0.37, 2.9])
def test_edge_is_exactly_box_filtered(k, slope):
    """A half-plane of colour 1 over black: each pixel's value is the area of it the half-plane
    covers. k x k jittered strata are unbiased and a straight edge crosses at most 2 k of them,
    each off by at most 1 / k^2, so |error| <= 2 / k (plus 1/512 px of vertex snapping); the
    mean error over the edge pixels is near 0 and their RMS about 1 / (2 k^1.5)."""
    W = H = 40
    scene, mat = unlit_scene()
    # The edge in pixel coordinates (x right, y down) through (6.3, 0) with the given slope dx/dy.
    p0 = np.array([6.3, 0.0])
    d = np.array([slope, 1.0]) / math.hypot(slope, 1.0)
    a, b = d[1], -d[0]  # the half-plane a x + b y + c >= 0 is to the right of the edge
    c = -(a * p0[0] + b * p0[1])
    far = 400.0
    tri_px = [p0 - far * d, p0 + far * d, p0 + far * np.array([a, b])]
    # Pixel -> the z = -1 plane (yfov 90 degrees, square image: NDC = (x, y) there).
    verts = [(2 * x / W - 1, 1 - 2 * y / H, -1.0) for x, y in tri_px]
    scene.add(rd.Mesh(verts, [(0, 1, 2)], material=mat))
    cam = rd.Camera(pose=np.eye(4), yfov=FOV90, znear=0.1, zfar=10.0)
    frame = rd.render(scene, cam, W, H, quality="reference", ssaa=k)
    truth = np.array([[pixel_area_inside(a, b, c, x, y) for x in range(W)] for y in range(H)])
    got = frame.color[..., 0]
    np.testing.assert_array_equal(frame.color[..., 0], frame.color[..., 2])
    err = got - truth
    edge = (truth > 0) & (truth < 1)
    assert edge.sum() >= H  # every row has a partly covered pixel
    np.testing.assert_array_equal(got[~edge], truth[~edge])  # full and empty pixels exactly
    assert np.abs(err).max() <= 2.0 / k + 1.0 / 512
    assert abs(err[edge].mean()) < 0.25 / k ** 1.5
    assert np.sqrt(np.mean(err[edge] ** 2)) < 1.0 / k ** 1.5


def blinn_phong(points, normals, eye, lights, ka, kd, ks, p, ia):
    """Blinn-Phong as docs/conventions.md#blinn-phong-shading gives it, in float64: (n, 3) points
    and unit normals -> (n, 3) colour."""
    out = np.tile(np.asarray(ka) * ia, (len(points), 1))
    v = eye - points
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    for kind, vec, rgb in lights:
        if kind == "point":
            l = vec - points
            r2 = np.sum(l * l, axis=1, keepdims=True)
            l = l / np.sqrt(r2)
            falloff = np.asarray(rgb) / r2
        else:
            l = np.tile(-np.asarray(vec, np.float64) / np.linalg.norm(vec), (len(points), 1))
            falloff = np.asarray(rgb)[None, :]
        h = l + v
        h /= np.linalg.norm(h, axis=1, keepdims=True)
        diff = np.maximum(0.0, np.sum(normals * l, axis=1, keepdims=True))
        spec = np.maximum(0.0, np.sum(normals * h, axis=1, keepdims=True)) ** p
        out += falloff * (np.asarray(kd) * diff + np.asarray(ks) * spec)
    return out


@pytest.mark.parametrize("k, worst, rms", [(REFERENCE_SAMPLES, 1.5e-3, 4e-4), (16, 3e-4, 1e-4)])
def test_lit_sphere_is_the_pixel_average_of_exact_blinn_phong(k, worst, rms):
    """A finely tessellated unit sphere with its exact normals at the vertices, against the
    analytic sphere: per pixel, the mean of exact Blinn-Phong over 16 x 16 ray hits. On interior
    pixels (every ray hits, 2 px from the silhouette) what is left is the sampling error of the
    k x k strata: measured 1.0e-3 worst and 3.2e-4 RMS at k = 8 (the same at 5, 6 and 7
    subdivisions, so not the tessellation), 2.1e-4 and 6.2e-5 at k = 16 (where 5 subdivisions
    would show: 3.6e-4 worst)."""
    import trimesh

    W = H = 48
    centre = np.array([0.0, 0.0, -3.0])
    sphere = trimesh.creation.icosphere(subdivisions=6, radius=1.0)
    verts = np.asarray(sphere.vertices, np.float64)
    ka, kd, ks, p, ia = (0.1, 0.05, 0.0), (0.6, 0.5, 0.3), (0.4, 0.4, 0.4), 20.0, 0.2
    lights = [("point", np.array([2.0, 2.5, 0.0]), (9.0, 9.0, 9.0)),
              ("dir", np.array([-1.0, -0.5, -1.0]), (0.3, 0.2, 0.1))]
    scene = rd.Scene(ambient=(ia,) * 3, background=(0, 0, 0))
    mat = rd.Material(ambient=ka, diffuse=kd, specular=ks, shininess=p)
    scene.add(rd.Mesh(verts + centre, np.asarray(sphere.faces), normals=verts, material=mat))
    scene.add(rd.PointLight(position=lights[0][1], intensity=lights[0][2]))
    scene.add(rd.DirectionalLight(direction=lights[1][1], intensity=lights[1][2]))
    yfov = math.radians(45.0)
    cam = rd.Camera(pose=np.eye(4), yfov=yfov, znear=0.1, zfar=10.0)
    frame = rd.render(scene, cam, W, H, quality="reference", ssaa=k)

    n = 16
    s = (np.arange(n) + 0.5) / n
    t = math.tan(yfov / 2)
    px = (np.arange(W)[:, None] + s[None, :]).ravel()
    py = (np.arange(H)[:, None] + s[None, :]).ravel()
    X, Y = np.meshgrid((2 * px / W - 1) * t, (1 - 2 * py / H) * t)  # (H n, W n)
    dirs = np.stack([X, Y, -np.ones_like(X)], axis=-1).reshape(-1, 3)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    bq = dirs @ centre
    disc = bq * bq - (centre @ centre - 1.0)
    hit = disc > 0
    tt = bq - np.sqrt(np.where(hit, disc, 0.0))
    points = dirs * tt[:, None]
    normals = points - centre
    colour = np.zeros_like(points)
    colour[hit] = blinn_phong(points[hit], normals[hit], np.zeros(3), lights, ka, kd, ks, p, ia)
    truth = colour.reshape(H, n, W, n, 3).mean(axis=(1, 3))
    all_hit = hit.reshape(H, n, W, n).all(axis=(1, 3))
    interior = all_hit.copy()
    for dy in (-2, -1, 1, 2):  # 2 px from the silhouette
        interior &= np.roll(all_hit, dy, axis=0) & np.roll(all_hit, dy, axis=1)
    assert interior.sum() > 400
    err = np.abs(frame.color - truth)[interior]
    assert err.max() < worst
    assert np.sqrt(np.mean(err ** 2)) < rms
    assert frame.color.dtype == np.float64


def test_reference_depth_resolves_what_float32_cannot():
    """Two camera-facing planes 5e-5 apart at distance 1e4 (znear 0.01): their 1/w differ by
    5e-9 relative, far below float32's 6e-8 (both round to the same float32, checked), so the
    fast path's float32 depth buffer keeps the first drawn (the far one), and the reference's
    float64 one shows the near plane everywhere."""
    W = H = 16
    scene = rd.Scene(ambient=(1, 1, 1), background=(0, 0, 0))
    d, sep = 1e4, 5e-5
    assert np.float32(1 / d) == np.float32(1 / (d - sep))
    for z, rgb in ((-d, (0, 0, 1)), (-(d - sep), (1, 0, 0))):  # far drawn first
        mat = rd.Material(ambient=rgb, diffuse=(0, 0, 0), specular=(0, 0, 0), shininess=1.0)
        q = 2 * d
        scene.add(rd.Mesh([(-q, -q, z), (q, -q, z), (q, q, z), (-q, q, z)],
                          [(0, 1, 2), (0, 2, 3)], material=mat))
    cam = rd.Camera(pose=np.eye(4), yfov=FOV90, znear=0.01, zfar=None)
    fast = rd.render(scene, cam, W, H)
    ref = rd.render(scene, cam, W, H, quality="reference", ssaa=2)
    assert (fast.color[..., 2] > 0.5).all()  # float32: the far plane, drawn first, stays
    np.testing.assert_allclose(ref.color, np.broadcast_to([1.0, 0.0, 0.0], ref.color.shape),
                               atol=1e-12)


def test_reference_is_deterministic_and_its_aovs_come_from_one_sample():
    scene, mat = unlit_scene()
    scene.add(rd.Mesh([(-0.7, -0.6, -1.5), (0.8, -0.5, -1.2), (0.1, 0.9, -2.0)], [(0, 1, 2)],
                      material=mat))
    cam = rd.Camera(pose=np.eye(4), yfov=FOV90, znear=0.1, zfar=10.0)
    a = rd.render(scene, cam, 24, 20, quality="reference", ssaa=3)
    b = rd.render(scene, cam, 24, 20, quality="reference", ssaa=3)
    np.testing.assert_array_equal(a.color, b.color)
    partial = (a.color[..., 0] > 0) & (a.color[..., 0] < 1)
    assert partial.sum() > 10
    # The AOVs are one sample's: ids are 0 or -1, never averaged, and depth is 0 exactly where
    # the id is -1.
    assert set(np.unique(a.triangle_id)) == {-1, 0}
    np.testing.assert_array_equal(a.depth == 0, a.triangle_id < 0)
    with pytest.raises(ValueError, match="quality"):
        rd.render(scene, cam, 8, 8, quality="best")
    # The passes are the frame's own size: k beyond the supersampling limit is fine.
    tall = rd.render(scene, cam, 4, 7000, quality="reference", ssaa=5)
    with pytest.raises(ValueError, match="exceeds"):
        rd.render(scene, cam, 4, 7000, ssaa=5)  # 35,000 samples on a side
    assert tall.color.shape == (7000, 4, 3)
