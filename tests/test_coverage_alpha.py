"""The "alpha" AOV (coverage) against exact counts of the samples inside the polygon, and
Frame.rgba's un-compositing against the surface's own colour.

The polygon's corners lie on the 1/256-pixel grid the renderer snaps to (an orthographic camera
maps world units to pixels one to one), so its edges are exactly where the test puts them. The
samples' positions are written here from the Direct3D / Vulkan tables, not imported, and every
edge function is evaluated in integers (1/256 pixel units): no sample lies on an edge (checked),
so the expected coverage of every pixel is an exact count.
"""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import renderer as rd

N = 24  # image side in pixels
UNIT = 256  # 1/256 pixel: the renderer's sub-pixel grid
# The quad's corners in pixels (x right, y down from the top-left corner), on the 1/256 grid, and
# its two triangles: the shared diagonal is inside the coverage, never counted twice.
QUAD_PX = np.array([[3 + 77 / UNIT, 2 + 51 / UNIT], [20 + 29 / UNIT, 4 + 203 / UNIT],
                    [18 + 111 / UNIT, 21 + 13 / UNIT], [5 + 245 / UNIT, 17 + 99 / UNIT]])
QUAD_FACES = np.array([[0, 3, 2], [0, 2, 1]])  # counter-clockwise as seen (y up in the world)
# Standard 4x MSAA positions, in 1/16 pixel from the centre, x right and y down.
MSAA4 = ((-2, -6), (6, -2), (-6, 2), (2, 6))
KA = np.array([0.3, 0.5, 0.7])  # the surface's colour: ambient only, Ia = 1, no lights
BACKGROUND = (0.9, 0.1, 0.4)


def _scene():
    world = np.column_stack([QUAD_PX[:, 0] - N / 2, N / 2 - QUAD_PX[:, 1], np.zeros(4)])
    material = rd.Material(ambient=KA, diffuse=(0, 0, 0), specular=(0, 0, 0))
    scene = rd.Scene(ambient=(1.0, 1.0, 1.0), background=BACKGROUND)
    scene.add(rd.Mesh(world, QUAD_FACES, material=material))
    return scene


def _camera():
    pose = np.eye(4)
    pose[2, 3] = 5.0
    return rd.Camera.orthographic(N / 2, N / 2, pose=pose, znear=0.1, zfar=10.0)


def _inside(x, y):
    """Whether the sample points (x, y) (integer arrays, 1/256 pixel units, y down) lie inside
    the quad: inside one of its triangles, by exact integer edge functions; asserts that no
    sample lies on an edge."""
    corners = np.round(QUAD_PX * UNIT).astype(np.int64)
    assert np.allclose(corners / UNIT, QUAD_PX)  # the corners are on the grid
    inside = np.zeros(x.shape, bool)
    for face in QUAD_FACES:
        signs = []
        for a, b in ((0, 1), (1, 2), (2, 0)):
            (ax, ay), (bx, by) = corners[face[a]], corners[face[b]]
            e = (bx - ax) * (y - ay) - (by - ay) * (x - ax)
            assert not (e == 0).any(), "a sample lies on an edge: move the quad"
            signs.append(e > 0)
        inside |= (signs[0] == signs[1]) & (signs[1] == signs[2])
    return inside


def _pixel_samples(offsets_units):
    """(N, N, S) x and y of each pixel's samples, 1/256 pixel units, from offsets from the
    pixel centre in those units."""
    j, i = np.mgrid[0:N, 0:N]
    ox = np.array([o[0] for o in offsets_units])
    oy = np.array([o[1] for o in offsets_units])
    x = (i[..., None] * UNIT + UNIT // 2) + ox
    y = (j[..., None] * UNIT + UNIT // 2) + oy
    return x, y


def _expected_msaa4():
    x, y = _pixel_samples([(16 * dx, 16 * dy) for dx, dy in MSAA4])
    return _inside(x, y).mean(axis=2)


def _supersamples(k):
    """(kN, kN) bool: whether the centre of each sub-pixel of a k x k supersampled frame is inside."""
    step = UNIT // k
    j, i = np.mgrid[0:N * k, 0:N * k]
    return _inside(i * step + step // 2, j * step + step // 2)


def _tent_resolve(hi, k):
    """The tent resolve written out: weight max(0, 1 - |t|) of a sample t output pixels from the
    pixel's centre along each axis, renormalised over the samples that exist."""
    t = (np.arange(N * k) + 0.5) / k
    centres = np.arange(N) + 0.5
    w = np.maximum(0.0, 1.0 - np.abs(t[None, :] - centres[:, None]))  # (N, kN)
    num = w @ hi.astype(np.float64) @ w.T
    return num / (w.sum(axis=1)[:, None] * w.sum(axis=1)[None, :])


def test_coverage_without_antialiasing_is_the_centre_sample():
    frame = rd.render(_scene(), _camera(), N, N, aovs=("alpha",))
    assert frame.alpha.dtype == np.float32 and frame.alpha.shape == (N, N)
    expected = _inside(*_pixel_samples([(0, 0)]))[..., 0]
    np.testing.assert_array_equal(frame.alpha, expected.astype(np.float32))


def test_msaa_coverage_counts_the_samples_inside():
    frame = rd.render(_scene(), _camera(), N, N, msaa=4, aovs=("alpha",))
    expected = _expected_msaa4()
    assert 0 < (expected % 1 > 0).sum()  # partly covered pixels exist
    np.testing.assert_array_equal(frame.alpha, expected.astype(np.float32))


@pytest.mark.parametrize("k", [2, 4])
def test_ssaa_box_coverage_is_the_mean_of_the_subpixels(k):
    frame = rd.render(_scene(), _camera(), N, N, ssaa=k, aovs=("alpha",))
    expected = _supersamples(k).reshape(N, k, N, k).mean(axis=(1, 3))
    np.testing.assert_allclose(frame.alpha, expected, rtol=0, atol=1e-7)


def test_ssaa_tent_coverage_uses_the_colour_weights():
    frame = rd.render(_scene(), _camera(), N, N, ssaa=2, ssaa_filter="tent", aovs=("alpha",))
    np.testing.assert_allclose(frame.alpha, _tent_resolve(_supersamples(2), 2), rtol=0, atol=1e-6)


@pytest.mark.parametrize("options", [{}, {"msaa": 4}, {"ssaa": 2}, {"ssaa": 2, "ssaa_filter": "tent"}],
                         ids=["plain", "msaa4", "ssaa2", "ssaa2-tent"])
def test_rgba_takes_the_background_out(options):
    frame = rd.render(_scene(), _camera(), N, N, aovs=("alpha",), **options)
    rgba = frame.rgba()
    assert rgba.dtype == np.float32 and rgba.shape == (N, N, 4)
    covered = frame.alpha > 0
    partly = covered & (frame.alpha < 1)
    assert covered.any() and (partly.any() or not options)
    # Straight colour: the surface's own, on edge pixels too; transparent black elsewhere.
    np.testing.assert_allclose(rgba[covered][:, :3], np.broadcast_to(KA, (covered.sum(), 3)),
                               rtol=0, atol=2e-6)
    assert not rgba[~covered].any()
    np.testing.assert_array_equal(rgba[..., 3], frame.alpha)
    # The colour buffer itself is unchanged: composited over the background.
    a = frame.alpha[..., None].astype(np.float64)
    np.testing.assert_allclose(frame.color, a * KA + (1 - a) * np.array(BACKGROUND), atol=2e-6)


def test_rgba_under_an_environment_takes_the_backdrop_out():
    scene = _scene()
    sky = np.zeros((16, 32, 3), np.float32)
    sky[..., 0] = np.linspace(0.1, 0.9, 32)[None, :]  # varies across the view
    sky[..., 2] = np.linspace(0.8, 0.2, 16)[:, None]
    scene.environment = rd.Environment(sky)
    frame = rd.render(scene, _camera(), N, N, ssaa=2, aovs=("alpha",))
    assert frame.background.shape == (N, N, 3)
    rgba = frame.rgba()
    covered = frame.alpha > 0
    assert (covered & (frame.alpha < 1)).any()
    np.testing.assert_allclose(rgba[covered][:, :3], np.broadcast_to(KA, (covered.sum(), 3)),
                               rtol=0, atol=2e-6)


def test_reference_coverage_is_the_mean_of_its_samples():
    frame = rd.render(_scene(), _camera(), N, N, quality="reference", aovs=("alpha",))
    # The exact area of the quad in each pixel, from a 64 x 64 grid of sub-pixel centres.
    area = _supersamples(64).reshape(N, 64, N, 64).mean(axis=(1, 3))
    interior = area == 1.0
    exterior = area == 0.0
    np.testing.assert_array_equal(frame.alpha[interior], 1.0)
    np.testing.assert_array_equal(frame.alpha[exterior], 0.0)
    edge = ~interior & ~exterior
    # 8 x 8 jittered strata: an edge crosses at most ~16 of a pixel's 64 strata, each off by one
    # sample at worst.
    error = np.abs(frame.alpha[edge] - area[edge])
    assert error.max() <= 0.2 and error.mean() < 0.05


def test_rgba_needs_alpha_and_save_writes_it(tmp_path):
    plain = rd.render(_scene(), _camera(), N, N, aovs=())
    with pytest.raises(ValueError, match="alpha"):
        plain.rgba()
    frame = rd.render(_scene(), _camera(), N, N, msaa=4, aovs=("alpha",))
    frame.save(tmp_path / "a.png")
    from PIL import Image

    pixels = np.asarray(Image.open(tmp_path / "a.png"))
    assert pixels.shape == (N, N, 4)
    np.testing.assert_array_equal(pixels[..., 3], np.round(_expected_msaa4() * 255))
    frame.save(tmp_path / "b.png", rgba=False)
    assert np.asarray(Image.open(tmp_path / "b.png")).shape == (N, N, 3)
    with pytest.raises(ValueError, match="alpha"):
        frame.save(tmp_path / "c.jpg", rgba=True)
    assert not (tmp_path / "c.jpg").exists()


def test_cli_rgba_writes_a_transparent_png(tmp_path):
    # The quad as an OBJ whose material has only the ambient term, so that every covered pixel
    # has one colour; drawn with the kernels of the library tests above.
    world = np.column_stack([QUAD_PX[:, 0] - N / 2, N / 2 - QUAD_PX[:, 1], np.zeros(4)])
    (tmp_path / "quad.mtl").write_text("newmtl flat\nKa 0.3 0.5 0.7\nKd 0 0 0\nKs 0 0 0\n")
    obj = tmp_path / "quad.obj"
    obj.write_text("mtllib quad.mtl\nusemtl flat\n"
                   + "".join(f"v {float(x)!r} {float(y)!r} {float(z)!r}\n" for x, y, z in world)
                   + "".join("f " + " ".join(str(i + 1) for i in f) + "\n" for f in QUAD_FACES))
    out = tmp_path / "quad.png"
    args = [sys.executable, "-m", "renderer", "render", str(obj), "--size", f"{N}x{N}", "--msaa", "4",
            "--eye", "0,0,40", "--target", "0,0,0", "--yfov", "40", "--ambient", "1,1,1",
            "--background", "1,0,0"]
    run = subprocess.run(args + ["--rgba", "-o", str(out)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    from PIL import Image

    pixels = np.asarray(Image.open(out))
    assert pixels.shape == (N, N, 4)
    alpha = pixels[..., 3]
    assert alpha[0, 0] == 0 and alpha[N // 2, N // 2] == 255
    assert ((alpha > 0) & (alpha < 255)).any()  # antialiased edges
    assert not pixels[alpha == 0].any()  # --background is not drawn
    # Partly covered pixels have the surface's colour, not a mix with the red background
    # (their 8-bit alpha rounds the coverage, which the colour was divided by exactly).
    colors = pixels[alpha > 0][:, :3].astype(int)
    assert np.abs(colors - colors[0]).max() <= 1
    bad = subprocess.run(args + ["--rgba", "-o", str(tmp_path / "quad.jpg")], capture_output=True, text=True)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert "--rgba" in bad.stderr and not (tmp_path / "quad.jpg").exists()
