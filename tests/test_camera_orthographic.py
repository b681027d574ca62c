"""Camera.orthographic (glTF's: xmag, ymag half extents, parallel rays along the camera's -Z)
against analytic results and the float64 ray caster (tests/reference_renderer.py, which casts
parallel rays for it): the depth AOV is the plane's analytic eye depth, Blinn-Phong shading uses
the constant view vector (the camera's +Z axis), the depth test orders intersecting planes, and
texture LOD follows the affine screen-to-texture map (a tilted plane seen orthographically has
the same footprint at every pixel). docs/conventions.md#orthographic-cameras.
"""
import numpy as np
import pytest

import renderer as rd
from reference_renderer import light_sums as reference_light_sums
from reference_renderer import reference_render

W, H = 72, 48
XMAG, YMAG = 1.2, 0.8  # square pixels of 1/30 in the camera's frame


def camera_pose():
    """A rotated, translated camera, so that the camera frame is not the world's."""
    return rd.Camera.look_at(eye=(2.0, 1.5, 6.0), target=(0.3, -0.2, 0.0), up=(0.1, 1.0, 0.0)).pose


def plane_in_camera_frame(pose, depth, slope_x, slope_y, mag=(XMAG, YMAG)):
    """The quad over the whole view (its corners project exactly onto the image's corners, on the
    sub-pixel grid) with eye depth d = depth + slope_x x + slope_y y, in world space."""
    xm, ym = mag
    local = np.array([(x, y, -(depth + slope_x * x + slope_y * y))
                      for x, y in ((-xm, -ym), (xm, -ym), (xm, ym), (-xm, ym))])
    return local @ pose[:3, :3].T + pose[:3, 3]


def pixel_eye_xy(width=W, height=H, mag=(XMAG, YMAG)):
    """The eye-space (x, y) of every pixel's centre (H, W) arrays."""
    x = (2.0 * (np.arange(width) + 0.5) / width - 1.0) * mag[0]
    y = (1.0 - 2.0 * (np.arange(height) + 0.5) / height) * mag[1]
    return np.meshgrid(x, y)


QUAD = [(0, 1, 2), (0, 2, 3)]


def test_projection_matrix_is_gltf_orthographic():
    cam = rd.Camera.orthographic(2.0, 0.5, znear=0.1, zfar=10.0)
    n, f = 0.1, 10.0
    expected = [[0.5, 0, 0, 0], [0, 2.0, 0, 0], [0, 0, 2 / (n - f), (f + n) / (n - f)], [0, 0, 0, 1]]
    np.testing.assert_allclose(cam.projection_matrix(1.7), expected, rtol=1e-15)
    for bad in (dict(xmag=0, ymag=1), dict(xmag=1, ymag=-1)):
        with pytest.raises(ValueError, match="mag"):
            rd.Camera.orthographic(**bad)
    with pytest.raises(ValueError, match="zfar"):
        rd.Camera.orthographic(1, 1, znear=2.0, zfar=1.0)


def test_depth_is_the_analytic_plane_depth():
    pose = camera_pose()
    cam = rd.Camera.orthographic(XMAG, YMAG, pose, znear=0.5, zfar=20.0)
    scene = rd.Scene()
    depth0, sx, sy = 5.0, 0.9, -1.7  # steep: depth from 2.3 to 7.7 over the view
    scene.add(rd.Mesh(plane_in_camera_frame(pose, depth0, sx, sy), QUAD))
    frame = rd.render(scene, cam, W, H, aovs=("depth", "normal", "triangle_id"))
    X, Y = pixel_eye_xy()
    truth = depth0 + sx * X + sy * Y
    assert np.all(frame.triangle_id >= 0)
    np.testing.assert_allclose(frame.depth, truth, rtol=3e-7)
    # The far plane cuts the plane where the depth passes zfar, at the depth itself.
    cam_far = rd.Camera.orthographic(XMAG, YMAG, pose, znear=0.5, zfar=6.0)
    cut = rd.render(scene, cam_far, W, H, aovs=("depth", "normal", "triangle_id")).depth
    inside = truth < 6.0 - 0.02
    outside = truth > 6.0 + 0.02
    assert inside.sum() > 500 and outside.sum() > 500
    assert np.all(cut[inside] > 0) and np.all(cut[outside] == 0)


def test_intersecting_planes_are_ordered_by_depth():
    """Two planes crossing in the view: each pixel shows the nearer one (the per-sample 1/d of
    the raster, hierarchical z included), as the ray caster says, and the MSAA variant too."""
    pose = camera_pose()
    cam = rd.Camera.orthographic(XMAG, YMAG, pose, znear=0.5, zfar=20.0)
    scene = rd.Scene()
    scene.add(rd.Mesh(plane_in_camera_frame(pose, 5.0, 1.5, 0.4), QUAD))
    scene.add(rd.Mesh(plane_in_camera_frame(pose, 5.2, -1.3, 0.1), QUAD))
    X, Y = pixel_eye_xy()
    d1 = 5.0 + 1.5 * X + 0.4 * Y
    d2 = 5.2 - 1.3 * X + 0.1 * Y
    clear = np.abs(d1 - d2) > 1e-3
    ref = reference_render(scene, cam, W, H)
    for kw in ({}, {"hierarchical_z": False}, {"visibility": "zbuffer", "tile_size": 16}):
        ids = rd.render(scene, cam, W, H, aovs=("depth", "normal", "triangle_id"), **kw).triangle_id
        np.testing.assert_array_equal(ids[clear] >= 2, d2[clear] < d1[clear])
        np.testing.assert_array_equal(ids[clear], ref["triangle_id"][clear])
    assert (d2 < d1).sum() > 300 and (d1 < d2).sum() > 300


@pytest.mark.parametrize("shading", ["phong", "gouraud", "flat"])
def test_lit_plane_matches_the_ray_caster(shading, record_property):
    pose = camera_pose()
    cam = rd.Camera.orthographic(XMAG, YMAG, pose, znear=0.5, zfar=20.0)
    scene = rd.Scene(ambient=(0.2, 0.1, 0.05))
    vertices = plane_in_camera_frame(pose, 4.0, 0.6, -0.8)
    normals = np.tile(np.cross(vertices[1] - vertices[0], vertices[2] - vertices[0]), (4, 1))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    material = rd.Material(ambient=(0.3, 0.3, 0.3), diffuse=(0.6, 0.5, 0.4), specular=(0.8, 0.8, 0.8),
                           shininess=20.0)
    scene.add(rd.Mesh(vertices, QUAD, normals=normals, material=material))
    # A point light in front of the plane, off the view axis, and a directional one.
    centre = vertices.mean(axis=0)
    light_pos = centre + 1.5 * pose[:3, 2] + 0.8 * pose[:3, 0]
    scene.add(rd.PointLight(light_pos, (3.0, 3.0, 3.0)))
    scene.add(rd.DirectionalLight(-pose[:3, 2] - 0.5 * pose[:3, 1], (0.4, 0.4, 0.4)))
    frame = rd.render(scene, cam, W, H, shading=shading, aovs=("depth", "normal", "triangle_id"))
    ref = reference_render(scene, cam, W, H, shading=shading, snap_bits=8)
    assert np.all(frame.depth > 0)
    err = np.abs(frame.color - ref["color"]).max()
    record_property("max_color_error", float(err))
    assert err < 2e-5
    np.testing.assert_allclose(frame.depth, ref["depth"], rtol=3e-7)
    # The test can fail: seen from the camera's position (a perspective camera's view vector),
    # the plane's highlight differs far beyond the tolerance.
    points = vertices[[0, 1, 2, 3]] * 0.25 + centre * 0.75
    n = normals[:4]
    shin = np.full(4, 20.0)
    ortho = reference_light_sums(points, n, cam.position, scene.lights, shin, view=pose[:3, 2])[1]
    persp = reference_light_sums(points, n, cam.position, scene.lights, shin)[1]
    assert np.abs(ortho - persp).max() > 1e3 * 2e-5


def srgb_decode(c):
    """IEC 61966-2-1: linear = c / 12.92 up to c = 0.04045, else ((c + 0.055) / 1.055) ** 2.4."""
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


@pytest.mark.parametrize("f", [2, 4])
def test_trilinear_lod_on_a_tilted_plane_is_the_box_mean(f):
    """A plane tilted 60 degrees away seen orthographically: its screen-to-texture map is affine,
    so with the quad over the view and UVs over the texture every pixel covers f x f texels of an
    f N x f N texture, lambda = log2 f exactly, and trilinear reads the box means of level log2 f
    (as tests/test_render_trilinear.py, there for a quad facing a perspective camera). Derivatives
    that divided by a varying w, or a level chosen from the plane's tilt, would miss it."""
    N = 32
    pose = camera_pose()
    cam = rd.Camera.orthographic(1.0, 1.0, pose, znear=0.5, zfar=20.0)
    codes = np.random.default_rng(f).integers(0, 256, size=(N * f, N * f, 3), dtype=np.uint8)
    material = rd.Material(ambient=(0, 0, 0), diffuse=(1, 1, 1), specular=(0, 0, 0), shininess=1.0,
                           diffuse_texture=rd.Texture(codes, wrap="clamp"))
    scene = rd.Scene()
    vertices = plane_in_camera_frame(pose, 5.0, 0.0, np.tan(np.radians(60.0)), mag=(1.0, 1.0))
    normal = np.cross(vertices[1] - vertices[0], vertices[2] - vertices[0])
    normal /= np.linalg.norm(normal)
    uvs = [(0, 0), (1, 0), (1, 1), (0, 1)]
    scene.add(rd.Mesh(vertices, QUAD, normals=[normal] * 4, uvs=uvs, material=material))
    scene.add(rd.DirectionalLight(-normal, (1, 1, 1)))  # n . l = 1: the colour is the texture's
    frame = rd.render(scene, cam, N, N, texture_filter="trilinear", aovs=())
    linear = srgb_decode(codes / 255.0)[::-1]  # texture rows bottom-up
    truth = linear.reshape(N, f, N, f, 3).mean(axis=(1, 3))[::-1]
    np.testing.assert_allclose(frame.color, truth, rtol=0, atol=3e-7)
    # The same plane through a perspective camera is minified unevenly: far from the box means.
    persp = rd.Camera(pose=pose, yfov=2 * np.arctan(1.0 / 5.0), znear=0.5, zfar=20.0)
    other = rd.render(scene, persp, N, N, texture_filter="trilinear", aovs=()).color
    assert np.abs(other - truth).max() > 1e-2


def test_environment_background_is_the_view_direction_everywhere():
    """Every ray of an orthographic camera is parallel: the environment seen behind nothing is
    one colour, that of the camera's forward direction, as a perspective camera sees at its
    centre (the direction is the same; only the filter footprint differs)."""
    rng = np.random.default_rng(0)
    image = rng.uniform(0, 1, size=(64, 128, 3)).astype(np.float32)
    scene = rd.Scene()
    scene.environment = rd.Environment(image, format="latlong", colorspace="linear")
    pose = camera_pose()
    color = rd.render(scene, rd.Camera.orthographic(1.0, 1.0, pose), 16, 16, aovs=()).color
    assert np.all(color == color[0, 0])
    narrow = rd.Camera(pose=pose, yfov=1e-4)
    centre = rd.render(scene, narrow, 2, 2, aovs=()).color.mean(axis=(0, 1))
    np.testing.assert_allclose(color[0, 0], centre, rtol=1e-3)
