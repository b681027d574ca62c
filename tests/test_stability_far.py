"""Stability: a scene far from the world origin renders as it does at the origin.

The whole scene -- meshes (through their poses and through their vertex coordinates), point
lights and the camera -- is translated by an offset; the image must not change. Positions are
float64 in the scene layer and the eye is subtracted before anything is rounded to float32
(renderer/flatten.py, renderer/kernels/vertex.py), so the only differences left are float64 rounding of
the translated coordinates (|offset| * 2^-53 ~ 1e-10 at 1e6): a single float32 rounding flip of
a camera-relative coordinate now and then. A renderer that cast world positions to float32
first would quantise them to 1/16 unit at 1e6 (float32 spacing there) and fail every bound here.

Bounds asserted (linear colour, max over channels): |colour - colour_at_origin| <= 1e-3 on at
least 99.9 % of pixels AND <= 1e-4 on every pixel where both renders show the same triangle;
triangle ids equal on >= 99.9 % of pixels; eye depth within 1e-6 relative and normals within 1e-5
where the ids agree. (The measured differences are far smaller; see the printed maxima.)

tests/test_pipeline_options.py has one such check (a lone sphere, offset (1e6, -1e6, 1e6), one
light, Phong); this file adds three offsets up to 1e8, every shading frequency, several meshes
placed by vertex coordinates and by poses, point and directional lights, and a texture.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import renderer as rd
from stability_scenes import assert_finite, icosphere

OFFSETS = {
    "x 1e6": (1e6, 0.0, 0.0),
    "(1e6, -1e6, 1e6)": (1e6, -1e6, 1e6),
    "(-3e7, 5e7, 1e8)": (-3e7, 5e7, 1e8),
}
W, H = 96, 80


def build(offset):
    """Two spheres (one placed by a pose, one by translated vertices), a textured tilted ground
    grid, two point lights near the objects and a directional light, all shifted by `offset`."""
    off = np.asarray(offset, np.float64)
    scene = rd.Scene(ambient=(0.05, 0.05, 0.05), background=(0.1, 0.2, 0.3))
    v, f = icosphere(3)
    shiny = rd.Material(ambient=(0.2, 0.2, 0.2), diffuse=(0.6, 0.3, 0.2), specular=(0.9, 0.9, 0.9), shininess=120)
    pose = np.eye(4)
    pose[:3, 3] = off + (-0.9, 0.2, 0.0)
    scene.add(rd.Mesh(v, f, normals=v, material=shiny), pose=pose)                # by its pose
    matte = rd.Material(ambient=(0.1, 0.1, 0.1), diffuse=(0.2, 0.6, 0.3), specular=(0.4, 0.4, 0.4), shininess=20)
    scene.add(rd.Mesh(0.7 * v + off + (1.0, -0.1, -0.5), f, material=matte))        # by its vertices
    k = np.linspace(-3, 3, 9)
    X, Z = np.meshgrid(k, k)
    ground = np.column_stack([X.ravel(), -1.0 + 0.05 * X.ravel(), Z.ravel()]) + off
    faces = []
    for r in range(8):
        for c in range(8):
            a = r * 9 + c
            faces += [[a, a + 9, a + 10], [a, a + 10, a + 1]]
    uvs = np.column_stack([X.ravel(), Z.ravel()]) / 3.0
    checker = np.kron(np.indices((4, 4)).sum(axis=0) % 2, np.ones((4, 4)))[..., None] * np.ones(3)
    tex = rd.Texture((0.2 + 0.6 * checker).astype(np.float32), wrap="repeat")
    scene.add(rd.Mesh(ground, np.array(faces), uvs=uvs,
                      material=rd.Material(ambient=(0.05,) * 3, diffuse=(0.8, 0.8, 0.8), specular=(0.1,) * 3,
                                           shininess=5, diffuse_texture=tex)))
    scene.add(rd.PointLight(off + (2.0, 3.0, 2.5), (12, 12, 12)))
    scene.add(rd.PointLight(off + (-2.5, 1.0, 1.5), (4, 3, 2)))
    scene.add(rd.DirectionalLight((-0.3, -1.0, -0.4), (0.3, 0.3, 0.3)))
    cam = rd.Camera.look_at(eye=off + (0.4, 1.1, 4.2), target=off + (0.0, -0.2, 0.0), up=(0, 1, 0),
                            yfov=math.radians(45), znear=0.1, zfar=50)
    return scene, cam


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize("offset", list(OFFSETS))
def test_far_scene_matches_the_scene_at_the_origin(offset, shading):
    s0, c0 = build((0.0, 0.0, 0.0))
    s1, c1 = build(OFFSETS[offset])
    # Trilinear's level of detail (from the UV derivatives) is the same code in every shading
    # frequency: it is checked far away under Phong; flat and Gouraud use the bilinear
    # variants the other tests compile anyway.
    kw = dict(width=W, height=H, shading=shading,
              texture_filter="trilinear" if shading == "phong" else "bilinear")
    f0 = rd.render(s0, c0, **kw)
    a0 = {k: getattr(f0, k).copy() for k in ("color", "depth", "normal", "triangle_id")}
    f1 = rd.render(s1, c1, **kw)
    assert_finite(f1, offset)
    tid0, tid1 = a0["triangle_id"], f1.triangle_id
    covered = tid0 >= 0
    assert covered.mean() > 0.6                                    # the scene fills the frame
    assert a0["color"].max() > 0.5 and np.ptp(a0["color"][covered]) > 0.3   # highlights, texture
    err = np.max(np.abs(f1.color.astype(np.float64) - a0["color"]), axis=2)
    same = tid0 == tid1
    hit = same & covered
    depth_rel = np.abs(f1.depth[hit].astype(np.float64) - a0["depth"][hit]) / a0["depth"][hit]
    normal_err = np.abs(f1.normal[hit] - a0["normal"][hit]).max()
    print(f"\n[far {offset} {shading}] ids equal {100 * same.mean():.3f} %, colour: max err {err.max():.2e}, "
          f"within 1e-3 on {100 * np.mean(err <= 1e-3):.3f} %, max err on same-id pixels {err[same].max():.2e}; "
          f"depth rel {depth_rel.max():.2e}, normal {normal_err:.2e}")
    assert same.mean() >= 0.999
    assert np.mean(err <= 1e-3) >= 0.999
    assert err[same].max() <= 1e-4
    assert depth_rel.max() <= 1e-6
    assert normal_err <= 1e-5
    # the background stays exactly the background
    bg = ~covered & (tid1 < 0)
    assert np.all(f1.color[bg] == np.float32([0.1, 0.2, 0.3])) and np.all(f1.depth[bg] == 0)
