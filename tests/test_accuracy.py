"""The kernel renderer against the independent float64 reference (tests/reference_renderer.py).

Criteria (unless a test says otherwise): >= 99.5 % of pixels within 1e-3 absolute in linear colour
(max over channels), triangle ids equal on >= 99.5 % of pixels, and where both hit the same triangle
an eye-depth relative error below 1e-5 plus what sub-pixel snapping explains. The few pixels allowed
to differ are edge ties: the kernel snaps vertices to 1/256 pixel and applies the top-left rule, the
reference casts exact rays.

Snapping and depth: moving each vertex by at most 1/512 pixel (x and y) moves every point of the
triangle by at most that much, so the kernel's depth at a pixel is the exact depth of the triangle's
plane at a point within 1/512 pixel of the pixel centre: |1/d_kernel - 1/d_exact| <= (|g_x| + |g_y|)/512
with g the screen gradient of 1/d (the reference returns it). On grazing planes near the horizon this
is far above 1e-5 (e.g. 1.9e-3 on the 1000 x 1000 ground quad), which is why the bound is added; the
Spot tests also compare with the reference's snapping emulation (snap_bits=8) at 1e-6.

Run with -s to see the measured fractions.
"""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

import renderer as rd
from reference_renderer import reference_render
from stability_scenes import ground_grid

HERE = os.path.dirname(os.path.abspath(__file__))
SPOT_DIR = os.path.join(HERE, "..", "scenes", "spot")
SPOT_OBJ = os.path.join(SPOT_DIR, "spot.obj")
SPOT_TEX = os.path.join(SPOT_DIR, "spot_texture.png")

COLOR_TOL = 1e-3
MIN_FRACTION = 0.995
DEPTH_RTOL = 1e-5
SNAP = 1.0 / 512.0          # the largest vertex displacement of 8-bit sub-pixel snapping, per axis


# ----------------------------------------------------------------------------- helpers

def kernel_render(scene, camera, width, height, shading="phong", **kw):
    frame = rd.render(scene, camera, width=width, height=height, shading=shading,
                      visibility="zbuffer", cull="none", **kw)
    assert frame.color.shape == (height, width, 3) and frame.color.dtype == np.float32
    assert frame.depth.shape == (height, width) and frame.depth.dtype == np.float32
    assert frame.normal.shape == (height, width, 3)
    assert frame.triangle_id.shape == (height, width) and frame.triangle_id.dtype == np.int32
    return frame


def compare(frame, ref, label):
    """Match statistics of a Frame against a reference dict; prints them and the worst pixels."""
    err = np.max(np.abs(frame.color.astype(np.float64) - ref["color"]), axis=2)
    color_ok = float(np.mean(err <= COLOR_TOL))
    tid, rtid = frame.triangle_id.astype(np.int64), ref["triangle_id"]
    id_ok = float(np.mean(tid == rtid))
    same = (tid == rtid) & (rtid >= 0)
    depth_rel = 0.0
    depth_ratio = 0.0
    depth_plain_ok = 1.0
    normal_err = 0.0
    if same.any():
        d_ref = ref["depth"][same]
        rel = np.abs(frame.depth[same].astype(np.float64) - d_ref) / d_ref
        g = ref["inv_depth_grad"][same]
        allowed = DEPTH_RTOL + 1.01 * d_ref * (np.abs(g[:, 0]) + np.abs(g[:, 1])) * SNAP
        depth_rel = float(rel.max())
        depth_ratio = float(np.max(rel / allowed))
        depth_plain_ok = float(np.mean(rel < DEPTH_RTOL))
        normal_err = float(np.max(np.abs(frame.normal[same].astype(np.float64) - ref["normal"][same])))
    stats = dict(color_ok=color_ok, id_ok=id_ok, depth_rel=depth_rel, depth_ratio=depth_ratio,
                 depth_plain_ok=depth_plain_ok, normal_err=normal_err,
                 covered=float(np.mean(rtid >= 0)), max_color_err=float(err.max()))
    print(f"\n[{label}] colour within {COLOR_TOL:g}: {100 * color_ok:.3f} %   triangle id equal: "
          f"{100 * id_ok:.3f} %   reference coverage: {100 * stats['covered']:.1f} %   max colour err: "
          f"{err.max():.2e}\n    same triangle: max depth rel err {depth_rel:.2e} ({100 * depth_plain_ok:.2f} % "
          f"< {DEPTH_RTOL:g}; max err / (1e-5 + snapping bound) = {depth_ratio:.3f}), "
          f"max |normal| err {normal_err:.2e}")
    if color_ok < 1.0:
        worst = np.argsort(err.ravel())[::-1][:5]
        for flat_index in worst:
            j, i = divmod(int(flat_index), err.shape[1])
            if err[j, i] <= COLOR_TOL:
                break
            print(f"    pixel (i={i}, j={j}): reference {np.round(ref['color'][j, i], 6).tolist()} "
                  f"tri {rtid[j, i]}, kernel {np.round(frame.color[j, i], 6).tolist()} tri {tid[j, i]}")
    return stats


def assert_matches(stats, label, min_fraction=MIN_FRACTION, color_fraction=None):
    color_fraction = min_fraction if color_fraction is None else color_fraction
    assert stats["color_ok"] >= color_fraction, f"{label}: only {100 * stats['color_ok']:.3f} % of pixels match in colour"
    assert stats["id_ok"] >= min_fraction, f"{label}: only {100 * stats['id_ok']:.3f} % of triangle ids match"
    assert stats["depth_ratio"] <= 1.0, (f"{label}: depth error {stats['depth_rel']:.3e} exceeds 1e-5 plus the "
                                         f"snapping bound by a factor {stats['depth_ratio']:.2f}")


def rotation_y(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    pose = np.eye(4)
    pose[0, 0], pose[0, 2], pose[2, 0], pose[2, 2] = c, s, -s, c
    return pose


def camera_pose(eye, pitch_deg):
    """Camera at `eye` looking down -Z, pitched by pitch_deg about +X (negative looks down)."""
    a = math.radians(pitch_deg)
    pose = np.eye(4)
    pose[1, 1], pose[1, 2], pose[2, 1], pose[2, 2] = math.cos(a), -math.sin(a), math.sin(a), math.cos(a)
    pose[:3, 3] = eye
    return pose


# ----------------------------------------------------------------------------- (a) Spot

def check_against_snapped(frame, scene, cam, shading, label):
    """Against the reference with 8-bit snapping emulated, the kernel must agree much more tightly:
    triangle ids on 99.9 %, colour within 1e-4 on 99.9 %, depth relative error < 1e-6."""
    H, W = frame.triangle_id.shape
    snapped = reference_render(scene, cam, W, H, shading, snap_bits=8)
    tid = frame.triangle_id.astype(np.int64)
    same = (tid == snapped["triangle_id"]) & (tid >= 0)
    id_ok = float(np.mean(tid == snapped["triangle_id"]))
    err = np.max(np.abs(frame.color.astype(np.float64) - snapped["color"]), axis=2)
    color_ok = float(np.mean(err <= 1e-4))
    rel = np.abs(frame.depth[same] - snapped["depth"][same]) / snapped["depth"][same]
    print(f"    vs snapped reference: triangle id equal {100 * id_ok:.3f} %, colour within 1e-4 "
          f"{100 * color_ok:.3f} %, max depth rel err {rel.max():.2e}")
    assert id_ok >= 0.999, f"{label}: ids vs snapped reference {100 * id_ok:.3f} %"
    assert color_ok >= 0.999, f"{label}: colour vs snapped reference {100 * color_ok:.3f} %"
    assert rel.max() < 1e-6, f"{label}: depth vs snapped reference {rel.max():.3e}"


@pytest.fixture(scope="module")
def spot_data():
    trimesh = pytest.importorskip("trimesh")
    tm = trimesh.load(SPOT_OBJ, process=False, maintain_order=True)
    return (np.asarray(tm.vertices), np.asarray(tm.faces), np.asarray(tm.vertex_normals),
            np.asarray(tm.visual.uv))


def spot_scene(spot_data, textured=False):
    v, f, n, uv = spot_data
    scene = rd.Scene(ambient=(10, 10, 10))
    material = rd.Material(ambient=(0.005,) * 3, diffuse=(0.58, 0.47, 0.36), specular=(0.7937,) * 3,
                           shininess=150,
                           diffuse_texture=rd.Texture(SPOT_TEX) if textured else None)
    scene.add(rd.Mesh(v, f, normals=n, uvs=uv if textured else None, material=material), pose=rotation_y(140))
    scene.add(rd.PointLight((20, 20, 20), (500, 500, 500)))
    scene.add(rd.PointLight((-20, 20, 0), (500, 500, 500)))
    return scene


SPOT_CAMERA = dict(eye=(0, 0.1, 2.3), target=(0, 0.1, 0), up=(0, 1, 0), yfov=math.radians(45), znear=0.1, zfar=50)


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_spot_matches_reference(spot_data, shading):
    scene = spot_scene(spot_data)
    cam = rd.Camera.look_at(**SPOT_CAMERA)
    frame = kernel_render(scene, cam, 256, 256, shading)
    ref = reference_render(scene, cam, 256, 256, shading)
    stats = compare(frame, ref, f"spot {shading}")
    assert stats["covered"] > 0.3                       # Spot fills much of the frame
    assert_matches(stats, f"spot {shading}")
    check_against_snapped(frame, scene, cam, shading, f"spot {shading}")
    # background pixels are exactly the background colour in both
    bg = (frame.triangle_id < 0) & (ref["triangle_id"] < 0)
    assert np.all(frame.color[bg] == np.float32(0)) and np.all(frame.depth[bg] == 0)
    assert np.all(frame.normal[bg] == 0)


def test_spot_textured_phong_matches_reference(spot_data):
    scene = spot_scene(spot_data, textured=True)
    cam = rd.Camera.look_at(**SPOT_CAMERA)
    # the reference filters bilinearly at the base level
    frame = kernel_render(scene, cam, 256, 256, "phong", texture_filter="bilinear")
    ref = reference_render(scene, cam, 256, 256, "phong")
    stats = compare(frame, ref, "spot textured phong (bilinear)")
    assert_matches(stats, "spot textured phong")
    check_against_snapped(frame, scene, cam, "phong", "spot textured phong")
    # the texture must actually change the image (else this test could not fail on texturing)
    plain = reference_render(spot_scene(spot_data), cam, 256, 256, "phong")
    assert np.mean(np.max(np.abs(plain["color"] - ref["color"]), axis=2) > 1e-2) > 0.2


@pytest.mark.parametrize("shading", ["flat", "phong"])
def test_spot_mirrored_pose_without_normals(spot_data, shading):
    """Spot without file normals (so the uniform N_v scheme runs) under a mirroring pose (det < 0).
    A mirror reverses the winding (glTF), so face normals and the vertex normals summed from them
    must both stay outward: the mirrored cow is lit like its unmirrored twin."""
    v, f, _, _ = spot_data
    scene = rd.Scene(ambient=(10, 10, 10))
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0])
    scene.add(rd.Mesh(v, f, material=rd.Material(ambient=(0.005,) * 3, diffuse=(0.58, 0.47, 0.36),
                                                 specular=(0.7937,) * 3, shininess=150)),
              pose=rotation_y(140) @ mirror)
    scene.add(rd.PointLight((20, 20, 20), (500, 500, 500)))
    scene.add(rd.PointLight((-20, 20, 0), (500, 500, 500)))
    cam = rd.Camera.look_at(**SPOT_CAMERA)
    frame = kernel_render(scene, cam, 128, 128, shading)
    ref = reference_render(scene, cam, 128, 128, shading)
    stats = compare(frame, ref, f"spot mirrored, computed normals, {shading}")
    assert_matches(stats, f"spot mirrored {shading}")


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_multiple_meshes_materials_and_poses(shading):
    """Triangle ids run over meshes in order; a textured material on a mesh without uvs is
    untextured; poses translate, rotate and scale non-uniformly (normals by the inverse transpose)."""
    rng = np.random.default_rng(5)
    tex = rd.Texture(rng.integers(0, 256, size=(8, 8, 3)).astype(np.uint8))
    textured = rd.Material(ambient=(0.05,) * 3, diffuse=(0.9, 0.8, 0.7), specular=(0.4,) * 3, shininess=30,
                           diffuse_texture=tex)
    other = rd.Material(ambient=(0.02, 0.03, 0.04), diffuse=(0.2, 0.5, 0.9), specular=(0.8,) * 3, shininess=5)
    grid_v = np.array([[x, y, 0.0] for y in np.linspace(-1, 1, 5) for x in np.linspace(-1, 1, 5)])
    grid_f = np.array([[r * 5 + c, r * 5 + c + 1, r * 5 + c + 6] for r in range(4) for c in range(4)]
                      + [[r * 5 + c, r * 5 + c + 6, r * 5 + c + 5] for r in range(4) for c in range(4)])
    bent = grid_v.copy()
    bent[:, 2] = 0.3 * np.cos(2 * bent[:, 0]) * np.cos(1.5 * bent[:, 1])
    uvs = (grid_v[:, :2] + 1) / 2 * 1.5          # beyond 1: repeat wrapping
    scene = rd.Scene(ambient=(1, 1, 1), background=(0.1, 0.1, 0.1))
    poses = []
    for k, (mat, with_uv, with_n) in enumerate([(textured, True, False), (textured, False, True), (other, True, True)]):
        pose = np.eye(4)
        a = 0.4 * (k - 1)
        pose[:3, :3] = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]]) @ np.diag([0.9, 0.6 + 0.3 * k, 1.2])
        pose[:3, 3] = [1.5 * (k - 1), 0.2 * k - 0.2, -2.6 - 0.4 * k]
        normals = None
        if with_n:
            normals = np.column_stack([0.6 * np.sin(2 * bent[:, 0]) * np.cos(1.5 * bent[:, 1]),
                                       0.45 * np.cos(2 * bent[:, 0]) * np.sin(1.5 * bent[:, 1]), np.ones(len(bent))])
        scene.add(rd.Mesh(bent, grid_f, normals=normals, uvs=uvs if with_uv else None, material=mat), pose=pose)
        poses.append(pose)
    scene.add(rd.PointLight((0, 3, 0), (20, 20, 20)))
    scene.add(rd.DirectionalLight((-0.2, -0.3, -1.0), (0.5, 0.4, 0.3)))
    cam = rd.Camera(pose=np.eye(4), yfov=math.radians(60), znear=0.1, zfar=50)
    W, H = 160, 96
    frame = kernel_render(scene, cam, W, H, shading, texture_filter="bilinear")
    ref = reference_render(scene, cam, W, H, shading)
    stats = compare(frame, ref, f"three meshes {shading}")
    assert_matches(stats, f"three meshes {shading}")
    ids = ref["triangle_id"]
    assert all(np.any((ids >= 32 * k) & (ids < 32 * (k + 1))) for k in range(3))


# ----------------------------------------------------------------------------- (b) near plane

def ground_scene(y0, half, cells):
    """A ground plane y = y0 of side 2*half split into cells x cells quads (CCW seen from above)."""
    verts, faces = ground_grid(y0, half, cells)
    scene = rd.Scene(ambient=(1, 1, 1), background=(0.05, 0.1, 0.2))
    mat = rd.Material(ambient=(0.02, 0.02, 0.02), diffuse=(0.6, 0.5, 0.4), specular=(0.3, 0.3, 0.3), shininess=10)
    scene.add(rd.Mesh(verts, np.array(faces), normals=np.tile([0.0, 1.0, 0.0], (len(verts), 1)), material=mat))
    scene.add(rd.PointLight((1.0, 4.0, -6.0), (60, 60, 60)))
    scene.add(rd.DirectionalLight((0.3, -1.0, -0.2), (0.3, 0.3, 0.3)))
    return scene


NEAR_CASES = {
    # a 1000 x 1000 two-triangle quad below a camera at the origin looking slightly down: both
    # triangles reach far behind the camera
    "big quad": dict(y0=-1.0, half=500.0, cells=1, pitch=-10.0, znear=0.1, zfar=1000.0),
    # a finely split plane just below the eye, cut visibly by the near plane (bottom of the image)
    "near cut grid": dict(y0=-0.05, half=20.0, cells=40, pitch=-30.0, znear=0.1, zfar=100.0),
    # the same quad cut by the far plane as well (depth 60 is inside the view)
    "far cut": dict(y0=-1.0, half=500.0, cells=1, pitch=-10.0, znear=0.1, zfar=60.0),
}


def _boundary(mask):
    """Pixels of `mask` with a 4-neighbour outside it (inside the image)."""
    m = np.pad(mask, 1, mode="edge")
    inner = m[1:-1, 1:-1] & m[:-2, 1:-1] & m[2:, 1:-1] & m[1:-1, :-2] & m[1:-1, 2:]
    return mask & ~inner


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize("case", list(NEAR_CASES))
def test_near_plane_clipping_matches_reference(case, shading):
    p = NEAR_CASES[case]
    scene = ground_scene(p["y0"], p["half"], p["cells"])
    cam = rd.Camera(pose=camera_pose((0, 0, 0), p["pitch"]), yfov=math.radians(50), znear=p["znear"], zfar=p["zfar"])
    W, H = 256, 192
    frame = kernel_render(scene, cam, W, H, shading)
    ref = reference_render(scene, cam, W, H, shading)
    stats = compare(frame, ref, f"{case} {shading}")
    ref_cov = ref["triangle_id"] >= 0
    assert 0.1 < stats["covered"] < 0.95             # both the plane and its boundary are in view
    assert_matches(stats, f"{case} {shading}")
    ours = frame.triangle_id >= 0
    # coverage may differ only on the reference's coverage boundary (edge ties)
    bad_missing = ref_cov & ~ours & ~_boundary(ref_cov)
    bad_extra = ours & ~ref_cov & ~_boundary(~ref_cov)
    assert not bad_missing.any(), f"covered in the reference, background here: {np.argwhere(bad_missing)[:10].tolist()}"
    assert not bad_extra.any(), f"background in the reference, covered here: {np.argwhere(bad_extra)[:10].tolist()}"
    assert np.all(np.isfinite(frame.color)) and np.all(np.isfinite(frame.depth))
    # nothing nearer than znear (or farther than zfar) is drawn
    assert np.all(frame.depth[ours] >= np.float32(p["znear"]) * (1 - 1e-6))
    assert np.all(frame.depth[ours] <= np.float32(p["zfar"]) * (1 + 1e-6))


# ----------------------------------------------------------------------------- (c) depth precision

def screen_quad(ndc_lo, ndc_hi, depth, yfov, aspect, rgb):
    t = math.tan(yfov / 2)
    x0, x1 = ndc_lo * t * aspect * depth, ndc_hi * t * aspect * depth
    y0, y1 = ndc_lo * t * depth, ndc_hi * t * depth
    verts = [[x0, y0, -depth], [x1, y0, -depth], [x1, y1, -depth], [x0, y1, -depth]]
    mat = rd.Material(ambient=rgb, diffuse=(0, 0, 0), specular=(0, 0, 0), shininess=1)
    return rd.Mesh(verts, [[0, 1, 2], [0, 2, 3]], material=mat)


def test_float32_ndc_depth_cannot_separate_the_quads():
    """Why the next test needs more than a float32 NDC-z buffer: at distance 100 with znear 0.01 and
    zfar 1000, the two quads' NDC z differ by ~2e-8 exactly, below one float32 ulp (6e-8) of z ~ 1;
    evaluated in float32 the difference is 0-2 ulps of pure rounding noise."""
    n, f = np.float32(0.01), np.float32(1000.0)
    a = (f + n) / (n - f)
    b = np.float32(2) * f * n / (n - f)
    z_near_quad = (a * np.float32(-100.0) + b) / np.float32(100.0)
    z_far_quad = (a * np.float32(-100.01) + b) / np.float32(100.01)
    ulp = float(np.spacing(z_near_quad))
    exact = (2 * 1000 * 0.01 / (1000 - 0.01)) * (1 / 100 - 1 / 100.01)        # in float64
    print(f"\n[depth precision] NDC z separation {exact:.3e} = {exact / ulp:.2f} float32 ulp; "
          f"float32-evaluated difference {(float(z_far_quad) - float(z_near_quad)) / ulp:.0f} ulp")
    assert exact < ulp
    assert abs(float(z_far_quad) - float(z_near_quad)) <= 2 * ulp


@pytest.mark.parametrize("near_first", [True, False])
def test_depth_precision_close_parallel_quads(near_first):
    """Two screen-facing quads 1e-2 apart at distance 100 (znear 0.01, zfar 1000): every pixel of
    the near (red) quad shows it, in either draw order. The quads' edges lie on pixel boundaries,
    so coverage is unambiguous and the check is exact."""
    W = H = 64
    yfov = math.radians(45)
    near = screen_quad(-0.5, 0.5, 100.0, yfov, 1.0, (1, 0, 0))      # pixels 16..47
    far = screen_quad(-0.75, 0.75, 100.01, yfov, 1.0, (0, 1, 0))    # pixels 8..55
    scene = rd.Scene(ambient=(1, 1, 1))
    for m in ((near, far) if near_first else (far, near)):
        scene.add(m)
    near_ids = [0, 1] if near_first else [2, 3]
    cam = rd.Camera(pose=np.eye(4), yfov=yfov, znear=0.01, zfar=1000.0)
    frame = kernel_render(scene, cam, W, H, "flat")
    ref = reference_render(scene, cam, W, H, "flat")
    expect_near = np.zeros((H, W), bool)
    expect_near[16:48, 16:48] = True
    expect_far = np.zeros((H, W), bool)
    expect_far[8:56, 8:56] = True
    expect_far &= ~expect_near
    np.testing.assert_array_equal(np.isin(ref["triangle_id"], near_ids), expect_near)   # the reference agrees
    got_near = np.isin(frame.triangle_id, near_ids)
    wrong = expect_near & ~got_near
    assert not wrong.any(), f"{wrong.sum()} pixels of the near quad show the far one, e.g. {np.argwhere(wrong)[:5].tolist()}"
    np.testing.assert_array_equal(got_near, expect_near)
    np.testing.assert_array_equal(frame.color[expect_near], np.broadcast_to(np.float32([1, 0, 0]), (expect_near.sum(), 3)))
    np.testing.assert_array_equal(frame.color[expect_far], np.broadcast_to(np.float32([0, 1, 0]), (expect_far.sum(), 3)))
    assert np.all(frame.triangle_id[~(expect_near | expect_far)] == -1)
    np.testing.assert_allclose(frame.depth[expect_near], 100.0, rtol=1e-6)
    np.testing.assert_allclose(frame.depth[expect_far], 100.01, rtol=1e-6)


# ----------------------------------------------------------------------------- (d) degenerate input

def degenerate_scene(with_normals, textured, zero_normals=False):
    rng = np.random.default_rng(7)
    # a background quad, then degenerate triangles in front of it
    verts = [[-2, -2, -5], [2, -2, -5], [2, 2, -5], [-2, 2, -5]]
    faces = [[0, 1, 2], [0, 2, 3]]
    base = len(verts)
    verts += [[-1, -1, -3], [0, 0, -3], [1, 1, -3]]               # collinear: zero area
    faces += [[base, base + 1, base + 2]]
    faces += [[base, base, base], [base + 1, base + 1, base + 2]]  # repeated indices
    base = len(verts)
    verts += [[-1.5, -1, -3], [1.5, 1, -3], [-1.5, -1 + 1e-7, -3]]  # sliver 1e-7 wide, screen-long
    faces += [[base, base + 1, base + 2]]
    base = len(verts)
    verts += [[-1, 0.5, -4], [1, 0.5, -4], [1, 0.5 + 1e-7, -4], [-1, 0.5 + 1e-7, -4]]  # sliver quad
    faces += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    base = len(verts)
    # a sliver 1e-7 wide whose long edge runs between two pixel centres (W = 96, H = 64, yfov 60)
    t, d = math.tan(math.radians(30)), 2.5
    to_world = lambda px, py: [(2 * px / 96 - 1) * t * 1.5 * d, (1 - 2 * py / 64) * t * d, -d]
    verts += [to_world(10.5, 10.5), to_world(80.5, 13.5), to_world(45.5, 12.0 + 1e-7)]
    faces += [[base, base + 1, base + 2]]
    base = len(verts)
    # duplicate vertices: a small quad whose corners are each stored twice
    quad = [[0.2, -1.2, -4], [1.2, -1.2, -4], [1.2, -0.2, -4], [0.2, -0.2, -4]]
    verts += quad + quad
    faces += [[base, base + 5, base + 2], [base + 4, base + 2, base + 7], [base, base + 4, base + 1]]
    verts = np.array(verts, float)
    faces = np.array(faces)
    normals = None
    if with_normals:
        normals = rng.normal(size=verts.shape)
        if zero_normals:
            normals[::2] = 0.0                                      # zero-length normals
    uvs = rng.uniform(0, 1, size=(len(verts), 2)) if textured else None
    tex = rd.Texture(np.array([[[255, 0, 0], [0, 255, 0]], [[0, 0, 255], [255, 255, 255]]], np.uint8)) if textured else None
    mat = rd.Material(ambient=(0.1,) * 3, diffuse=(0.7,) * 3, specular=(0.5,) * 3, shininess=1000, diffuse_texture=tex)
    scene = rd.Scene(ambient=(1, 1, 1))
    scene.add(rd.Mesh(verts, faces, normals=normals, uvs=uvs, material=mat))
    scene.add(rd.PointLight((0, 0, 0), (5, 5, 5)))
    scene.add(rd.PointLight((0, 0, -3), (5, 5, 5)))      # exactly on the degenerate triangles' plane
    scene.add(rd.DirectionalLight((0, 0, -1), (1, 1, 1)))
    return scene


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize("with_normals", [True, False])
@pytest.mark.parametrize("textured", [False, True])
def test_degenerate_triangles_no_nan(shading, with_normals, textured):
    scene = degenerate_scene(with_normals, textured)
    cam = rd.Camera(pose=np.eye(4), yfov=math.radians(60), znear=0.1, zfar=100)
    W, H = 96, 64
    kw = {"texture_filter": "bilinear"} if textured else {}
    frame = kernel_render(scene, cam, W, H, shading, **kw)
    for name in ("color", "depth", "normal"):
        assert np.all(np.isfinite(getattr(frame, name))), f"{name} has NaN/Inf ({shading})"
    tid = frame.triangle_id
    assert tid.min() >= -1 and tid.max() < scene.triangle_count
    ref = reference_render(scene, cam, W, H, shading)
    stats = compare(frame, ref, f"degenerate {shading} normals={with_normals} textured={textured}")
    assert_matches(stats, "degenerate")


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_degenerate_with_zero_length_normals(shading):
    """As above with every other vertex normal zero: all buffers finite. (How the zero normals are
    replaced is checked by the next test; the match with the reference is printed here only, as
    "fall back to the face normal" may be read per triangle corner, as the reference does, or as
    the computed N_v of the vertex, which differ where a vertex has several faces.)"""
    scene = degenerate_scene(True, False, zero_normals=True)
    cam = rd.Camera(pose=np.eye(4), yfov=math.radians(60), znear=0.1, zfar=100)
    frame = kernel_render(scene, cam, 96, 64, shading)
    for name in ("color", "depth", "normal"):
        assert np.all(np.isfinite(getattr(frame, name))), f"{name} has NaN/Inf ({shading})"
    assert frame.triangle_id.min() >= -1 and frame.triangle_id.max() < scene.triangle_count
    compare(frame, reference_render(scene, cam, 96, 64, shading), f"zero normals {shading} (informative)")


@pytest.mark.parametrize("shading", ["gouraud", "phong"])
def test_zero_length_vertex_normal_falls_back_to_face_normal(shading):
    """A screen-facing triangle whose vertex 2 has a zero normal, the others tilted away from the
    light: near vertex 2 the shading normal is dominated by the face normal (0, 0, 1) standing in
    for it (the only face, so per-corner and per-vertex readings of the fallback agree), not by the
    renormalised blend of the other two vertices' normals; Gouraud lights vertex 2 with it."""
    verts = np.array([[-1.0, -1.0, -3.0], [1.0, -1.0, -3.0], [0.0, 1.0, -3.0]])
    normals = np.array([[-0.8, 0.0, -0.6], [0.8, 0.0, -0.6], [0.0, 0.0, 0.0]])   # facing away
    scene = rd.Scene(ambient=(0, 0, 0))
    scene.add(rd.Mesh(verts, [[0, 1, 2]], normals=normals,
                      material=rd.Material(ambient=(0, 0, 0), diffuse=(1, 1, 1), specular=(0, 0, 0))))
    scene.add(rd.DirectionalLight((0, 0, -1), (1, 1, 1)))          # l = (0, 0, 1)
    cam = rd.Camera(pose=np.eye(4), yfov=math.radians(60), znear=0.1, zfar=100)
    W = H = 64
    frame = kernel_render(scene, cam, W, H, shading)
    ref = reference_render(scene, cam, W, H, shading)
    b = ref["barycentric"]
    probe = (ref["triangle_id"] == 0) & (frame.triangle_id == 0) & (b[..., 2] > 0.6)
    assert probe.sum() > 20
    j, i = np.argwhere(probe)[0]
    print(f"\n[zero normal {shading}] pixel (i={i}, j={j}) barycentrics {np.round(b[j, i], 3).tolist()}: "
          f"reference colour {np.round(ref['color'][j, i], 4).tolist()} normal "
          f"{np.round(ref['normal'][j, i], 4).tolist()}; kernel colour {np.round(frame.color[j, i], 4).tolist()} "
          f"normal {np.round(frame.normal[j, i], 4).tolist()}")
    assert np.all(ref["color"][probe, 0] > 0.5)                  # the reference: lit by the face normal
    np.testing.assert_allclose(frame.color[probe], ref["color"][probe], atol=1e-3)
    if shading == "phong":
        np.testing.assert_allclose(frame.normal[probe], ref["normal"][probe], atol=1e-3)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_vertices_raise(bad):
    verts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    verts[1, 2] = bad
    with pytest.raises(ValueError):
        rd.Mesh(verts, [[0, 1, 2]])


def test_non_finite_normals_render_finite():
    verts = np.array([[-1, -1, -3], [1, -1, -3], [0, 1, -3]], float)
    normals = np.array([[np.nan, 0, 1], [0, np.inf, 1], [0, 0, 1]])
    scene = rd.Scene(ambient=(1, 1, 1))
    scene.add(rd.Mesh(verts, [[0, 1, 2]], normals=normals))
    scene.add(rd.PointLight((0, 0, 0), (1, 1, 1)))
    frame = kernel_render(scene, rd.Camera(), 32, 32, "phong")
    assert (frame.triangle_id >= 0).sum() > 50
    assert np.all(np.isfinite(frame.color)) and np.all(np.isfinite(frame.normal))


# ----------------------------------------------------------------------------- (e) watertightness

def grid_mesh(W, H, depth, yfov, quads, jitter, rng, pixel_aligned):
    """A planar quads x quads grid at eye depth `depth` facing the camera, overhanging the view.

    pixel_aligned: vertices sit exactly on pixel centres (cells of 5 x 5 pixels), so that
    horizontal, vertical and diagonal edges run through sample points (top-left rule territory).
    Otherwise the grid overhangs the view by one cell, interior vertices are jittered in the plane
    (by at most `jitter` < 0.25 of a cell, which keeps every quad convex) and each quad's diagonal
    is chosen at random."""
    n = quads
    ii, jj = np.meshgrid(np.arange(n + 1), np.arange(n + 1))
    if pixel_aligned:
        cx = cy = 5.0
        off_x = (n * cx - W) / 2
        off_y = (n * cy - H) / 2
        assert off_x > 0 and off_y > 0
        px = 0.5 + ii * cx - np.round(off_x)
        py = 0.5 + jj * cy - np.round(off_y)
    else:
        cx, cy = W / (n - 2), H / (n - 2)
        px = (ii - 1) * cx
        py = (jj - 1) * cy
        interior = (ii > 0) & (ii < n) & (jj > 0) & (jj < n)
        px = px + np.where(interior, rng.uniform(-jitter, jitter, px.shape) * cx, 0.0)
        py = py + np.where(interior, rng.uniform(-jitter, jitter, py.shape) * cy, 0.0)
    t = math.tan(yfov / 2)
    x = (2 * px / W - 1) * t * (W / H) * depth
    y = (1 - 2 * py / H) * t * depth
    verts = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, -depth)])
    faces = []
    flip = rng.integers(0, 2, size=(n, n)) if not pixel_aligned else np.zeros((n, n), int)
    for r in range(n):
        for c in range(n):
            a = r * (n + 1) + c
            b, d, e = a + 1, a + n + 1, a + n + 2
            if flip[r, c]:
                faces += [[a, d, b], [b, d, e]]
            else:
                faces += [[a, d, e], [a, e, b]]
    return verts, np.array(faces)


@pytest.mark.parametrize("pixel_aligned", [False, True])
def test_watertight_grid(pixel_aligned):
    W, H = 256, 256
    depth, yfov = 10.0, math.radians(45)
    rng = np.random.default_rng(1234)
    verts, faces = grid_mesh(W, H, depth, yfov, 64, 0.2, rng, pixel_aligned)
    assert len(faces) == 8192
    # a proper tessellation: every triangle has the same orientation (none folded over)
    tri = verts[faces]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    area = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    assert np.all(area > 0)
    cam = rd.Camera(pose=np.eye(4), yfov=yfov, znear=0.1, zfar=100)

    def ids(face_subset):
        scene = rd.Scene(ambient=(1, 1, 1))
        scene.add(rd.Mesh(verts, face_subset, material=rd.Material(ambient=(1, 1, 1))))
        return kernel_render(scene, cam, W, H, "flat").triangle_id

    full = ids(faces)
    holes = full < 0
    assert not holes.any(), f"{holes.sum()} holes, e.g. at (j, i) {np.argwhere(holes)[:5].tolist()}"
    subset = rng.random(len(faces)) < 0.5
    idx_a, idx_b = np.flatnonzero(subset), np.flatnonzero(~subset)
    ta, tb = ids(faces[idx_a]), ids(faces[idx_b])
    cov_a, cov_b = ta >= 0, tb >= 0
    both = cov_a & cov_b
    neither = ~cov_a & ~cov_b
    print(f"\n[watertight aligned={pixel_aligned}] pixels drawn twice: {both.sum()}, never: {neither.sum()}")
    assert not neither.any(), f"{neither.sum()} pixels covered by neither half: {np.argwhere(neither)[:5].tolist()}"
    assert not both.any(), f"{both.sum()} pixels covered by both halves: {np.argwhere(both)[:5].tolist()}"
    # and the full render picks, at each pixel, the one triangle that covers it
    owner = np.where(cov_a, idx_a[np.maximum(ta, 0)], idx_b[np.maximum(tb, 0)])
    np.testing.assert_array_equal(full, owner)
