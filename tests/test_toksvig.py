"""Toksvig's filtering of minified normal maps against the analytic result.

A checker of two normals tilted by ±θ about the tangent's v axis averages, at every mip level
above the base, to (0, 0, cos θ): the geometric normal, with length L = cos θ. A quad far
smaller than the map reads such a level everywhere, so each pixel's colour is exactly, with
Toksvig's exponent f p (f = L / (L + p (1 - L))) and peak scale (1 + f p) / (1 + p):

    ka Ia + kd I max(0, n·l) + ks I (1 + f p) / (1 + p) max(0, n·h)^(f p)

for a directional light l and an orthographic view v (one h for every pixel). Without the
correction the highlight would keep the exponent p of the flat surface and be far narrower.
"""
from __future__ import annotations

import math

import numpy as np

import renderer as rd

THETA = math.radians(30.0)
SHININESS = 100.0
LIGHT_ANGLE = math.radians(40.0)  # from the normal, in the x-z plane


def _checker_normal_map(size: int = 256) -> rd.Texture:
    j, i = np.mgrid[0:size, 0:size]
    sign = np.where((i + j) % 2 == 0, 1.0, -1.0)
    n = np.stack([sign * math.sin(THETA), np.zeros_like(sign), np.full_like(sign, math.cos(THETA))], axis=-1)
    return rd.Texture(((n + 1.0) / 2.0).astype(np.float32), colorspace="linear")


def _scene():
    # A quad of 1 x 1 in the z = 0 plane facing +Z, its UVs the unit square: 256 texels across
    # about 12 pixels, so trilinear reads levels 4 and 5, where the checker has averaged out.
    vertices = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]], float)
    uvs = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    material = rd.Material(ambient=(0.1, 0.1, 0.1), diffuse=(0.3, 0.3, 0.3), specular=(1.0, 1.0, 1.0),
                           shininess=SHININESS, normal_texture=_checker_normal_map())
    scene = rd.Scene(ambient=(1.0, 1.0, 1.0))
    scene.add(rd.Mesh(vertices, np.array([[0, 1, 2], [0, 2, 3]]), uvs=uvs, material=material))
    light = np.array([math.sin(LIGHT_ANGLE), 0.0, math.cos(LIGHT_ANGLE)])  # towards the light
    scene.add(rd.DirectionalLight(direction=-light, intensity=(1.0, 1.0, 1.0)))
    pose = np.eye(4)
    pose[2, 3] = 3.0
    return scene, rd.Camera.orthographic(0.65, 0.65, pose=pose, znear=0.1, zfar=10.0), light


def test_minified_normal_map_widens_the_highlight_by_toksvig():
    scene, camera, light = _scene()
    frame = rd.render(scene, camera, 16, 16, texture_filter="trilinear")
    inside = frame.triangle_id >= 0
    inside[[0, -1], :] = False  # the quad's border pixels read the map's clamped edge too
    inside[:, [0, -1]] = False
    assert inside.sum() > 40
    length = math.cos(THETA)
    f = length / (length + SHININESS * (1.0 - length))
    half = light + np.array([0.0, 0.0, 1.0])
    n_dot_h = half[2] / np.linalg.norm(half)
    expected = (0.1 + 0.3 * math.cos(LIGHT_ANGLE)
                + (1.0 + f * SHININESS) / (1.0 + SHININESS) * n_dot_h ** (f * SHININESS))
    got = frame.color[inside].astype(np.float64)
    # float32 texels: the averaged normal's length holds to ~1e-6, the exponent f p to ~1e-4
    np.testing.assert_allclose(got, expected, rtol=0, atol=2e-4)
    # The uncorrected highlight, exponent p at full height, would be this much dimmer:
    assert expected - (0.1 + 0.3 * math.cos(LIGHT_ANGLE) + n_dot_h ** SHININESS) > 0.03


def test_a_normal_map_whose_normals_agree_is_not_changed():
    # Every texel the same unit normal: filtered length 1, so exponent and peak stay as given.
    scene, camera, light = _scene()
    flat = np.broadcast_to(np.array([0.5, 0.5, 1.0], np.float32), (64, 64, 3)).copy()
    mesh, _ = scene.meshes[0]
    mesh.material.normal_texture = rd.Texture(flat, colorspace="linear")
    frame = rd.render(scene, camera, 16, 16, texture_filter="trilinear")
    inside = frame.triangle_id >= 0
    half = light + np.array([0.0, 0.0, 1.0])
    expected = 0.1 + 0.3 * math.cos(LIGHT_ANGLE) + (half[2] / np.linalg.norm(half)) ** SHININESS
    np.testing.assert_allclose(frame.color[inside].astype(np.float64), expected, rtol=0, atol=2e-5)
