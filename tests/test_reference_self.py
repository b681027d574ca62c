"""Validate the reference renderer (tests/reference_renderer.py) on analytic cases.

These tests do not use the kernel renderer, nor even the renderer package: the reference reads
scene objects by their public attributes only, so plain namespaces stand in for them here.
"""
from __future__ import annotations

import math
from types import SimpleNamespace as NS

import numpy as np
import pytest

from reference_renderer import pixel_rays, reference_render, sample_bilinear
from stability_scenes import icosphere


# ----------------------------------------------------------------------------- scene helpers

def material(ka=(0, 0, 0), kd=(0, 0, 0), ks=(0, 0, 0), p=1.0, tex=None):
    return NS(ambient=np.array(ka, float), diffuse=np.array(kd, float), specular=np.array(ks, float),
              shininess=float(p), diffuse_texture=tex)


def mesh(vertices, faces, normals=None, uvs=None, mat=None, weighting="uniform"):
    return NS(vertices=np.asarray(vertices, float), faces=np.asarray(faces, np.int64),
              normals=None if normals is None else np.asarray(normals, float),
              uvs=None if uvs is None else np.asarray(uvs, float),
              material=mat if mat is not None else material(ka=(1, 1, 1)), normal_weighting=weighting)


def scene(meshes, lights=(), ambient=(0, 0, 0), background=(0, 0, 0)):
    ms = [(m, np.eye(4)) if not isinstance(m, tuple) else m for m in meshes]
    return NS(meshes=ms, lights=list(lights), ambient=np.array(ambient, float),
              background=np.array(background, float))


def point_light(pos, intensity):
    return NS(position=np.array(pos, float), intensity=np.array(intensity, float))


def dir_light(direction, intensity):
    d = np.array(direction, float)
    return NS(direction=d / np.linalg.norm(d), intensity=np.array(intensity, float))


def camera(pose=None, yfov=math.radians(45), znear=0.1, zfar=100.0):
    return NS(pose=np.eye(4) if pose is None else np.asarray(pose, float), yfov=yfov, znear=znear, zfar=zfar)


def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    C = 1 - c
    return np.array([[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
                     [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
                     [z * x * C - y * s, z * y * C + x * s, c + z * z * C]])


def pose_from(R, t):
    P = np.eye(4)
    P[:3, :3] = R
    P[:3, 3] = t
    return P


def quad(corners, **kw):
    """Two CCW triangles (0,1,2), (0,2,3) over the four corners."""
    return mesh(corners, [[0, 1, 2], [0, 2, 3]], **kw)


def world_ray(cam, W, H, i, j):
    """Unit world-space direction of pixel (i, j)'s ray, computed independently of the reference."""
    x = 2 * (i + 0.5) / W - 1
    y = 1 - 2 * (j + 0.5) / H
    t = math.tan(cam.yfov / 2)
    d_cam = np.array([x * t * W / H, y * t, -1.0])
    d = cam.pose[:3, :3] @ d_cam
    return d / np.linalg.norm(d)


def plane_hit(cam, W, H, i, j, point, normal):
    o = cam.pose[:3, 3]
    d = world_ray(cam, W, H, i, j)
    s = np.dot(np.asarray(point) - o, normal) / np.dot(d, normal)
    return o + s * d


def blinn_phong(P, n, eye, lights, ka, kd, ks, p, Ia, tex=1.0):
    """The closed form of docs/conventions.md#blinn-phong-shading, written out for one point."""
    L = np.asarray(ka) * np.asarray(Ia)
    v = (eye - P) / np.linalg.norm(eye - P)
    for light in lights:
        if hasattr(light, "position"):
            to_l = light.position - P
            r2 = np.dot(to_l, to_l)
            l = to_l / math.sqrt(r2)
            E = light.intensity / r2
        else:
            l = -light.direction
            E = light.intensity
        h = (l + v) / np.linalg.norm(l + v)
        L = L + np.asarray(kd) * tex * E * max(0.0, np.dot(n, l)) + np.asarray(ks) * E * max(0.0, np.dot(n, h)) ** p
    return L


# ----------------------------------------------------------------------------- tests

def test_pixel_centre_and_row_order():
    """A tiny triangle around the centre of pixel (i=5, j=2) (row 0 at the top) covers only it."""
    W, H = 16, 8
    cam = camera()
    d = 4.0
    t = math.tan(cam.yfov / 2)
    i, j = 5, 2
    cx = (2 * (i + 0.5) / W - 1) * t * W / H * d
    cy = (1 - 2 * (j + 0.5) / H) * t * d
    e = 0.2 * 2 * t * d / H                     # 0.2 pixel
    tri = mesh([[cx - e, cy - e, -d], [cx + e, cy - e, -d], [cx, cy + e, -d]], [[0, 1, 2]])
    out = reference_render(scene([tri]), cam, W, H)
    expected = np.full((H, W), -1)
    expected[j, i] = 0
    np.testing.assert_array_equal(out["triangle_id"], expected)
    assert out["triangle_id"].dtype == np.int64


def test_screen_facing_quad_depth_exact_any_pose():
    """A large quad perpendicular to the view axis at distance 7 under a rotated, translated camera:
    depth is 7 at every pixel, the normal is the quad's, and the colour is ka * Ia."""
    R = rotation((0.3, 1.0, -0.2), 0.9)
    eye = np.array([1.5, -2.0, 3.0])
    cam = camera(pose_from(R, eye))
    fwd, right, up = -R[:, 2], R[:, 0], R[:, 1]
    c = eye + 7.0 * fwd
    corners = [c + 50 * (-right - up), c + 50 * (right - up), c + 50 * (right + up), c + 50 * (-right + up)]
    m = quad(corners, mat=material(ka=(0.2, 0.4, 0.6)))
    out = reference_render(scene([m], ambient=(2, 2, 2)), cam, 40, 30, shading="phong")
    assert np.all(out["triangle_id"] >= 0)
    np.testing.assert_allclose(out["depth"], 7.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out["normal"], np.broadcast_to(-fwd, (30, 40, 3)), atol=1e-12)
    np.testing.assert_allclose(out["color"], np.broadcast_to([0.4, 0.8, 1.2], (30, 40, 3)), atol=1e-12)


def test_near_far_limits_and_background():
    cam = camera(znear=1.0, zfar=10.0)
    m = quad([[-9, -9, -5], [9, -9, -5], [9, 9, -5], [-9, 9, -5]])
    bg = (0.1, 0.2, 0.3)
    assert np.all(reference_render(scene([m]), cam, 8, 8)["triangle_id"] >= 0)
    for zn, zf in ((5.5, 10.0), (0.1, 4.5)):
        out = reference_render(scene([m], background=bg), camera(znear=zn, zfar=zf), 8, 8)
        assert np.all(out["triangle_id"] == -1)
        assert np.all(out["depth"] == 0) and np.all(out["normal"] == 0)
        np.testing.assert_array_equal(out["color"], np.broadcast_to(bg, (8, 8, 3)))
    # infinite far plane
    far = quad([[-9e6, -9e6, -5e6], [9e6, -9e6, -5e6], [9e6, 9e6, -5e6], [-9e6, 9e6, -5e6]])
    out = reference_render(scene([far]), camera(zfar=None), 8, 8)
    assert np.all(out["triangle_id"] >= 0)
    np.testing.assert_allclose(out["depth"], 5e6, rtol=1e-12)


def test_near_plane_cut_of_tilted_plane():
    """A ground plane y = -0.05 through which the near plane cuts: a pixel is covered iff the
    analytic eye depth of its ray's hit is >= znear (and the ray goes down)."""
    W, H = 64, 48
    R = rotation((1, 0, 0), -math.radians(30))
    cam = camera(pose_from(R, (0, 0, 0)), znear=0.1, zfar=1000)
    y0 = -0.05
    m = quad([[-500, y0, 500], [500, y0, 500], [500, y0, -500], [-500, y0, -500]])
    out = reference_render(scene([m]), cam, W, H)
    fwd = -R[:, 2]
    expected = np.zeros((H, W), bool)
    exp_depth = np.zeros((H, W))
    for j in range(H):
        for i in range(W):
            d = world_ray(cam, W, H, i, j)
            if d[1] >= 0:
                continue
            P = d * (y0 / d[1])
            if abs(P[0]) > 500 or abs(P[2]) > 500:
                continue
            z = np.dot(P, fwd)
            expected[j, i] = z >= 0.1
            exp_depth[j, i] = z if z >= 0.1 else 0.0
    assert expected.any() and (~expected).any()             # the cut is inside the image
    np.testing.assert_array_equal(out["triangle_id"] >= 0, expected)
    np.testing.assert_allclose(out["depth"], exp_depth, rtol=1e-12, atol=0)


def _down_camera(height, W, H, x0=0.0, z0=0.0):
    # looks straight down -Y from (x0, height, z0); image right = +X, image up = -Z
    R = np.column_stack([[1, 0, 0], [0, 0, -1], [0, 1, 0]]).astype(float)
    return camera(pose_from(R, (x0, height, z0)), zfar=1000)


def test_point_light_on_plane_closed_form_phong():
    """Blinn-Phong of a lit plane at pixel centres equals the closed form at the analytic hit."""
    W, H = 32, 24
    cam = _down_camera(3.0, W, H)
    light = point_light((0.4, 2.0, -0.3), (50, 40, 30))
    mat = material(ka=(0.1, 0.2, 0.3), kd=(0.5, 0.6, 0.7), ks=(0.3, 0.3, 0.2), p=20)
    m = quad([[-20, 0, 20], [20, 0, 20], [20, 0, -20], [-20, 0, -20]], normals=[[0, 1, 0]] * 4, mat=mat)
    sc = scene([m], lights=[light], ambient=(0.5, 0.5, 0.5))
    out = reference_render(sc, cam, W, H, shading="phong")
    eye = cam.pose[:3, 3]
    n = np.array([0.0, 1.0, 0.0])
    for (i, j) in [(0, 0), (16, 12), (7, 20), (31, 23), (20, 5)]:
        P = plane_hit(cam, W, H, i, j, (0, 0, 0), n)
        expected = blinn_phong(P, n, eye, [light], mat.ambient, mat.diffuse, mat.specular, mat.shininess, sc.ambient)
        np.testing.assert_allclose(out["color"][j, i], expected, rtol=1e-12, atol=1e-14)
        assert out["depth"][j, i] == pytest.approx(3.0, abs=1e-12)
    # the diffuse part alone, in the textbook form kd * I * h / r^3
    mat2 = material(kd=(1, 1, 1))
    out2 = reference_render(scene([quad(m.vertices, mat=mat2)], lights=[light]), cam, W, H)
    P = plane_hit(cam, W, H, 16, 12, (0, 0, 0), n)
    r = np.linalg.norm(light.position - P)
    np.testing.assert_allclose(out2["color"][12, 16], light.intensity * 2.0 / r ** 3, rtol=1e-12)


def test_flat_evaluates_at_centroid_with_face_normal():
    W, H = 32, 32
    cam = _down_camera(3.0, W, H)
    light = point_light((0.4, 2.0, -0.3), (50, 40, 30))
    mat = material(ka=(0.1, 0.2, 0.3), kd=(0.5, 0.6, 0.7), ks=(0.3, 0.3, 0.2), p=20)
    verts = np.array([[-3, 0, 3], [3, 0, 3], [0, 0, -3]], float)
    # the vertex normals are tilted: flat shading must ignore them
    m = mesh(verts, [[0, 1, 2]], normals=[[0.3, 1, 0], [0, 1, 0.4], [-0.2, 1, 0]], mat=mat)
    out = reference_render(scene([m], lights=[light], ambient=(0.5,) * 3), cam, W, H, shading="flat")
    hit = out["triangle_id"] == 0
    assert hit.sum() > 100
    expected = blinn_phong(verts.mean(axis=0), np.array([0, 1, 0.0]), cam.pose[:3, 3], [light],
                           mat.ambient, mat.diffuse, mat.specular, mat.shininess, (0.5,) * 3)
    np.testing.assert_allclose(out["color"][hit], np.broadcast_to(expected, (hit.sum(), 3)), rtol=1e-12)
    np.testing.assert_allclose(out["normal"][hit], np.broadcast_to([0, 1, 0], (hit.sum(), 3)), atol=0)


def test_gouraud_interpolates_vertex_colours():
    """On a triangle viewed obliquely, Gouraud = 3-D barycentric blend of the closed-form vertex colours."""
    W, H = 40, 30
    R = rotation((1, 0, 0), -math.radians(50))
    cam = camera(pose_from(R, (0.2, 2.0, 2.5)), zfar=100)
    light = point_light((1.0, 3.0, 0.5), (30, 30, 30))
    mat = material(ka=(0.1, 0.1, 0.1), kd=(0.5, 0.6, 0.7), ks=(0.4, 0.3, 0.2), p=8)
    verts = np.array([[-3, 0, 2], [3, 0, 2], [0, 0, -4]], float)
    normals = np.array([[0.3, 1, 0], [0, 1, 0.4], [-0.2, 1, -0.1]])
    m = mesh(verts, [[0, 1, 2]], normals=normals, mat=mat)
    sc = scene([m], lights=[light], ambient=(1,) * 3)
    out = reference_render(sc, cam, W, H, shading="gouraud")
    nu = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    eye = cam.pose[:3, 3]
    cv = [blinn_phong(verts[k], nu[k], eye, [light], mat.ambient, mat.diffuse, mat.specular, mat.shininess, (1,) * 3)
          for k in range(3)]
    checked = 0
    for j in range(0, H, 3):
        for i in range(0, W, 3):
            P = plane_hit(cam, W, H, i, j, (0, 0, 0), np.array([0, 1.0, 0]))
            # 2-D barycentrics of P in the xz-plane
            A = np.array([[verts[1, 0] - verts[0, 0], verts[2, 0] - verts[0, 0]],
                          [verts[1, 2] - verts[0, 2], verts[2, 2] - verts[0, 2]]])
            b1, b2 = np.linalg.solve(A, [P[0] - verts[0, 0], P[2] - verts[0, 2]])
            b = np.array([1 - b1 - b2, b1, b2])
            if b.min() < -1e-6:
                assert out["triangle_id"][j, i] == -1
                continue
            if b.min() < 1e-6:
                continue                                        # on an edge: either way
            assert out["triangle_id"][j, i] == 0
            np.testing.assert_allclose(out["color"][j, i], b[0] * cv[0] + b[1] * cv[1] + b[2] * cv[2], rtol=1e-11)
            n = b @ nu
            np.testing.assert_allclose(out["normal"][j, i], n / np.linalg.norm(n), atol=1e-12)
            checked += 1
    assert checked > 30


def test_directional_light_has_no_falloff():
    W, H = 24, 24
    cam = _down_camera(5.0, W, H)
    light = dir_light((0.3, -1.0, -0.5), (2.0, 1.5, 1.0))
    # two planes at different heights: same diffuse term
    lo = quad([[-50, -40, 50], [50, -40, 50], [50, -40, -50], [-50, -40, -50]], mat=material(kd=(0.5, 0.5, 0.5)))
    hi = quad([[-1, 0, 1], [1, 0, 1], [1, 0, -1], [-1, 0, -1]], mat=material(kd=(0.5, 0.5, 0.5)))
    out = reference_render(scene([lo, hi], lights=[light]), cam, W, H, shading="phong")
    assert np.any(out["triangle_id"] >= 2) and np.any(out["triangle_id"] <= 1)
    expected = 0.5 * light.intensity * np.dot([0, 1, 0], -light.direction)
    np.testing.assert_allclose(out["color"].reshape(-1, 3), np.broadcast_to(expected, (W * H, 3)), rtol=1e-13)
    # with specular: closed form at one pixel, h from l = -direction and the view vector
    mat = material(kd=(0.2, 0.2, 0.2), ks=(1, 1, 1), p=5)
    out = reference_render(scene([quad(lo.vertices, mat=mat)], lights=[light]), cam, W, H)
    P = plane_hit(cam, W, H, 3, 17, (0, -40, 0), np.array([0, 1.0, 0]))
    exp = blinn_phong(P, np.array([0, 1.0, 0]), cam.pose[:3, 3], [light], (0,) * 3, mat.diffuse, mat.specular, 5, (0,) * 3)
    np.testing.assert_allclose(out["color"][17, 3], exp, rtol=1e-12)


def test_specular_not_gated_by_n_dot_l():
    """A light below the plane (n·l < 0) still gives a specular term when n·h > 0 (no extra clamp)."""
    W, H = 8, 8
    cam = _down_camera(1.0, W, H)
    light = dir_light((0, 0.1, 1.0), (1, 1, 1))        # grazing from below: l = -(0, 0.1, 1)/|.|
    n = np.array([0, 1.0, 0])
    mat = material(kd=(1, 1, 1), ks=(1, 1, 1), p=1)
    m = quad([[-9, 0, 9], [9, 0, 9], [9, 0, -9], [-9, 0, -9]], mat=mat)
    out = reference_render(scene([m], lights=[light]), cam, W, H)
    P = plane_hit(cam, W, H, 2, 6, (0, 0, 0), n)
    l = -light.direction
    v = (cam.pose[:3, 3] - P) / np.linalg.norm(cam.pose[:3, 3] - P)
    h = (l + v) / np.linalg.norm(l + v)
    assert np.dot(n, l) < 0 and np.dot(n, h) > 0
    np.testing.assert_allclose(out["color"][6, 2], [np.dot(n, h)] * 3, rtol=1e-12)


def test_sphere_silhouette_matches_analytic_cone():
    """An off-axis inscribed icosphere: a ray hits iff its angle to the centre direction is below
    asin(R / D) (up to the polyhedron's deviation, < 0.05 px here; never outside the sphere)."""
    W, H = 96, 72
    R = rotation((0.2, 1, 0.1), 0.4)
    eye = np.array([0.3, -0.2, 0.5])
    cam = camera(pose_from(R, eye), yfov=math.radians(40))
    centre = eye + R @ np.array([0.6, -0.3, -4.0])
    radius = 1.1
    v, f = icosphere(4)
    verts = v * radius + centre
    out = reference_render(scene([mesh(verts, f, normals=v)]), cam, W, H, shading="phong")
    c = centre - eye
    D = np.linalg.norm(c)
    half = math.asin(radius / D)
    # smallest distance from the centre to the polyhedron's faces
    tri = verts[f]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    r_in = np.min(np.abs(np.sum((tri[:, 0] - centre) * fn, axis=1)))
    half_in = math.asin(r_in / D)
    pix_angle = cam.yfov / H                                    # ~ angle of one pixel
    assert (half - half_in) / pix_angle < 0.05
    hit = out["triangle_id"] >= 0
    for j in range(H):
        for i in range(W):
            d = world_ray(cam, W, H, i, j)
            ang = math.acos(np.clip(np.dot(d, c) / D, -1, 1))
            if ang > half:
                assert not hit[j, i], (i, j)
            elif ang < half_in:
                assert hit[j, i], (i, j)
                if ang > 0.8 * half:
                    continue
                # depth and normal on the tessellated sphere, close to the true sphere's
                b = np.dot(d, c)
                s = b - math.sqrt(b * b - D * D + radius * radius)
                P = eye + s * d
                z = np.dot(P - eye, -R[:, 2])
                assert abs(out["depth"][j, i] - z) < 3 * (radius - r_in)
                assert np.linalg.norm(out["normal"][j, i] - (P - centre) / radius) < 2e-2
    assert hit.sum() > 0.5 * math.pi * (half / pix_angle) ** 2


def test_bilinear_texel_convention():
    tex = NS(texels=np.arange(2 * 4 * 3, dtype=np.float32).reshape(2, 4, 3), wrap="repeat")
    T = tex.texels.astype(float)
    # texel centres: (k + 0.5) / W
    np.testing.assert_array_equal(sample_bilinear(tex, np.array([[0.125, 0.25]])), T[0, 0][None])
    np.testing.assert_array_equal(sample_bilinear(tex, np.array([[0.625, 0.75]])), T[1, 2][None])
    # half-way between texel columns 1 and 2 on row 0
    np.testing.assert_allclose(sample_bilinear(tex, np.array([[0.5, 0.25]])), (0.5 * (T[0, 1] + T[0, 2]))[None])
    # u = 0 wraps: half texel 0, half texel 3 (repeat); v = 0: rows 0 and 1 (repeat)
    np.testing.assert_allclose(sample_bilinear(tex, np.array([[0.0, 0.25]])), (0.5 * (T[0, 0] + T[0, 3]))[None])
    np.testing.assert_allclose(sample_bilinear(tex, np.array([[0.125, 0.0]])), (0.5 * (T[0, 0] + T[1, 0]))[None])
    clamp = NS(texels=tex.texels, wrap="clamp")
    np.testing.assert_allclose(sample_bilinear(clamp, np.array([[0.0, 0.25]])), T[0, 0][None])
    mirror = NS(texels=tex.texels, wrap="mirror")
    np.testing.assert_allclose(sample_bilinear(mirror, np.array([[-0.125, 0.25]])), T[0, 0][None])
    np.testing.assert_allclose(sample_bilinear(mirror, np.array([[1.125, 0.25]])), T[0, 3][None])


def test_perspective_correct_uv_on_tilted_plane():
    """A uv-mapped plane tilted 60 degrees away: the texture (a linear ramp, so bilinear returns uv
    exactly) shows the uv of the analytic 3-D hit point, not the screen-space affine blend."""
    W, H = 48, 48
    cam = camera(zfar=100)
    tw, th = 64, 32
    texels = np.zeros((th, tw, 3), np.float32)
    texels[:, :, 0] = ((np.arange(tw) + 0.5) / tw)[None, :]
    texels[:, :, 1] = ((np.arange(th) + 0.5) / th)[:, None]
    tex = NS(texels=texels, wrap="clamp")
    # plane through (0, 0, -3), tilted about X: local axes ex = X, ey = (0, cos, -sin)
    a = math.radians(60)
    ex = np.array([1.0, 0, 0])
    ey = np.array([0, math.cos(a), -math.sin(a)])
    c0 = np.array([0, 0, -3.0])
    s = 2.5
    corners = [c0 + s * (-ex - ey), c0 + s * (ex - ey), c0 + s * (ex + ey), c0 + s * (-ex + ey)]
    uvs = [[0, 0], [1, 0], [1, 1], [0, 1]]
    nrm = np.cross(ex, ey)
    m = quad(corners, uvs=uvs, mat=material(kd=(1, 1, 1), tex=tex))
    sc = scene([m], lights=[dir_light(-nrm, (1, 1, 1))])
    out = reference_render(sc, cam, W, H, shading="phong")
    max_affine_err = 0.0
    checked = 0
    sx = lambda p: ((p[0] / -p[2]) / math.tan(cam.yfov / 2) + 1) * W / 2     # screen position
    sy = lambda p: (1 - (p[1] / -p[2]) / math.tan(cam.yfov / 2)) * H / 2
    for j in range(H):
        for i in range(W):
            P = plane_hit(cam, W, H, i, j, c0, nrm)
            u = np.dot(P - c0, ex) / (2 * s) + 0.5
            v = np.dot(P - c0, ey) / (2 * s) + 0.5
            if not (0.5 / th < u < 1 - 0.5 / th and 0.5 / th < v < 1 - 0.5 / th):
                continue
            np.testing.assert_allclose(out["color"][j, i, :2], [u, v], atol=1e-9)
            # screen-space affine uv (what a non-perspective-correct interpolator would give)
            tri = [corners[0], corners[1], corners[2]] if u >= v else [corners[0], corners[2], corners[3]]
            tuv = np.array([uvs[0], uvs[1], uvs[2]] if u >= v else [uvs[0], uvs[2], uvs[3]], float)
            A = np.array([[sx(tri[1]) - sx(tri[0]), sx(tri[2]) - sx(tri[0])],
                          [sy(tri[1]) - sy(tri[0]), sy(tri[2]) - sy(tri[0])]])
            b1, b2 = np.linalg.solve(A, [i + 0.5 - sx(tri[0]), j + 0.5 - sy(tri[0])])
            affine = (1 - b1 - b2) * tuv[0] + b1 * tuv[1] + b2 * tuv[2]
            max_affine_err = max(max_affine_err, float(np.max(np.abs(affine - [u, v]))))
            checked += 1
    assert checked > 300
    assert max_affine_err > 0.02        # the test distinguishes perspective-correct from affine


def test_missing_normals_uniform_weighting_and_pose_inverse_transpose():
    """Vertex normals from unit face normals (uniform, not area-weighted), transformed by the pose;
    given normals transform by the inverse transpose."""
    # a tent: a large and a small face sharing the edge x = 0
    verts = np.array([[0, 1, -5], [0, 1, 5], [-4, 0, 5], [-4, 0, -5], [1, 0, 5], [1, 0, -5]], float)
    faces = [[0, 3, 2], [0, 2, 1], [0, 1, 4], [0, 4, 5]]
    S = np.diag([2.0, 1.0, 1.0, 1.0])                          # non-uniform scale in the pose
    S[:3, 3] = [0.0, -1.0, 0.0]
    wv = verts @ S[:3, :3].T + S[:3, 3]
    nl = np.cross(wv[3] - wv[0], wv[2] - wv[0])
    nr = np.cross(wv[1] - wv[0], wv[4] - wv[0])
    nl /= np.linalg.norm(nl)
    nr /= np.linalg.norm(nr)
    ridge = (nl + nr) / np.linalg.norm(nl + nr)
    W, H = 64, 64
    cam = _down_camera(10.0, W, H)
    out = reference_render(scene([(mesh(verts, faces), S)]), cam, W, H, shading="phong")
    # the pixel column just left of x = 0 (the ridge) on the left faces: normal ~ interpolated
    # between the ridge normal and the left face normal; at a hit, check against the barycentrics
    b = out["barycentric"]
    tid = out["triangle_id"]
    vn = {0: ridge, 1: ridge, 2: nl, 3: nl, 4: nr, 5: nr}
    n_checked = 0
    for j in range(H):
        for i in range(W):
            if tid[j, i] < 0:
                continue
            f = faces[tid[j, i]]
            n = sum(b[j, i, k] * vn[f[k]] for k in range(3))
            np.testing.assert_allclose(out["normal"][j, i], n / np.linalg.norm(n), atol=1e-12)
            n_checked += 1
    assert n_checked > 500
    # area weighting would differ (the faces have very different areas): make sure it does
    assert np.linalg.norm(np.cross(wv[3] - wv[0], wv[2] - wv[0])) > 3 * np.linalg.norm(np.cross(wv[1] - wv[0], wv[4] - wv[0]))
    # given normals under the scaled pose: inverse transpose
    n_model = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    flat_q = quad([[-3, 0, 3], [3, 0, 3], [3, 0, -3], [-3, 0, -3]], normals=[n_model] * 4)
    out = reference_render(scene([(flat_q, S)]), cam, 16, 16, shading="phong")
    expect = np.linalg.inv(S[:3, :3]).T @ n_model
    expect /= np.linalg.norm(expect)
    hit = out["triangle_id"] >= 0
    np.testing.assert_allclose(out["normal"][hit], np.broadcast_to(expect, (hit.sum(), 3)), atol=1e-12)


def test_zero_normals_and_degenerate_triangles_no_nan():
    verts = np.array([[-1, -1, -3], [1, -1, -3], [1, 1, -3], [-1, 1, -3],
                      [0, 0, -2], [0, 0, -2], [0.5, 0.5, -2]], float)
    faces = [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 4, 4]]        # two real, two zero-area, nearer
    normals = np.zeros_like(verts)
    light = point_light((0, 0, 0), (1, 1, 1))
    for sh in ("flat", "gouraud", "phong"):
        for nrm in (normals, None):
            m = mesh(verts, faces, normals=nrm, mat=material(ka=(0.1,) * 3, kd=(1, 1, 1), ks=(1, 1, 1), p=10))
            out = reference_render(scene([m], lights=[light], ambient=(1, 1, 1)), camera(), 32, 32, shading=sh)
            for k in ("color", "depth", "normal"):
                assert np.all(np.isfinite(out[k])), (sh, k)
            tid = out["triangle_id"]
            assert set(np.unique(tid)) <= {-1, 0, 1}
            hit = tid >= 0
            # zero vertex normals fall back to the face normal (0, 0, 1)
            np.testing.assert_allclose(out["normal"][hit], np.broadcast_to([0, 0, 1.0], (hit.sum(), 3)), atol=1e-12)
    # a triangle whose every normal is zero and which is degenerate contributes nothing, not NaN
    m = mesh([[0, 0, -2], [1, 1, -2], [2, 2, -2]], [[0, 1, 2]], normals=np.zeros((3, 3)))
    out = reference_render(scene([m], lights=[light]), camera(), 16, 16)
    assert np.all(out["triangle_id"] == -1) and np.all(np.isfinite(out["color"]))


def test_nearest_wins_and_exact_ties_go_to_lower_index():
    cam = camera()
    far = quad([[-9, -9, -6], [9, -9, -6], [9, 9, -6], [-9, 9, -6]], mat=material(ka=(0, 1, 0)))
    near = quad([[-1, -1, -5], [1, -1, -5], [1, 1, -5], [-1, 1, -5]], mat=material(ka=(1, 0, 0)))
    for order in ((far, near), (near, far)):
        out = reference_render(scene(list(order), ambient=(1, 1, 1)), cam, 32, 32)
        near_ids = {2, 3} if order[0] is far else {0, 1}
        red = np.all(out["color"] == [1, 0, 0], axis=2)
        assert red.sum() > 0
        np.testing.assert_array_equal(red, np.isin(out["triangle_id"], list(near_ids)))
        np.testing.assert_allclose(out["depth"][red], 5.0, atol=1e-12)
    # identical coincident quads: the first one's triangles win everywhere
    out = reference_render(scene([near, near], ambient=(1, 1, 1)), cam, 32, 32)
    assert set(np.unique(out["triangle_id"])) == {-1, 0, 1}
    # triangle ids run over meshes in order
    out = reference_render(scene([far, far, near], ambient=(1, 1, 1)), cam, 32, 32)
    assert set(np.unique(out["triangle_id"])) == {0, 1, 4, 5}


def test_pixel_rays_scaling():
    cam = camera(yfov=math.radians(60))
    d = pixel_rays(cam, 20, 10)
    assert d.shape == (10, 20, 3) and np.all(d[..., 2] == -1)
    t = math.tan(math.radians(30))
    assert d[0, 0, 0] == pytest.approx(-(1 - 1 / 20) * t * 2, rel=1e-14)
    assert d[0, 0, 1] == pytest.approx((1 - 1 / 10) * t, rel=1e-14)
