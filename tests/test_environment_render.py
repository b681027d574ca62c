"""Environment maps through the whole pipeline: the skybox behind the scene, and the mirror
reflection term of reflective materials (Material.reflectivity), against analytic directions."""
from __future__ import annotations

import math

import numpy as np
import pytest

import renderer as rd

SIZE = 32
FACE_COLOURS = np.array([[1, 0, 0], [0, 1, 1], [0, 1, 0], [1, 0, 1], [0, 0, 1], [1, 1, 0]],
                        np.float32) * 0.8  # +X, -X, +Y, -Y, +Z, -Z


def solid_cube():
    faces = [np.broadcast_to(c, (8, 8, 3)).copy() for c in FACE_COLOURS]
    return rd.Environment(faces, format="faces", colorspace="linear")


def mirror_scene(env, tilt_degrees=0.0, reflectivity=1.0, shading="phong"):
    """A mirror quad in front of the camera, its normal +Z tilted about X by tilt_degrees."""
    t = math.radians(tilt_degrees)
    c, s = math.cos(t), math.sin(t)
    # Tilting the normal towards +Y turns the quad about X.
    corners = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])
    rot = np.array([[1, 0, 0], [0, c, s], [0, -s, c]])
    vertices = corners @ rot.T + [0.0, 0.0, -3.0]
    normal = rot @ [0.0, 0.0, 1.0]
    scene = rd.Scene()
    scene.environment = env
    scene.add(rd.Mesh(vertices, [[0, 1, 2], [0, 2, 3]], normals=np.tile(normal, (4, 1)),
                      material=rd.Material(ambient=(0, 0, 0), diffuse=(0, 0, 0), specular=(0, 0, 0),
                                           reflectivity=reflectivity)))
    camera = rd.Camera(yfov=math.radians(20), znear=0.5, zfar=10)
    return scene, camera, normal


def test_constant_environment_is_the_background_everywhere():
    env = rd.Environment(np.full((16, 32, 3), 0.25, np.float32), format="latlong",
                         colorspace="linear", intensity=2.0)
    scene = rd.Scene(background=(1, 0, 0))
    scene.environment = env
    frame = rd.render(scene, rd.Camera(yfov=math.radians(90)), SIZE, SIZE)
    np.testing.assert_allclose(frame.color, 0.5, rtol=0, atol=1e-6)
    assert (frame.triangle_id == -1).all() and (frame.normal == 0).all()


@pytest.mark.parametrize("forward, face", [((0, 0, -1), 5), ((1, 0, 0), 0), ((0, 0, 1), 4),
                                           ((-1, 0, 0), 1), ((0, 1, 0), 2), ((0, -1, 0), 3)])
def test_skybox_centre_pixel_sees_the_face_ahead(forward, face):
    up = (0, 0, 1) if abs(forward[1]) == 1 else (0, 1, 0)
    camera = rd.Camera.look_at((0, 0, 0), forward, up, yfov=math.radians(30))
    scene = rd.Scene()
    scene.environment = solid_cube()
    frame = rd.render(scene, camera, SIZE, SIZE)
    np.testing.assert_allclose(frame.color[SIZE // 2, SIZE // 2], FACE_COLOURS[face], atol=1e-6)


@pytest.mark.parametrize("tilt, face", [(0.0, 4), (45.0, 2), (-45.0, 3)])
def test_mirror_reflects_the_face_the_analytic_reflection_points_at(tilt, face):
    # v = +Z towards the eye; r = 2 (n.v) n - v: +Z untilted, +Y at 45 degrees, -Y at -45.
    scene, camera, normal = mirror_scene(solid_cube(), tilt)
    frame = rd.render(scene, camera, SIZE, SIZE)
    v = np.array([0.0, 0.0, 1.0])
    r = 2 * (normal @ v) * normal - v
    assert np.argmax(np.abs(r)) == (face // 2)
    np.testing.assert_allclose(frame.color[SIZE // 2, SIZE // 2], FACE_COLOURS[face], atol=1e-5)


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_reflectivity_weights_the_reflection(shading):
    env = rd.Environment(np.full((16, 32, 3), 0.6, np.float32), format="latlong", colorspace="linear")
    scene, camera, _ = mirror_scene(env, reflectivity=0.25, shading=shading)
    frame = rd.render(scene, camera, SIZE, SIZE, shading=shading)
    drawn = frame.triangle_id >= 0
    assert drawn.any()
    np.testing.assert_allclose(frame.color[drawn], 0.15, rtol=0, atol=1e-6)


def test_without_environment_nothing_changes():
    scene, _, _ = mirror_scene(None)
    scene.background = np.array([0.1, 0.2, 0.3])
    frame = rd.render(scene, rd.Camera(yfov=math.radians(90)), SIZE, SIZE)
    background = frame.triangle_id < 0
    assert background.any() and (~background).any()
    np.testing.assert_allclose(frame.color[background], np.broadcast_to([0.1, 0.2, 0.3], (background.sum(), 3)),
                               atol=1e-7)
    np.testing.assert_array_equal(frame.color[~background], 0.0)  # reflectivity without environment
