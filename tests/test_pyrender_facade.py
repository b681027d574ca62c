"""renderer.pyrender's own behaviour beyond pyrender's unit tests: install() and its guard,
Viewer's error, pyrender's projections drawn exactly (MatrixCamera), the flags (DEPTH_ONLY,
SEG, FLAT, RGBA coverage, SKIP_CULL_FACES, undrawn flags warning once), points as squares of
point_size pixels, the light-unit conversion and the SpotLight switch."""
import math
import sys
import warnings

import numpy as np
import pytest

import renderer as rd
import renderer.pyrender as pr
from renderer.pyrender.camera import MatrixCamera
from renderer.pyrender.light import INTENSITY_SCALE, renderer_lights

install_module = sys.modules["renderer.pyrender.install"]  # the package's `install` is the function
W, H = 64, 48


def quad_scene(bg=(0.2, 0.4, 0.6, 1.0), size=0.5, double_sided=False, facing=1.0):
    """A textured, vertex-coloured square at z = 0 (facing +Z when facing > 0), a camera at
    z = 2 looking down -Z: the feature set of the offscreen test's colour frames."""
    h = size / 2
    positions = np.array([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]], float)
    faces = np.array([[0, 1, 2], [0, 2, 3]]) if facing > 0 else np.array([[0, 2, 1], [0, 3, 2]])
    texture = np.full((8, 8, 3), 255, np.uint8)
    material = pr.MetallicRoughnessMaterial(baseColorFactor=[0.5, 0.5, 0.5, 1.0], baseColorTexture=texture,
                                            metallicFactor=0.0, roughnessFactor=1.0, doubleSided=double_sided)
    primitive = pr.Primitive(positions, normals=np.tile([0, 0, facing], (4, 1)),
                             texcoord_0=positions[:, :2] + 0.5, color_0=np.ones((4, 3)),
                             indices=faces, material=material)
    scene = pr.Scene(bg_color=bg, ambient_light=[1.0, 1.0, 1.0])
    node = scene.add(pr.Mesh([primitive]))
    pose = np.eye(4)
    pose[2, 3] = 2.0
    scene.add(pr.PerspectiveCamera(yfov=math.radians(40)), pose=pose)
    return scene, node


# --- install ---------------------------------------------------------------------------

def test_install_registers_the_facade_and_its_submodules():
    install_module.uninstall()
    saved = sys.modules.pop("pyrender", None)
    try:
        module = pr.install()
        import pyrender
        from pyrender.constants import RenderFlags
        assert pyrender is pr is module
        assert RenderFlags is pr.RenderFlags
        assert pr.install() is pr  # a second call changes nothing
    finally:
        install_module.uninstall()
        if saved is not None:
            sys.modules["pyrender"] = saved


def test_install_leaves_a_real_pyrender_alone_unless_forced(tmp_path, monkeypatch):
    fake = tmp_path / "pyrender"
    fake.mkdir()
    (fake / "__init__.py").write_text("REAL = True\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    for name in [n for n in sys.modules if n == "pyrender" or n.startswith("pyrender.")]:
        monkeypatch.delitem(sys.modules, name)
    with pytest.raises(pr.RealPyrenderError, match="force=True"):
        pr.install()
    assert "pyrender" not in sys.modules
    try:
        assert pr.install(force=True) is pr
        assert sys.modules["pyrender"] is pr
    finally:
        install_module.uninstall()
    import pyrender
    assert getattr(pyrender, "REAL", False)  # the real one, untouched


def test_viewer_raises_one_clear_error():
    scene, _ = quad_scene()
    with pytest.raises(pr.ViewerUnavailableError, match="OffscreenRenderer"):
        pr.Viewer(scene, use_raymond_lighting=True)


# --- projections -----------------------------------------------------------------------

def test_intrinsics_matrix_and_principal_point():
    cam = pr.IntrinsicsCamera(fx=50.0, fy=60.0, cx=30.0, cy=20.0)
    p = cam.get_projection_matrix(W, H)
    assert p[0, 2] == pytest.approx(1 - 2 * 30.0 / W) and p[1, 2] == pytest.approx(2 * 20.0 / H - 1)
    # pyrender's (cx, cy) are OpenCV's plus half a pixel: the same view as from_intrinsics
    # with (cx - 0.5, cy - 0.5), while from_intrinsics itself stays OpenCV-exact.
    cv = rd.Camera.from_intrinsics(50.0, 60.0, 29.5, 19.5, W, H, znear=cam.znear, zfar=cam.zfar)
    assert np.allclose(cv.projection_matrix(W / H), p)
    assert not np.allclose(rd.Camera.from_intrinsics(50.0, 60.0, 30.0, 20.0, W, H).projection_matrix(W / H), p)


@pytest.mark.parametrize("camera", [pr.PerspectiveCamera(yfov=1.0, aspectRatio=2.0),
                                    pr.IntrinsicsCamera(50.0, 60.0, 30.0, 20.0, zfar=None),
                                    pr.OrthographicCamera(xmag=3.0, ymag=1.5)])
def test_matrix_camera_draws_the_given_matrix(camera):
    pose = rd.Camera.look_at((1.0, 2.0, 3.0), (0.0, 0.0, 0.0)).pose
    mc = MatrixCamera(camera.get_projection_matrix(W, H), pose, camera.znear, camera.zfar)
    p = camera.get_projection_matrix(W, H)
    assert np.array_equal(mc.projection_matrix(W / H), p)
    # view_rays: the direction through NDC (x, y) projects back to (x, y).
    a, b, c = mc.view_rays(W / H)
    for x, y in ((0.3, -0.7), (-0.9, 0.1)):
        direction = x * a + y * b + c
        eye = np.linalg.inv(pose) @ np.append(pose[:3, 3] + direction, 1.0)
        clip = p @ eye
        if mc.projection == "orthographic":
            assert np.allclose(direction / np.linalg.norm(direction), -pose[:3, 2])
        else:
            assert np.allclose(clip[:2] / clip[3], (x, y))


def test_orthographic_uses_pyrenders_viewport_xmag():
    p = pr.OrthographicCamera(xmag=3.0, ymag=1.5).get_projection_matrix(W, H)
    assert p[0, 0] == pytest.approx(1.0 / (1.5 * W / H))


# --- flags -----------------------------------------------------------------------------

def test_flags_color_depth_seg_flat_rgba():
    scene, node = quad_scene()
    r = pr.OffscreenRenderer(W, H)
    color, depth = r.render(scene)
    assert color.shape == (H, W, 3) and color.dtype == np.uint8 and depth.dtype == np.float32
    assert np.allclose(depth[H // 2, W // 2], 2.0, rtol=1e-5) and depth[0, 0] == 0
    # bg_color is written as it is where nothing is drawn.
    assert tuple(color[0, 0]) == (51, 102, 153)
    depth_only = r.render(scene, pr.RenderFlags.DEPTH_ONLY)
    assert isinstance(depth_only, np.ndarray) and depth_only[H // 2, W // 2] == pytest.approx(2.0, rel=1e-5)
    # The same square: under MSAA a pixel any sample of which is covered has a depth, so the
    # default render's depth reaches one ring of edge pixels further than DEPTH_ONLY's.
    assert np.all(depth[depth_only > 0] > 0) and np.count_nonzero(depth_only) == 16 * 16
    seg, seg_depth = r.render(scene, pr.RenderFlags.SEG, {node: 77})
    assert tuple(seg[H // 2, W // 2]) == (77, 77, 77) and tuple(seg[0, 0]) == (0, 0, 0)
    seg, _ = r.render(scene, pr.RenderFlags.SEG, {})
    assert not seg.any()  # nodes outside seg_node_map are not drawn
    # FLAT: base colour x texture x vertex colour, unlit and written without the gamma curve.
    flat, _ = r.render(scene, pr.RenderFlags.FLAT)
    assert tuple(flat[H // 2, W // 2]) == (128, 128, 128)
    # Lit: ambient 1 x kd 0.5 (+ no lights), encoded with pyrender's c^(1/2.2).
    assert color[H // 2, W // 2, 0] == round(255 * 0.5 ** (1 / 2.2))
    rgba, _ = r.render(scene, pr.RenderFlags.RGBA)
    alpha = rgba[..., 3]
    assert rgba.shape == (H, W, 4) and alpha[H // 2, W // 2] == 255 and alpha[0, 0] == 255
    scene.bg_color = [0.2, 0.4, 0.6, 0.0]
    alpha = r.render(scene, pr.RenderFlags.RGBA)[0][..., 3]
    assert alpha[0, 0] == 0 and alpha[H // 2, W // 2] == 255
    edge = alpha[(alpha > 0) & (alpha < 255)]
    assert edge.size > 0  # antialiased coverage on the square's edges
    r.delete()
    with pytest.raises(RuntimeError, match="deleted"):
        r.render(scene)


def test_back_faces_culled_unless_skipped_or_double_sided():
    r = pr.OffscreenRenderer(W, H)
    scene, _ = quad_scene(facing=-1.0)
    assert not r.render(scene)[1].any()
    assert r.render(scene, pr.RenderFlags.SKIP_CULL_FACES)[1].any()
    # SEG and DEPTH_ONLY always cull, as pyrender does.
    assert not r.render(scene, pr.RenderFlags.SEG | pr.RenderFlags.SKIP_CULL_FACES,
                        {n: 1 for n in scene.mesh_nodes})[1].any()
    scene, _ = quad_scene(facing=-1.0, double_sided=True)
    assert r.render(scene)[1].any()


def test_undrawn_flags_warn_once():
    from renderer.pyrender import utils
    utils._warned.discard(f"flag-{pr.RenderFlags.SHADOWS_DIRECTIONAL}")
    scene, _ = quad_scene()
    r = pr.OffscreenRenderer(W, H)
    with pytest.warns(pr.PyrenderFacadeWarning, match="SHADOWS_DIRECTIONAL"):
        r.render(scene, pr.RenderFlags.SHADOWS_DIRECTIONAL | pr.RenderFlags.DEPTH_ONLY)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r.render(scene, pr.RenderFlags.SHADOWS_DIRECTIONAL | pr.RenderFlags.DEPTH_ONLY)


@pytest.mark.parametrize("point_size", [1, 4])
def test_points_are_squares_of_point_size_pixels(point_size):
    scene, _ = quad_scene()
    for n in list(scene.mesh_nodes):
        scene.remove_node(n)
    # Points at pixel centres' directions, one metre and two metres away.
    cam = scene.main_camera_node.camera
    p = cam.get_projection_matrix(W, H)
    points = []
    for (i, j), d in (((20, 20), 1.0), ((40, 30), 2.0)):
        x_ndc, y_ndc = 2 * (i + 0.5) / W - 1, 1 - 2 * (j + 0.5) / H
        points.append([x_ndc * d / p[0, 0], y_ndc * d / p[1, 1], 2.0 - d])
    node = scene.add(pr.Mesh.from_points(np.array(points)))
    r = pr.OffscreenRenderer(W, H, point_size=point_size)
    seg, depth = r.render(scene, pr.RenderFlags.SEG, {node: 1})
    assert np.count_nonzero(seg[..., 0]) == 2 * point_size ** 2
    assert depth[20, 20] == pytest.approx(1.0, rel=1e-5) and depth[30, 40] == pytest.approx(2.0, rel=1e-5)


# --- lights ----------------------------------------------------------------------------

def test_light_units_and_spot_switch(monkeypatch):
    pose = np.eye(4)
    pose[:3, 3] = (1.0, 2.0, 3.0)
    (d,) = renderer_lights(pr.DirectionalLight(color=[1.0, 0.5, 0.0], intensity=3.0), pose)
    assert np.allclose(d.intensity, np.array([1.0, 0.5, 0.0]) * 3.0 * INTENSITY_SCALE)
    assert np.allclose(d.direction, (0, 0, -1))
    (p,) = renderer_lights(pr.PointLight(intensity=2.0), pose)
    assert np.allclose(p.position, (1, 2, 3)) and np.allclose(p.intensity, 2.0 / math.pi)
    spot = pr.SpotLight(intensity=2.0, innerConeAngle=0.3, outerConeAngle=0.3)
    made = {}

    class FakeSpot:
        def __init__(self, **kwargs):
            made.update(kwargs)
    monkeypatch.setattr(rd, "SpotLight", FakeSpot, raising=False)
    (s,) = renderer_lights(spot, pose)
    assert isinstance(s, FakeSpot) and made["outer_cone"] == 0.3 and made["inner_cone"] < 0.3
    monkeypatch.delattr(rd, "SpotLight")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        (s,) = renderer_lights(spot, pose)
    assert isinstance(s, rd.PointLight)
