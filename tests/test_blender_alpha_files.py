"""Material alpha from files a real exporter wrote: Blender 3.4.1's glTF exporter (a cut-out with
alphaMode MASK and alphaCutoff 0.4 from an RGBA texture; a glass plane with alphaMode BLEND and
baseColorFactor alpha 0.5 before an opaque wall) and its OBJ exporter (the same glass as MTL
`d 0.5`; a leaf whose alpha is `map_d`), in tests/data/blender_alpha (README.md there; made by
make_files.py). Each loads with the expected Material fields and renders as the float64 ray
caster draws it."""
from __future__ import annotations

import os

import numpy as np
import pytest
from PIL import Image

import renderer as rd
from alpha_scenes import add_unseen_alpha_features
from reference_renderer import reference_render

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "blender_alpha")
W, H = 32, 24
# One set of render options for every file here, and the same features in every scene
# (alpha_scenes): one compiled kernel variant, shared with tests/test_alpha.py.
OPTIONS = dict(shading="phong", texture_filter="bilinear", aovs=("depth", "triangle_id", "alpha"))


def _load(name: str) -> rd.Scene:
    return rd.Scene.load(os.path.join(DATA, name))


def _materials(scene: rd.Scene) -> dict:
    return {mesh.material.name: mesh.material for mesh, _ in scene.meshes}


def _png_alpha(name: str) -> np.ndarray:
    """The PNG's alpha / 255, rows bottom-up as Texture keeps them."""
    return np.asarray(Image.open(os.path.join(DATA, name)).convert("RGBA"))[::-1, :, 3] / 255.0


# ---------------------------------------------------------------- what the loaders make of them

def test_gltf_cutout_is_a_mask_with_the_exported_cutoff():
    (mat,) = _materials(_load("cutout.glb")).values()
    assert mat.alpha_mode == "mask"
    assert mat.alpha_cutoff == pytest.approx(0.4, abs=1e-7)  # Blender writes float32 0.4
    assert mat.alpha == 1.0  # no baseColorFactor: the texture alone gives alpha
    assert mat.alpha_texture is None
    assert mat.diffuse_texture is not None and mat.diffuse_texture.alpha is not None
    # the base colour texture is the exporter's copy of checker.png: a 0 / 1 checker of 2x2 texels
    np.testing.assert_array_equal(mat.diffuse_texture.alpha, _png_alpha("checker.png"))
    assert set(np.unique(mat.diffuse_texture.alpha)) == {0.0, 1.0}


def test_gltf_glass_blends_with_the_base_colour_factor_alpha():
    mats = _materials(_load("glass.glb"))
    assert set(mats) == {"Glass", "Wall"}
    glass, wall = mats["Glass"], mats["Wall"]
    assert (glass.alpha_mode, glass.alpha) == ("blend", 0.5)
    assert glass.diffuse_texture is None and glass.alpha_texture is None
    assert (wall.alpha_mode, wall.alpha) == ("opaque", 1.0)


def test_obj_glass_dissolve_becomes_blended_alpha():
    mats = _materials(_load("glass.obj"))
    glass, wall = mats["Glass"], mats["Wall"]
    assert (glass.alpha_mode, glass.alpha) == ("blend", 0.5)  # MTL `d 0.500000`
    assert glass.diffuse_texture is None and glass.alpha_texture is None
    assert (wall.alpha_mode, wall.alpha) == ("opaque", 1.0)  # `d 1.000000` stays opaque


def test_obj_leaf_map_d_is_the_alpha_texture():
    mats = _materials(_load("leaf.obj"))
    leaf, backdrop = mats["Leaf"], mats["Backdrop"]
    assert (leaf.alpha_mode, leaf.alpha) == ("blend", 1.0)  # map_d, and no `d` line
    assert leaf.alpha_texture is not None and leaf.alpha_texture.colorspace == "linear"
    assert leaf.diffuse_texture is not None and leaf.diffuse_texture.colorspace == "srgb"
    # map_d names the RGBA leaf.png: its alpha channel is the map, with values between 0 and 1
    np.testing.assert_allclose(leaf.alpha_texture.alpha, _png_alpha("leaf.png"), atol=1e-7)
    assert ((leaf.alpha_texture.alpha > 0) & (leaf.alpha_texture.alpha < 1)).sum() > 20
    assert backdrop.alpha_mode == "opaque" and backdrop.alpha_texture is None


# ---------------------------------------------------------------- drawn as the ray caster draws them

# file, eye, target: each camera sees its object fill most of the frame, slightly off axis.
VIEWS = {
    "cutout.glb": ((0.2, 0.15, 1.9), (0.0, 0.0, 0.0)),
    "glass.glb": ((-0.2, 0.1, 2.0), (-0.3, 0.0, -0.5)),
    "glass.obj": ((-0.2, 0.1, 2.0), (-0.3, 0.0, -0.5)),
    "leaf.obj": ((0.1, 0.1, 2.0), (0.0, 0.0, 0.0)),
}


def _lit(scene: rd.Scene) -> rd.Scene:
    """The file's scene (it has no lights) with an ambient light, a point and a directional
    light, and a background that is not black, so that blending over it shows."""
    scene.ambient = np.array([0.25, 0.25, 0.25])
    scene.background = np.array([0.05, 0.07, 0.1])
    scene.add(rd.PointLight((1.0, 1.5, 2.0), (3.0, 3.0, 3.0)))
    scene.add(rd.DirectionalLight((0.3, -0.5, -1.0), (0.4, 0.4, 0.4)))
    return add_unseen_alpha_features(scene)


def _render_both(name: str):
    scene = _lit(_load(name))
    eye, target = VIEWS[name]
    camera = rd.Camera.look_at(eye, target, yfov=np.radians(60), znear=0.1)
    frame = rd.render(scene, camera, W, H, **OPTIONS)
    ref = reference_render(scene, camera, W, H, shading="phong", snap_bits=8)
    return scene, frame, ref


def _errors(frame, ref):
    """(share of pixels whose triangle ids differ, colour error and alpha error where they agree)."""
    same = frame.triangle_id == ref["triangle_id"]
    color = np.abs(frame.color.astype(np.float64) - ref["color"]).max(axis=2)[same].max()
    alpha = np.abs(frame.alpha.astype(np.float64) - ref["alpha"])[same].max()
    return 1.0 - same.mean(), color, alpha


@pytest.mark.parametrize("name", list(VIEWS))
def test_file_renders_as_the_ray_caster_draws_it(name):
    scene, frame, ref = _render_both(name)
    differ, color_err, alpha_err = _errors(frame, ref)
    print(f"\n[{name}] ids differ on {differ:.2%} of pixels; max colour error {color_err:.2e}, "
          f"max alpha error {alpha_err:.2e}; variant {frame.stats.get('variant')}")
    assert differ <= 0.01
    assert color_err < 2e-5
    assert alpha_err < 1e-5


def _reference_with(name: str, material: str, **fields):
    """The ray caster's frame of `name` with `material`'s fields changed (the ray caster compiles
    nothing, so these cost no kernel variants)."""
    scene = _lit(_load(name))
    for key, value in fields.items():
        setattr(_materials(scene)[material], key, value)
    camera = rd.Camera.look_at(*VIEWS[name], yfov=np.radians(60), znear=0.1)
    return reference_render(scene, camera, W, H, shading="phong", snap_bits=8)


def test_the_frames_show_the_alpha():
    """The comparisons above are not of trivial frames: the cut-out has holes inside its outline
    (pixels an opaque plane would cover), and the glass and the leaf blend: many pixels differ
    both from the surface drawn opaque and from the surface taken away."""
    _, frame, ref = _render_both("cutout.glb")
    solid = _reference_with("cutout.glb", "Cutout", alpha_mode="opaque")["triangle_id"] >= 0
    holes = solid & (ref["triangle_id"] < 0)
    assert holes.sum() >= 100 and (solid & ~holes).sum() >= 100
    assert (frame.alpha[holes] == 0).all() and (frame.alpha[solid & ~holes] == 1).all()

    for name, material, least in (("glass.glb", "Glass", 200), ("glass.obj", "Glass", 200),
                                  ("leaf.obj", "Leaf", 80)):
        _, frame, ref = _render_both(name)
        opaque = _reference_with(name, material, alpha_mode="opaque")["color"]
        gone = _reference_with(name, material, alpha=0.0)["color"]
        blended = ((np.abs(ref["color"] - opaque).max(axis=2) > 0.02)
                   & (np.abs(ref["color"] - gone).max(axis=2) > 0.02))
        assert blended.sum() >= least, name
        assert np.abs(frame.color.astype(np.float64) - ref["color"])[blended].max() < 2e-5
    # the glass over the background: coverage alpha 0.5 (the glass over the wall: 1)
    _, frame, ref = _render_both("glass.glb")
    half = np.isclose(ref["alpha"], 0.5)
    assert half.sum() >= 50
    np.testing.assert_allclose(frame.alpha[half], 0.5, atol=1e-6)
