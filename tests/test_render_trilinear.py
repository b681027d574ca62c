"""rd.render(texture_filter="trilinear") at exact power-of-two minification against a truth
computed here from the texture's 8-bit sRGB codes alone: decoded with the sRGB formula written
below, then box-averaged over the texels each pixel covers.

A quad fills the view exactly (yfov 90 degrees at depth 1, square image), so pixel (i, j) covers
texels [f i, f (i + 1)) x [f j, f (j + 1)) of an f N x f N texture. Its footprint is then f texels,
lambda = log2 f exactly, and trilinear reads exactly one level, log2 f, which holds the box means
of f x f base texels. At the level's texel centres that is the box mean itself. The next finer
level, read there, lies between its texels, where bilinear gives the same mean; so a second
quad has its UVs moved by half a level texel, where the level's bilinear is the mean of a
2f x 2f block and the finer level's an f x f block. A level off by one either way, a pyramid
that averages sRGB codes rather than linear values, or a gamma 2.2 decode then miss the truth
by far more than the tolerance (float32 texels and level sums).
"""
import math

import numpy as np
import pytest

import renderer as rd

N = 32  # image side in pixels


def srgb_decode(c):
    """IEC 61966-2-1: linear = c / 12.92 up to c = 0.04045, else ((c + 0.055) / 1.055) ** 2.4."""
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def box_mean(linear, f):
    """(n f, n f, 3) -> (n, n, 3): the mean of each f x f block."""
    n = linear.shape[0] // f
    return linear.reshape(n, f, n, f, 3).mean(axis=(1, 3))


def view_filling_quad(texture, shift=0.0):
    """The quad z = -1, |x|, |y| <= 1 with UVs from (shift, shift) to (1 + shift, 1 + shift)
    (v up), diffuse-only and lit head-on by a unit directional light, so a pixel's colour is its
    filtered texture value."""
    vertices = [(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1)]
    uvs = [(shift, shift), (1 + shift, shift), (1 + shift, 1 + shift), (shift, 1 + shift)]
    material = rd.Material(ambient=(0, 0, 0), diffuse=(1, 1, 1), specular=(0, 0, 0),
                           shininess=1.0, diffuse_texture=texture)
    scene = rd.Scene(ambient=(0, 0, 0), background=(0, 0, 0))
    scene.add(rd.Mesh(vertices, [(0, 1, 2), (0, 2, 3)], normals=[(0, 0, 1)] * 4, uvs=uvs,
                      material=material))
    scene.add(rd.DirectionalLight(direction=(0, 0, -1), intensity=(1, 1, 1)))
    camera = rd.Camera(pose=np.eye(4), yfov=math.radians(90), znear=0.5, zfar=2.0)
    return scene, camera


def half_texel_bilinear(level):
    """Bilinear filtering of a level (rows bottom-up) halfway between its texel centres, at
    (r + 1, c + 1) texels from the level's corner, with wrap "clamp": the mean of texels
    r..r + 1 x c..c + 1, the last index clamped."""
    n = level.shape[0]
    nxt = np.minimum(np.arange(n) + 1, n - 1)
    return 0.25 * (level + level[nxt] + level[:, nxt] + level[nxt][:, nxt])


@pytest.mark.parametrize("f", [2, 4, 8])
@pytest.mark.parametrize("shifted", [False, True], ids=["texel-centres", "half-texel"])
def test_trilinear_at_power_of_two_minification_against_box_means_of_the_base(f, shifted):
    codes = np.random.default_rng(f).integers(0, 256, size=(N * f, N * f, 3), dtype=np.uint8)
    shift = 0.5 / N if shifted else 0.0  # half a texel of the level read
    scene, camera = view_filling_quad(rd.Texture(codes, wrap="clamp"), shift)  # sRGB, 8 bits
    frame = rd.render(scene, camera, N, N, texture_filter="trilinear")
    # In texture space, rows bottom-up (v = 0 first); the image array's row 0 is its top.
    linear = srgb_decode(codes / 255.0)[::-1]
    gamma = ((codes / 255.0) ** 2.2)[::-1]

    def read(level_mean):
        return (half_texel_bilinear(level_mean) if shifted else level_mean)[::-1]  # frame rows top-down

    truth = read(box_mean(linear, f))
    np.testing.assert_allclose(frame.color, truth, rtol=0, atol=3e-7)
    # The tolerance tells the sRGB curve from gamma 2.2 (levels off by one: see the docstring).
    assert np.abs(read(box_mean(gamma, f)) - truth).max() > 1e-3
