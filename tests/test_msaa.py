"""render(msaa=S): S coverage and depth samples per pixel at the standard D3D / Vulkan
positions, one shading per pixel per triangle at the centroid of the samples it covers, the
shading weighted by the triangle's share of the samples. Checked against the sample positions
counted in numpy, against a shading that varies linearly across partly covered pixels (so the
point it is taken at shows), against msaa=1 where pixels are wholly covered, and for
watertightness.
"""
import math

import numpy as np
import pytest

import renderer as rd

# The standard D3D / Vulkan sample positions, typed here rather than read from the renderer, in
# 1/16 pixel from the pixel's centre (x right, y down).
MSAA_PATTERNS = {
    2: ((4, 4), (-4, -4)),
    4: ((-2, -6), (6, -2), (-6, 2), (2, 6)),
    8: ((1, -3), (-1, 3), (5, 1), (-3, -5), (-5, 5), (-7, -1), (3, 7), (7, -7)),
}

FOV90 = math.radians(90.0)
W = H = 32


def camera():
    return rd.Camera(pose=np.eye(4), yfov=FOV90, znear=0.1, zfar=10.0)


def unlit(rgb):
    return rd.Material(ambient=rgb, diffuse=(0, 0, 0), specular=(0, 0, 0), shininess=1.0)


def to_world(points_px, z=-1.0):
    """Pixel coordinates (x right, y down) -> points on the plane z (yfov 90, square image)."""
    return [(-z * (2 * x / W - 1), -z * (1 - 2 * y / H), z) for x, y in points_px]


def sample_inside(tri_px, pattern):
    """(H, W, S) bool: sample q of pixel (i, j) at (i + 0.5 + dx/16, j + 0.5 + dy/16) strictly
    inside the triangle, and (H, W, S) each sample's distance in pixels to the nearest edge."""
    tri = np.asarray(tri_px, np.float64)
    off = np.asarray(pattern, np.float64) / 16.0
    px = np.arange(W)[None, :, None] + 0.5 + off[None, None, :, 0]
    py = np.arange(H)[:, None, None] + 0.5 + off[None, None, :, 1]
    sides = []  # signed distances in pixels to each edge's line
    for k in range(3):
        (x0, y0), (x1, y1) = tri[k], tri[(k + 1) % 3]
        sides.append(((x1 - x0) * (py - y0) - (y1 - y0) * (px - x0)) / math.hypot(x1 - x0, y1 - y0))
    sides = np.stack(sides)
    return np.all(sides > 1e-9, axis=0) | np.all(sides < -1e-9, axis=0), np.min(np.abs(sides), axis=0)


# Vertices on the 1/64 pixel grid: the 8-bit sub-pixel snap leaves them where they are.
TRIANGLE_PX = [(3.125, 2.75), (29.3125, 9.4375), (11.625, 30.1875)]


@pytest.mark.parametrize("samples", [2, 4, 8])
def test_coverage_is_the_share_of_samples_inside(samples):
    bg = 0.25
    scene = rd.Scene(ambient=(1, 1, 1), background=(bg, bg, bg))
    scene.add(rd.Mesh(to_world(TRIANGLE_PX), [(0, 1, 2)], material=unlit((1, 1, 1))))
    frame = rd.render(scene, camera(), W, H, msaa=samples)
    inside, margin = sample_inside(TRIANGLE_PX, MSAA_PATTERNS[samples])
    assert margin.min() > 1e-4  # no sample on an edge: no top-left ties
    share = inside.mean(axis=2)
    expected = bg * (1 - share) + 1.0 * share
    np.testing.assert_allclose(frame.color[..., 0], expected, rtol=0, atol=1e-6)
    partial = (share > 0) & (share < 1)
    assert partial.sum() > 30
    # The AOVs are the most covering triangle's: background only where no sample is covered.
    np.testing.assert_array_equal(frame.triangle_id, np.where(share > 0, 0, -1))
    np.testing.assert_array_equal(frame.depth > 0, share > 0)


# The texture's value at UV (u, v), per channel: c0 + cu u + cv v. Bilinear filtering reproduces
# a linear function exactly between texel centres, and on a plane facing the camera the UVs are
# affine in screen position, so the shading is linear in the point it is taken at.
RAMP = np.array([[0.10, 0.60, 0.30],    # c0, cu, cv of red
                 [0.85, -0.55, 0.10],   # green
                 [0.20, 0.15, 0.60]])   # blue


def ramp_at(u, v):
    return RAMP[:, 0] + RAMP[:, 1] * np.asarray(u)[..., None] + RAMP[:, 2] * np.asarray(v)[..., None]


def ramp_scene(bg):
    """TRIANGLE_PX on z = -1 with u = x / W, v = 1 - y / H (x, y in pixels, y down), textured by
    RAMP on a W x H texture (one texel per pixel) and lit head-on by a unit directional light,
    with a diffuse-only white material: the colour is the texture's value at the shading point."""
    # Texel (row r from the top, column c) has its centre at u = (c + 0.5) / W, v = 1 - (r + 0.5) / H.
    u = (np.arange(W) + 0.5) / W
    v = 1.0 - (np.arange(H) + 0.5) / H
    img = ramp_at(u[None, :], v[:, None]).astype(np.float32)
    tex = rd.Texture(img, colorspace="linear", wrap="clamp")
    mat = rd.Material(ambient=(0, 0, 0), diffuse=(1, 1, 1), specular=(0, 0, 0), shininess=1.0,
                      diffuse_texture=tex)
    uvs = [(x / W, 1.0 - y / H) for x, y in TRIANGLE_PX]
    scene = rd.Scene(ambient=(0, 0, 0), background=bg)
    scene.add(rd.Mesh(to_world(TRIANGLE_PX), [(0, 1, 2)], normals=[(0, 0, 1)] * 3, uvs=uvs,
                      material=mat))
    scene.add(rd.DirectionalLight(direction=(0, 0, -1), intensity=(1, 1, 1)))
    return scene


@pytest.mark.parametrize("samples", [2, 4, 8])
def test_partly_covered_pixels_are_shaded_at_the_centroid_of_their_covered_samples(samples):
    """colour = share * value(centroid of the covered samples) + (1 - share) * background, the
    centroid computed here from the pattern above. Shading at the pixel's centre, or at a sample
    that is not covered, moves the value by the ramp's slope times the distance (at least 1/8
    pixel, >= 1e-3 here), far beyond float32 rounding."""
    bg = np.array([0.05, 0.10, 0.15])
    frame = rd.render(ramp_scene(tuple(bg)), camera(), W, H, msaa=samples,
                      texture_filter="bilinear")
    inside, margin = sample_inside(TRIANGLE_PX, MSAA_PATTERNS[samples])
    assert margin.min() > 1e-4  # no sample on an edge: no top-left ties
    off = np.asarray(MSAA_PATTERNS[samples], np.float64) / 16.0
    count = inside.sum(axis=2)
    covered = count > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        cx = np.arange(W)[None, :] + 0.5 + (inside * off[:, 0]).sum(axis=2) / count
        cy = np.arange(H)[:, None] + 0.5 + (inside * off[:, 1]).sum(axis=2) / count
    share = (count / samples)[..., None]
    value = ramp_at(cx / W, 1.0 - cy / H)
    expected = np.where(covered[..., None], share * value + (1 - share) * bg, bg)
    partial = covered & (count < samples)
    assert partial.sum() > 30
    # The test discriminates: at the pixel centre the partly covered pixels would be off by more
    # than 1e-3 on most of them.
    at_centre = share * ramp_at((np.arange(W)[None, :] + 0.5) / W,
                                1.0 - (np.arange(H)[:, None] + 0.5) / H) + (1 - share) * bg
    assert np.mean(np.abs(at_centre - expected).max(axis=2)[partial] > 1e-3) > 0.9
    np.testing.assert_allclose(frame.color, expected, rtol=0, atol=5e-7)


def lit_pair():
    """Two lit triangles sharing an edge that crosses the image at a slant."""
    scene = rd.Scene(ambient=(0.1, 0.1, 0.1), background=(0, 0, 0))
    mat = rd.Material(ambient=(0.2, 0.2, 0.2), diffuse=(0.7, 0.5, 0.3), specular=(0.5, 0.5, 0.5),
                      shininess=30.0)
    quad = to_world([(-5, -4), (37, -2), (35, 38), (-3, 36)], z=-1.0)
    # Moved along their rays (the image stays) by depth factors: a plane tilted to the view.
    quad = [(x * t, y * t, z * t) for (x, y, z), t in zip(quad, (1.0, 1.4, 1.9, 1.3))]
    scene.add(rd.Mesh(quad, [(0, 1, 2), (0, 2, 3)], material=mat))
    scene.add(rd.PointLight(position=(0.5, 0.8, 0.5), intensity=(3, 3, 3)))
    return scene


def test_covered_pixels_shade_once_at_their_centre_as_without_msaa():
    """Where all samples hold one triangle, the centroid is the centre (the patterns are
    symmetric), so the pixel is exactly the msaa=1 pixel; along the shared diagonal each side
    is shaded at its samples' centroid and the shares add to one, so no background leaks."""
    scene = lit_pair()
    one = rd.render(scene, camera(), W, H)
    four = rd.render(scene, camera(), W, H, msaa=4)
    assert set(np.unique(one.triangle_id)) == {0, 1}
    # Pixels whose 3 x 3 neighbourhood holds one triangle at msaa=1 are wholly covered.
    ids = one.triangle_id
    pad = np.pad(ids, 1, mode="edge")
    same = np.ones_like(ids, bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            same &= pad[1 + dy:1 + dy + H, 1 + dx:1 + dx + W] == ids
    np.testing.assert_array_equal(four.color[same], one.color[same])
    edge = ~same
    assert edge.sum() > 20
    # Along the shared edge the colour is a blend of the two sides' values, never darkened by
    # background: within the range of the neighbours' colours.
    lo = np.minimum.reduce([np.roll(one.color, s, axis=a) for s in (-1, 0, 1) for a in (0, 1)])
    hi = np.maximum.reduce([np.roll(one.color, s, axis=a) for s in (-1, 0, 1) for a in (0, 1)])
    inner = edge.copy()
    inner[[0, -1], :] = False
    inner[:, [0, -1]] = False
    assert np.all(four.color[inner] >= lo[inner] - 2e-3)
    assert np.all(four.color[inner] <= hi[inner] + 2e-3)


def test_msaa_with_painter_and_with_supersampling():
    scene = rd.Scene(ambient=(1, 1, 1), background=(0, 0, 0))
    scene.add(rd.Mesh(to_world(TRIANGLE_PX), [(0, 1, 2)], material=unlit((1, 1, 1))))
    inside, _ = sample_inside(TRIANGLE_PX, MSAA_PATTERNS[4])
    painter = rd.render(scene, camera(), W, H, msaa=4, visibility="painter")
    np.testing.assert_allclose(painter.color[..., 0], inside.mean(axis=2), atol=1e-6)
    # ssaa = 2 with msaa = 4: the box mean of the double-size msaa frame.
    lit = lit_pair()
    both = rd.render(lit, camera(), W, H, msaa=4, ssaa=2)
    big = rd.render(lit, camera(), 2 * W, 2 * H, msaa=4).color.astype(np.float64)
    np.testing.assert_allclose(both.color, big.reshape(H, 2, W, 2, 3).mean(axis=(1, 3)),
                               rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("bad", [3, 0, 16, True, 4.0])
def test_unsupported_sample_counts_are_value_errors(bad):
    scene = rd.Scene()
    with pytest.raises(ValueError, match="msaa"):
        rd.render(scene, camera(), 8, 8, msaa=bad)
