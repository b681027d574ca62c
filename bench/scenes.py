"""The benchmark scenes: textured Spot, and Phong-shaded icospheres of 20k and 330k triangles."""
from __future__ import annotations

import math
import pathlib

import numpy as np
import trimesh

import renderer as rd

ROOT = pathlib.Path(__file__).resolve().parent.parent
SPOT = ROOT / "scenes" / "spot" / "spot.obj"


def rotation_y(degrees: float) -> np.ndarray:
    """(4, 4) float64 rotation about +Y."""
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    pose = np.eye(4)
    pose[0, 0], pose[0, 2], pose[2, 0], pose[2, 2] = c, s, -s, c
    return pose


def spot_scene(textured: bool = True):
    """Spot turned 140 degrees about +Y under two point lights (the classic Spot exercise)."""
    loaded = rd.Scene.load(SPOT)
    scene = rd.Scene(ambient=(10, 10, 10))
    for mesh, pose in loaded.meshes:
        if not textured:
            mesh = rd.Mesh(mesh.vertices, mesh.faces, normals=mesh.normals, uvs=None,
                           material=rd.Material(ambient=(0.005,) * 3, diffuse=(0.58, 0.47, 0.36),
                                                specular=(0.7937,) * 3, shininess=150))
        scene.add(mesh, pose=rotation_y(140) @ pose)
    scene.add(rd.PointLight((20, 20, 20), (500, 500, 500)))
    scene.add(rd.PointLight((-20, 20, 0), (500, 500, 500)))
    camera = rd.Camera.look_at((0, 0, 2.5), (0, 0, 0), (0, 1, 0), yfov=math.radians(45),
                               znear=0.1, zfar=50)
    return scene, camera


def sphere_scene(subdivisions: int):
    """An icosphere (20 * 4^subdivisions triangles: 5 -> 20,480, 7 -> 327,680) with its exact
    sphere normals, filling most of a 1080p frame, lit by one point light."""
    ico = trimesh.creation.icosphere(subdivisions=subdivisions)
    scene = rd.Scene(ambient=(0.2, 0.2, 0.2))
    scene.add(rd.Mesh(ico.vertices, ico.faces, normals=ico.vertices,
                      material=rd.Material(ambient=(0.1, 0.1, 0.1), diffuse=(0.8, 0.3, 0.2),
                                           specular=(0.5, 0.5, 0.5), shininess=64)))
    scene.add(rd.PointLight((3, 3, 4), (30, 30, 30)))
    camera = rd.Camera.look_at((0, 0, 3.0), (0, 0, 0), (0, 1, 0), yfov=math.radians(45),
                               znear=0.1, zfar=50)
    return scene, camera


SCENES = {
    "spot": lambda: spot_scene(True),
    "sphere20k": lambda: sphere_scene(5),
    "sphere330k": lambda: sphere_scene(7),
}
