"""Material alpha: cut-outs (mask) and blending, against the float64 ray caster at every shading
frequency, and the per-sample coverage of cut-outs and blended edges under MSAA and SSAA against
analytic counts of the samples."""
from __future__ import annotations

import copy
import math

import numpy as np
import pytest

import renderer as rd
from renderer.options import MSAA_PATTERNS
from alpha_scenes import add_unseen_alpha_features
from reference_renderer import reference_render

W, H = 48, 36
CAMERA = rd.Camera(pose=np.eye(4), yfov=np.radians(60), znear=0.1)
AOVS = ("depth", "triangle_id", "alpha")  # every test here: one AOV set, fewer kernel variants


def _quad(corners, material, colors=None):
    return rd.Mesh(np.asarray(corners, float), [[0, 1, 2], [0, 2, 3]],
                   uvs=[[0, 0], [1, 0], [1, 1], [0, 1]], colors=colors, material=material)


def _layers(pad: bool = True):
    """An opaque wall, a textured cut-out in front of it (its texture's alpha 0.15 or 0.85 per
    texel, bilinear, cutoff 0.5), and two blended quads nearer still: one with vertex alpha, and
    the nearest listed first, so that only sorting draws them in the right order."""
    rng = np.random.default_rng(7)
    rgba = np.empty((4, 4, 4), np.float32)
    rgba[..., :3] = rng.uniform(0.3, 1.0, (4, 4, 3))
    rgba[..., 3] = np.where(rng.random((4, 4)) < 0.5, 0.15, 0.85)
    cutout = rd.Material(ambient=(0.2, 0.2, 0.2), diffuse=(0.9, 0.8, 0.7), specular=(0.3, 0.3, 0.3),
                         shininess=24, diffuse_texture=rd.Texture(rgba, colorspace="linear", filter="bilinear"),
                         alpha_mode="mask", alpha_cutoff=0.5)
    wall = rd.Material(ambient=(0.3, 0.1, 0.1), diffuse=(0.7, 0.2, 0.2), specular=(0.2, 0.2, 0.2), shininess=12,
                       double_sided=True)
    tinted = rd.Material(ambient=(0.1, 0.2, 0.1), diffuse=(0.2, 0.8, 0.3), specular=(0.5, 0.5, 0.5),
                         shininess=40, alpha=0.8, alpha_mode="blend")
    smoke = rd.Material(ambient=(0.1, 0.1, 0.3), diffuse=(0.2, 0.3, 0.9), specular=(0.1, 0.1, 0.1),
                        shininess=8, alpha=0.45, alpha_mode="blend")
    scene = rd.Scene(ambient=(0.6, 0.6, 0.6), background=(0.02, 0.03, 0.05))
    # the nearest blended quad first
    scene.add(_quad([[-0.6, -1.2, -2.6], [1.3, -1.0, -2.9], [1.3, 0.6, -2.9], [-0.6, 0.4, -2.6]], smoke))
    scene.add(_quad([[-2.5, -2.0, -7.0], [2.5, -2.0, -7.0], [2.5, 2.0, -7.0], [-2.5, 2.0, -7.0]], wall))
    scene.add(_quad([[-1.8, -1.3, -4.6], [1.6, -1.3, -5.2], [1.6, 1.4, -5.2], [-1.8, 1.4, -4.6]], cutout))
    vertex_rgba = [[1.0, 1.0, 1.0, 0.2], [0.8, 1.0, 0.9, 0.9], [1.0, 0.9, 1.0, 1.0], [0.9, 1.0, 1.0, 0.5]]
    scene.add(_quad([[-1.4, -0.6, -3.6], [0.9, -0.9, -3.4], [0.9, 1.3, -3.4], [-1.4, 1.1, -3.6]], tinted,
                    colors=vertex_rgba))
    scene.add(rd.PointLight((1.5, 2.0, 0.0), (6.0, 6.0, 6.0)))
    scene.add(rd.DirectionalLight((0.3, -0.5, -1.0), (0.4, 0.4, 0.4)))
    return add_unseen_alpha_features(scene) if pad else scene


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_cutouts_and_blending_match_the_ray_caster(shading):
    scene = _layers()
    frame = rd.render(scene, CAMERA, W, H, shading=shading, texture_filter="bilinear", aovs=AOVS)
    ref = reference_render(scene, CAMERA, W, H, shading=shading, snap_bits=8)
    assert frame.stats["variant"] == f"{shading}+bilinear+vertex-colors+two-sided+mask+blend+aov:depth,id,alpha"
    same = frame.triangle_id == ref["triangle_id"]
    # The cut-out's alpha crosses the cutoff on lines: a pixel centre within rounding of one
    # could go either way, which no pixel here is.
    assert same.all(), f"{(~same).sum()} pixels see another surface"
    cut = (ref["triangle_id"] == 4) | (ref["triangle_id"] == 5)
    holes = ~cut & (ref["triangle_id"] >= 2)  # the wall seen through the cut-out's holes
    assert cut.sum() > 100 and holes.sum() > 50
    err = np.abs(frame.color.astype(np.float64) - ref["color"]).max()
    print(f"\n[alpha {shading}] max colour error {err:.2e}")
    assert err < 2e-5
    # Blended surfaces write no depth and have no id: those AOVs are the nearest opaque or
    # masked-in surface's. Coverage is composited: a + (1 - a) alpha.
    np.testing.assert_allclose(frame.depth, ref["depth"], rtol=1e-5)
    np.testing.assert_allclose(frame.alpha, ref["alpha"], atol=1e-6)
    # the blending really happened: every blended pixel differs from the wall or the cut-out
    opaque = rd.render(_opaque_version(scene), CAMERA, W, H, shading=shading, texture_filter="bilinear",
                       aovs=AOVS)
    assert (np.abs(opaque.color - frame.color).max(axis=2) > 0.02).sum() > 200


def _opaque_version(scene):
    """The scene with its blended surfaces made invisible (alpha 0): the same kernel variant."""
    out = rd.Scene(ambient=scene.ambient, background=scene.background)
    for mesh, pose in scene.meshes:
        m = mesh.material
        if m.alpha_mode == "blend":
            clear = copy.copy(m)
            clear.alpha = 0.0
            mesh = rd.Mesh(mesh.vertices, mesh.faces, normals=mesh.normals, uvs=mesh.uvs,
                           colors=mesh.colors, material=clear)
        out.add(mesh, pose=pose)
    for light in scene.lights:
        out.add(light)
    return out


def test_rgba_takes_the_background_out_of_blended_pixels():
    # Over a background that differs, the straight RGBA of a blended-only pixel is the same.
    scene = _layers()
    frames = []
    for bg in ((0.0, 0.0, 0.0), (0.9, 0.5, 0.1)):
        scene.background = np.array(bg)
        frames.append(rd.render(scene, CAMERA, W, H, texture_filter="bilinear", aovs=AOVS).rgba())
    seen = frames[0][..., 3] > 0.05
    np.testing.assert_allclose(frames[0][seen], frames[1][seen], atol=2e-5)
    assert ((frames[0][..., 3] > 0.05) & (frames[0][..., 3] < 0.95)).sum() > 50  # blended only


# --- coverage per sample, against counts of the samples ---------------------------------------

SW, SH = 32, 24
EDGE = 10.3  # the screen column where the cut-out's alpha (or the blended quad) ends


def _world_x(px: float, depth: float) -> float:
    """The world x at `depth` in front of CAMERA that projects to screen column px."""
    half_width = depth * math.tan(math.radians(30)) * SW / SH
    return (2.0 * px / SW - 1.0) * half_width


def _cutout_wall(mode: str):
    """A wall across the whole frame at depth 2, lit by ambient light only; its right part
    (from column EDGE) kept by a 2x1 alpha map (0 then 1, clamped: bilinear crosses the cutoff
    0.5 at u = 1/2 exactly), or (blend) a quad covering columns < EDGE blended over a second
    wall at alpha 0.5. Behind the camera, out of sight, a quad with the other mode (and vertex
    colours): every scene here then has the features of _layers(), and shares its kernels."""
    scene = rd.Scene(ambient=(1.0, 1.0, 1.0), background=(0.0, 0.0, 1.0))
    xe = _world_x(EDGE, 2.0)
    rgba = np.array([[[1, 1, 1, 0.0], [1, 1, 1, 1.0]]], np.float32)
    cutout = rd.Material(ambient=(0.8, 0.4, 0.2), specular=(0, 0, 0),
                         diffuse_texture=rd.Texture(rgba, colorspace="linear", wrap="clamp"),
                         alpha_mode="mask")
    glass = rd.Material(ambient=(0.0, 0.6, 0.2), specular=(0, 0, 0), alpha=0.5, alpha_mode="blend")
    if mode == "mask":
        scene.add(_quad([[xe - 3, -2, -2], [xe + 3, -2, -2], [xe + 3, 2, -2], [xe - 3, 2, -2]], cutout))
        unseen = glass
    else:
        back = rd.Material(ambient=(0.8, 0.4, 0.2), specular=(0, 0, 0))
        scene.add(_quad([[-4, -3, -3], [4, -3, -3], [4, 3, -3], [-4, 3, -3]], back))
        scene.add(_quad([[-4, -2, -2], [xe, -2, -2], [xe, 2, -2], [-4, 2, -2]], glass))
        unseen = cutout
    scene.add(_quad([[-1, -1, 5], [1, -1, 5], [1, 1, 5], [-1, 1, 5]], unseen, colors=np.full((4, 4), 0.5)))
    return add_unseen_alpha_features(scene)


def _kept_share(offsets_px: np.ndarray, keep_right: bool) -> np.ndarray:
    """(SW,) share of each pixel column's samples (x offsets in pixels) right of EDGE (or left)."""
    x = np.arange(SW)[:, None] + 0.5 + offsets_px[None, :]
    inside = x >= EDGE if keep_right else x < EDGE
    return inside.mean(axis=1)


@pytest.mark.parametrize("mode", ["mask", "blend"])
@pytest.mark.parametrize("aa", ["msaa4", "ssaa2"])
def test_cut_out_and_blended_edges_are_antialiased_per_sample(mode, aa):
    scene = _cutout_wall(mode)
    if aa == "msaa4":
        frame = rd.render(scene, CAMERA, SW, SH, msaa=4, aovs=AOVS, texture_filter="bilinear")
        offsets = np.array(MSAA_PATTERNS[4], float)[:, 0] / 16.0
    else:
        frame = rd.render(scene, CAMERA, SW, SH, ssaa=2, aovs=AOVS, texture_filter="bilinear")
        offsets = np.array([-0.25, 0.25])
    assert frame.stats["variant"].startswith("phong+bilinear+vertex-colors+two-sided+mask+blend")
    if mode == "mask":
        share = _kept_share(offsets, keep_right=True)
        assert 0 < share[10] < 1  # the edge pixel is partly kept
        np.testing.assert_allclose(frame.alpha, np.broadcast_to(share, (SH, SW)), atol=1e-6)
        expected = share[:, None] * [0.8, 0.4, 0.2] + (1 - share[:, None]) * [0.0, 0.0, 1.0]
    else:
        share = 0.5 * _kept_share(offsets, keep_right=False)  # alpha x the quad's coverage
        np.testing.assert_allclose(frame.alpha, 1.0, atol=1e-6)
        expected = share[:, None] * [0.0, 0.6, 0.2] + (1 - share[:, None]) * [0.8, 0.4, 0.2]
    np.testing.assert_allclose(frame.color, np.broadcast_to(expected, (SH, SW, 3)), atol=2e-6)


def test_a_constant_alpha_of_one_compiles_no_alpha_code():
    # Blend and mask with alpha 1 everywhere draw as opaque: the plain variant many tests share.
    scene = rd.Scene(ambient=(1, 1, 1))
    for mode, z in (("blend", -2.0), ("mask", -3.0)):
        scene.add(_quad([[-3, -3, z], [3, -3, z], [3, 3, z], [-3, 3, z]], rd.Material(alpha_mode=mode)))
    frame = rd.render(scene, CAMERA, SW, SH)
    assert frame.stats["variant"] == "phong+aov:depth,normal,id"
    assert (frame.triangle_id[SH // 2] >= 0).all()


@pytest.mark.parametrize("kwargs, message", [
    (dict(alpha=1.5), "alpha must lie in"), (dict(alpha_mode="clip"), "alpha_mode must be one of"),
    (dict(alpha_cutoff=-0.1), "alpha_cutoff must be"), (dict(alpha=float("nan")), "alpha must be"),
])
def test_bad_alpha_arguments_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        rd.Material(**kwargs)


def test_blending_under_the_painters_order():
    # These surfaces do not pierce one another, so the painter's order draws the opaque ones as
    # the z-buffer does, and the blended ones go over them, tested against that depth. (No
    # mask here: this variant then shares its gather with the others, and its rasters with the
    # painter's and no-hiz frames of other tests.)
    scene = _layers(pad=False)
    for mesh, _ in scene.meshes:
        if mesh.material.alpha_mode == "mask":
            mesh.material.alpha_mode = "opaque"
    frame = rd.render(scene, CAMERA, W, H, texture_filter="bilinear", aovs=AOVS, visibility="painter")
    ref = reference_render(scene, CAMERA, W, H, shading="phong", snap_bits=8)
    assert "painter" in frame.stats["variant"]
    assert (frame.triangle_id == ref["triangle_id"]).all()
    assert np.abs(frame.color.astype(np.float64) - ref["color"]).max() < 2e-5


def test_info_names_the_alpha_modes(capsys):
    import os

    from renderer.cli import main

    folder = os.path.join(os.path.dirname(__file__), "data", "blender_alpha")
    assert main(["info", os.path.join(folder, "cutout.glb")]) == 0
    assert "alpha mask (cutoff 0.4)" in capsys.readouterr().out
    assert main(["info", os.path.join(folder, "glass.obj")]) == 0
    assert "alpha blend (0.5)" in capsys.readouterr().out


def test_mtl_dissolve_loads_as_blend_and_odd_values_are_clamped(tmp_path):
    (tmp_path / "a.obj").write_text("mtllib a.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl glass\nf 1 2 3\n"
                                    "usemtl smoke\nf 1 3 2\nusemtl odd\nf 2 1 3\n")
    (tmp_path / "a.mtl").write_text("newmtl glass\nKd 0.2 0.4 0.9\nd 0.25\nnewmtl smoke\nTr 0.75\n"
                                    "newmtl odd\nd 1.5\n")
    with pytest.warns(Warning, match="d 1.5 is outside"):
        scene = rd.Scene.load(str(tmp_path / "a.obj"))
    by_name = {mesh.material.name: mesh.material for mesh, _ in scene.meshes}
    assert (by_name["glass"].alpha_mode, by_name["glass"].alpha) == ("blend", 0.25)
    assert (by_name["smoke"].alpha_mode, by_name["smoke"].alpha) == ("blend", 0.25)
    assert (by_name["odd"].alpha_mode, by_name["odd"].alpha) == ("opaque", 1.0)
