"""The benchmark scenes: textured Spot, and Phong-shaded icospheres of 20k and 330k triangles,
plain or wrapped in a lat-long texture."""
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


def latlong_uvs(directions: np.ndarray) -> np.ndarray:
    """(n, 2) lat-long UVs of unit directions: u = 0.5 + atan2(x, z) / 2pi, v = 0.5 + asin(y) / pi.

    u = 0.5 faces +Z (the benchmark cameras look at the sphere from +Z, so the image centre faces
    them) and the seam u = 0 | 1 lies on the far side, at -Z; v = 1 is the top (+Y).
    """
    d = np.asarray(directions, np.float64)
    u = 0.5 + np.arctan2(d[:, 0], d[:, 2]) / (2.0 * math.pi)
    v = 0.5 + np.arcsin(np.clip(d[:, 1], -1.0, 1.0)) / math.pi
    return np.stack([u, v], axis=1)


def split_seam(vertices: np.ndarray, faces: np.ndarray, uvs: np.ndarray):
    """(vertices, faces, uvs) with the lat-long seam cut open: a face whose u values span more
    than half the texture crosses the seam, so its vertices with u < 0.5 are swapped for copies
    at u + 1 (the texture repeats, so u in [1, 1.5] reads the same texels). Without the cut such
    a face interpolates u across the whole texture backwards, and its huge UV derivatives pick
    the coarsest mip level: a smeared stripe. The triangle count does not change."""
    fu = uvs[faces, 0]
    crossing = (fu.max(axis=1) - fu.min(axis=1)) > 0.5
    low = crossing[:, None] & (fu < 0.5)
    src = np.unique(faces[low])
    new_index = np.full(len(vertices), -1, np.int64)
    new_index[src] = len(vertices) + np.arange(len(src))
    faces = faces.copy()
    faces[low] = new_index[faces[low]]
    return (np.vstack([vertices, vertices[src]]), faces,
            np.vstack([uvs, uvs[src] + np.array([1.0, 0.0])]))


SPOT_TEXTURE = ROOT / "scenes" / "spot" / "spot_texture.png"
# Texture repeats around (u) and pole to pole (v): one 90 x 90 degree patch per copy, so that the
# visible cap shows the texture's features (its centre is mostly plain) and minifies it towards
# the silhouette. Whole numbers keep the seam continuous.
SPHERE_TEXTURE_REPEATS = (4, 2)


def textured_sphere_scene(subdivisions: int):
    """sphere_scene's icosphere, light and camera with a trilinear-ready diffuse texture: Spot's
    1024 x 1024 sRGB texture (a PNG, so llvmpipe gets it as 8-bit sRGB as a GL application
    would) mapped by latlong_uvs, with the seam cut open (split_seam), and repeated
    SPHERE_TEXTURE_REPEATS times (wrap "repeat"). The pole
    vertices (0, +-1, 0) keep u = 0.5, so the fan of faces around each pole is pinched, as on
    any lat-long sphere; the camera at +Z sees neither the poles nor the seam, and both
    renderers get the same vertex data. kd is near white so that the texture, not a tint, sets
    the colour."""
    ico = trimesh.creation.icosphere(subdivisions=subdivisions)
    directions = np.asarray(ico.vertices, np.float64)
    vertices, faces, uvs = split_seam(directions, np.asarray(ico.faces, np.int64),
                                      latlong_uvs(directions))
    uvs = uvs * np.array(SPHERE_TEXTURE_REPEATS, np.float64)
    material = rd.Material(ambient=(0.1, 0.1, 0.1), diffuse=(0.9, 0.9, 0.9),
                           specular=(0.5, 0.5, 0.5), shininess=64,
                           diffuse_texture=rd.Texture(SPOT_TEXTURE))
    scene = rd.Scene(ambient=(0.2, 0.2, 0.2))
    scene.add(rd.Mesh(vertices, faces, normals=vertices, uvs=uvs, material=material))
    scene.add(rd.PointLight((3, 3, 4), (30, 30, 30)))
    camera = rd.Camera.look_at((0, 0, 3.0), (0, 0, 0), (0, 1, 0), yfov=math.radians(45),
                               znear=0.1, zfar=50)
    return scene, camera


SCENES = {
    "spot": lambda: spot_scene(True),
    "sphere20k": lambda: sphere_scene(5),
    "sphere330k": lambda: sphere_scene(7),
    "sphere20k_textured": lambda: textured_sphere_scene(5),
    "sphere330k_textured": lambda: textured_sphere_scene(7),
}


def checkerboard(size: int = 64, squares: int = 8) -> np.ndarray:
    """(size, size, 3) float32 linear checkerboard of squares x squares cells, 0.05 and 0.95."""
    cell = (np.arange(size) * squares) // size
    board = ((cell[:, None] + cell[None, :]) % 2).astype(np.float32)
    return np.repeat((0.05 + 0.9 * board)[:, :, None], 3, axis=2)


def colour_checker(width: int = 1024, height: int = 1024, cell: int = 32,
                   alpha: bool = False) -> np.ndarray:
    """(height, width, 3 or 4) float32 stored values in [0, 1] (row 0 at the top, as an image
    file): a checker of cell x cell texel squares in two colours, (0.95, 0.6, 0.2) and
    (0.05, 0.3, 0.7), and an alpha of 1 when `alpha`. The texture-format benchmarks store these
    values as 8-bit sRGB or linear codes, 16-bit codes or float32."""
    rows = (np.arange(height) // cell)[:, None]
    cols = (np.arange(width) // cell)[None, :]
    odd = ((rows + cols) % 2).astype(bool)
    image = np.where(odd[:, :, None], np.float32([0.95, 0.6, 0.2]), np.float32([0.05, 0.3, 0.7]))
    if alpha:
        image = np.concatenate([image, np.ones(image.shape[:2] + (1,), np.float32)], axis=2)
    return image.astype(np.float32)


def checker_sphere_scene(subdivisions: int, texture, repeats=(8, 8)):
    """textured_sphere_scene's icosphere, UVs (lat-long, seam cut), material, light and camera
    with `texture` (a renderer.Texture) in place of Spot's, repeated `repeats` times (u, v)."""
    base, camera = textured_sphere_scene(subdivisions)
    mesh, pose = base.meshes[0]
    uvs = mesh.uvs / np.array(SPHERE_TEXTURE_REPEATS, np.float64) * np.array(repeats, np.float64)
    material = mesh.material
    material.diffuse_texture = texture
    scene = rd.Scene(ambient=base.ambient)
    scene.add(rd.Mesh(mesh.vertices, mesh.faces, normals=mesh.normals, uvs=uvs, material=material),
              pose=pose)
    for light in base.lights:
        scene.add(light)
    return scene, camera


GRAZING_TILT_DEGREES = 80.0   # the central ray's angle from the plane's normal
GRAZING_PLANE_HALF = 200.0    # the plane spans [-half, half]^2 in x and z
GRAZING_UV_PERIOD = 1.0       # world units per texture repeat


def grazing_plane_scene(angle_degrees: float = GRAZING_TILT_DEGREES, texture=None):
    """A checkerboard ground plane (y = 0) seen from height 1 with the view axis
    `angle_degrees` from the plane's normal, lit head-on by a unit directional light with
    kd = 1 and nothing else, so that a pixel's colour is exactly its filtered texture value.
    uv = (x, -z) / GRAZING_UV_PERIOD (repeat). Returns (scene, camera)."""
    half = GRAZING_PLANE_HALF
    vertices = np.array([[-half, 0, half], [half, 0, half], [half, 0, -half], [-half, 0, -half]])
    uvs = np.stack([vertices[:, 0], -vertices[:, 2]], axis=1) / GRAZING_UV_PERIOD
    tex = texture if texture is not None else rd.Texture(checkerboard(), colorspace="linear")
    material = rd.Material(ambient=(0, 0, 0), diffuse=(1, 1, 1), specular=(0, 0, 0),
                           shininess=1, diffuse_texture=tex)
    scene = rd.Scene(ambient=(0, 0, 0), background=(0, 0, 0))
    scene.add(rd.Mesh(vertices, np.array([[0, 1, 2], [0, 2, 3]]),
                      normals=np.tile([0.0, 1.0, 0.0], (4, 1)), uvs=uvs, material=material))
    scene.add(rd.DirectionalLight(direction=(0, -1, 0), intensity=(1, 1, 1)))
    down = math.radians(90.0 - angle_degrees)
    eye = np.array([0.0, 1.0, 0.0])
    target = eye + np.array([0.0, -math.sin(down), -math.cos(down)])
    camera = rd.Camera.look_at(eye, target, (0, 1, 0), yfov=math.radians(45), znear=0.05,
                               zfar=1000)
    return scene, camera


SCENES["grazing"] = lambda: grazing_plane_scene()
