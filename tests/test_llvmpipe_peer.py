"""The llvmpipe peer (bench/llvmpipe.py) shades like this renderer, so that benchmark speed ratios
compare like with like. Skipped when moderngl or an EGL llvmpipe context is unavailable, except
under CI (the environment variable CI set), where .ci/run installs what it needs and a missing
context is a failure.

Agreement is measured on the pixels both renderers cover, minus a one-pixel border along the
silhouette (where coverage and edge attribute values legitimately differ).
"""
import math
import os
import pathlib
import sys

import numpy as np
import pytest
import trimesh
from scipy.ndimage import binary_erosion

import renderer as rd

BENCH = pathlib.Path(__file__).resolve().parent.parent / "bench"
if str(BENCH) not in sys.path:
    sys.path.insert(0, str(BENCH))

import llvmpipe  # noqa: E402
import texture_cases  # noqa: E402
from scenes import checker_sphere_scene, spot_scene  # noqa: E402

OK, REASON = llvmpipe.available()


@pytest.fixture(scope="module", autouse=True)
def llvmpipe_context():
    # Module scope and autouse: decided before the module's GL context fixture is made.
    if not OK:
        if os.environ.get("CI"):
            pytest.fail(f"CI must run the llvmpipe peer, but: {REASON}", pytrace=False)
        pytest.skip(REASON)

SIZE = 128


@pytest.fixture(scope="module")
def peer():
    # One context for the module: llvmpipe fixes its thread count at the first context anyway.
    gl = llvmpipe.GLPeer(SIZE, SIZE, threads=2)
    yield gl
    gl.release()


def sphere_scene():
    """An icosphere without normals (both sides compute N_v), a point and a directional light."""
    ico = trimesh.creation.icosphere(subdivisions=4)
    scene = rd.Scene(ambient=(0.2, 0.2, 0.2), background=(0.1, 0.2, 0.3))
    scene.add(rd.Mesh(ico.vertices, ico.faces,
                      material=rd.Material(ambient=(0.1, 0.1, 0.1), diffuse=(0.8, 0.3, 0.2),
                                           specular=(0.5, 0.5, 0.5), shininess=64)))
    scene.add(rd.PointLight((3, 3, 4), (30, 30, 30)))
    scene.add(rd.DirectionalLight((1, -0.5, -1), (0.4, 0.5, 0.6)))
    camera = rd.Camera.look_at((0, 0, 3), (0, 0, 0), (0, 1, 0), yfov=math.radians(45),
                               znear=0.1, zfar=50)
    return scene, camera


def compare(peer, scene, camera, **render_kwargs):
    """(GL RGBA (H, W, 4), our Frame, interior mask (H, W) bool, interior differences (k, 3))."""
    gl = peer.render_rgba()
    frame = rd.render(scene, camera, SIZE, SIZE, shading="phong", **render_kwargs)
    ours_cov = frame.triangle_id >= 0
    gl_cov = gl[:, :, 3] > 0
    # Coverage rules agree (8 sub-pixel bits in both): at most a few silhouette pixels differ.
    assert np.count_nonzero(ours_cov != gl_cov) <= 0.01 * np.count_nonzero(ours_cov)
    background = ~ours_cov & ~gl_cov
    np.testing.assert_array_equal(gl[background, :3], frame.color[background])
    inner = binary_erosion(ours_cov & gl_cov, structure=np.ones((3, 3), bool))
    assert np.count_nonzero(inner) > 0.8 * np.count_nonzero(ours_cov)
    return gl, frame, inner, gl[inner, :3] - frame.color[inner]


def rmse(d):
    return float(np.sqrt(np.mean(np.square(d, dtype=np.float64))))


def test_phong_matches_our_shading(peer):
    # Measured (Mesa 22.3.6): RMSE 1.2e-5 = 2.4e-5 of the RMS value (0.49), max 1.0e-4 at values
    # up to 1.65. That is float32 GLSL against our float64 light sums, plus llvmpipe's exp2/log2
    # pow (its error is multiplied by p = 64). Mutations of the GLSL are caught by 7x or more:
    # r² scaled by 1.001 gives 7.5e-4, p by 1.01 1.1e-3, the eye moved 1% 1.2e-3, no clamp of
    # n.l 5.6e-2, an unnormalised h 0.17.
    scene, camera = sphere_scene()
    peer.set_scene(scene, camera)
    _, frame, inner, d = compare(peer, scene, camera)
    scale = rmse(frame.color[inner])
    assert rmse(d) < 1e-4 * scale
    assert np.abs(d).max() < 1e-3 * frame.color[inner].max()


def _float_texture_copy(scene):
    """The scene with its textures rebuilt from their linear texels (no file path), so that the
    peer must upload them as RGBA32F instead of 8-bit sRGB."""
    for i, (mesh, pose) in enumerate(scene.meshes):
        mat = mesh.material
        tex = rd.Texture(np.array(mat.diffuse_texture.texels[::-1]), colorspace="linear",
                         wrap=mat.diffuse_texture.wrap)
        np.testing.assert_array_equal(tex.texels, mat.diffuse_texture.texels)
        material = rd.Material(mat.ambient, mat.diffuse, mat.specular, mat.shininess, tex)
        scene.meshes[i] = (rd.Mesh(mesh.vertices, mesh.faces, mesh.normals, mesh.uvs, material), pose)
    return scene


# Measured at 128x128 (Mesa 22.3.6), RMSE over the interior:
#  - "srgb8" (the PNG as GL_SRGB8_ALPHA8, what a GL application uploads): 2.8e-4, biased by
#    -1.2e-4. llvmpipe decodes sRGB with an approximation, not a table: up to 1.2e-3 off the
#    exact value (at code 218) and 2.5% relative at code 1.
#  - "rgba32f" (our float texels): 1.4e-4 (6e-5 at 256x256), unbiased (mean -6e-6): bilinear
#    weights from float32 UVs; single pixels reach 4e-3 in both uploads where the texture has
#    sharp edges (the eyes and patches), so that is geometry, not texel values.
@pytest.mark.parametrize("upload, bound", [("srgb8", 1e-3), ("rgba32f", 3e-4)])
def test_bilinear_textured_spot(peer, upload, bound):
    scene, camera = spot_scene(True)
    if upload == "rgba32f":
        scene = _float_texture_copy(scene)
    peer.set_scene(scene, camera, texture_filter="bilinear")
    assert [kind for _, kind in peer.texture_upload] == [upload]
    _, _, _, d = compare(peer, scene, camera, texture_filter="bilinear")
    assert rmse(d) < bound
    assert abs(float(d.mean())) < bound / 2


# RMSE over the interior, measured (Mesa 22.3.6, 128x128): srgb8 2.5e-4 (llvmpipe's sRGB decode
# is an approximation, see above), unorm8 3.9e-4 (llvmpipe filters 8-bit unorm texels with 8-bit
# weights: single pixels 1/256 off), unorm16 and float32 4.1e-5; RGBA as RGB.
TEXTURE_FORMAT_BOUND = {"srgb8": 1e-3, "unorm8": 1e-3, "unorm16": 2e-4, "float32": 2e-4}


@pytest.mark.parametrize("storage", ["srgb8", "unorm8", "unorm16", "float32"])
@pytest.mark.parametrize("alpha", [False, True])
def test_stored_texture_formats_upload_as_we_decode_them(peer, storage, alpha):
    # bench/texture_cases.py: the same stored values as each renderer's own storage (GL's
    # internal format, our float32 texels): a magnified colour checker on a sphere, bilinear.
    tex, source, kind = texture_cases.checker_texture(storage, alpha, 64, 64, cell=8)
    scene, camera = checker_sphere_scene(4, tex, repeats=(1, 1))
    peer.set_scene(scene, camera, texture_filter="bilinear", sources=[(tex, source, kind)])
    assert [k for _, k in peer.texture_upload] == [kind]
    _, _, _, d = compare(peer, scene, camera, texture_filter="bilinear")
    assert rmse(d) < TEXTURE_FORMAT_BOUND[storage]
    assert abs(float(d.mean())) < TEXTURE_FORMAT_BOUND[storage] / 2


def test_a_second_peer_leaves_the_first_drawing_its_own_frame(peer):
    scene, camera = sphere_scene()
    peer.set_scene(scene, camera)
    alone = peer.render().copy()
    other = llvmpipe.GLPeer(SIZE // 2, SIZE // 2, threads=2)  # made last: current, until...
    try:
        other.set_scene(scene, camera)
        assert other.render().shape == (SIZE // 2, SIZE // 2, 3)
        peer.set_scene(scene, camera)
        np.testing.assert_array_equal(peer.render(), alone)
    finally:
        other.release()
    np.testing.assert_array_equal(peer.render(), alone)


def test_render_is_top_down_and_timed(peer):
    # A sphere lit from above is brighter in the top half of the image: row 0 is the top.
    scene = rd.Scene(background=(0, 0, 0))
    ico = trimesh.creation.icosphere(subdivisions=3)
    scene.add(rd.Mesh(ico.vertices, ico.faces, material=rd.Material(ambient=0, diffuse=1, specular=0)))
    scene.add(rd.DirectionalLight((0, -1, 0), (1, 1, 1)))
    camera = rd.Camera.look_at((0, 0, 3), (0, 0, 0), (0, 1, 0))
    peer.set_scene(scene, camera)
    image = peer.render()
    assert image.shape == (SIZE, SIZE, 3) and image.dtype == np.float32
    assert image[: SIZE // 2].sum() > 10 * image[SIZE // 2:].sum()
    ms = peer.time_frames(3)
    assert ms.shape == (3,) and np.all(ms > 0)
