"""The fixed scene set of the time-against-error benchmark (bench/accuracy.py): three scenes of
bench/scenes.py (textured Spot, the grazing checkerboard, the 330k-triangle sphere) and two built
here, a plane under a fine procedural normal map and a mirror sphere in a cube map with a skybox.

`ACCURACY_SCENES` maps each name to a builder returning (scene, camera), in the order the
benchmark reports them.
"""
from __future__ import annotations

import functools
import math

import numpy as np

import renderer as rd
from scenes import SCENES
from surface_detail import SKY, cube_from_latlong, sphere_scene as surface_sphere_scene

# The bumpy plane: an egg-crate height field h = sin(2 pi f u) sin(2 pi f v) over the texture,
# BUMPS_PER_TEXTURE periods on a side (a whole number, so that the map tiles under "repeat"),
# sampled at NORMAL_MAP_SIZE texels on a side (16 texels per period: smooth in magnification).
NORMAL_MAP_SIZE = 512
BUMPS_PER_TEXTURE = 32
BUMP_SLOPE = 0.7            # the largest slope of the surface, |grad h| in world units (35 degrees)
PLANE_UV_PERIOD = 1.0       # world units per texture repeat: one bump every 1/32 unit
PLANE_HALF = 40.0           # large enough that the plane fills the frame (no silhouette)
PLANE_TILT_DEGREES = 62.0   # the view axis' angle from the plane's normal


def egg_crate_normal_map(size: int = NORMAL_MAP_SIZE, bumps: int = BUMPS_PER_TEXTURE,
                         slope: float = BUMP_SLOPE) -> np.ndarray:
    """(size, size, 3) float32 tangent-space normal map, encoded (n + 1) / 2, of the height field
    h(u, v) = a sin(2 pi f u) sin(2 pi f v) with f = bumps per texture and a chosen so that the
    largest gradient magnitude in tangent space is `slope`; n = normalize(-dh/du, -dh/dv, 1).
    Row 0 is the top of the image (v = 1), as rd.Texture takes image arrays; the normals are
    analytic at the texel centres, so the map has no finite-difference error of its own."""
    centres = (np.arange(size) + 0.5) / size
    phase_u = 2 * math.pi * bumps * centres[None, :]            # columns: u grows to the right
    phase_v = 2 * math.pi * bumps * (1.0 - centres)[:, None]    # rows: v = 1 at the top
    # grad h = (s cos(pu) sin(pv), s sin(pu) cos(pv)): its magnitude peaks at s on the axes.
    dh_du = slope * np.cos(phase_u) * np.sin(phase_v)
    dh_dv = slope * np.sin(phase_u) * np.cos(phase_v)
    n = np.stack([-dh_du, -dh_dv, np.ones_like(dh_du)], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return ((n + 1.0) / 2.0).astype(np.float32)


def normal_plane_scene(angle_degrees: float = PLANE_TILT_DEGREES):
    """A grey, glossy ground plane (y = 0) under egg_crate_normal_map, seen from height 1 with the
    view axis `angle_degrees` from the plane's normal, so that the bumps go from about 20 pixels
    a period at the bottom of a 1080p frame to several periods per pixel at the top: the normal
    map is magnified, minified and anisotropically minified in one frame. A point light ahead of
    the camera puts its mirror highlight in the upper middle of the frame, where the bumps are
    smallest (specular aliasing); a weak directional light shows the bumps' diffuse shading.
    uv = (x, -z) / PLANE_UV_PERIOD, so the generated tangents are T = +X, B = -Z. The plane
    fills the frame: every pixel is shading and filtering error, none is edge aliasing.
    Returns (scene, camera)."""
    half = PLANE_HALF
    vertices = np.array([[-half, 0, half], [half, 0, half], [half, 0, -half], [-half, 0, -half]])
    uvs = np.stack([vertices[:, 0], -vertices[:, 2]], axis=1) / PLANE_UV_PERIOD
    normal_map = rd.Texture(egg_crate_normal_map(), colorspace="linear")
    material = rd.Material(ambient=(0.02, 0.02, 0.02), diffuse=(0.2, 0.2, 0.23),
                           specular=(0.8, 0.8, 0.8), shininess=60, normal_texture=normal_map)
    scene = rd.Scene(ambient=(1, 1, 1), background=(0, 0, 0))
    scene.add(rd.Mesh(vertices, np.array([[0, 1, 2], [0, 2, 3]]),
                      normals=np.tile([0.0, 1.0, 0.0], (4, 1)), uvs=uvs, material=material))
    # High and far, so that its r^2 fall-off stays gentle across the frame; its mirror point
    # from the eye (0, 1, 0) lies at z = -14 / 7 = -2, 63 degrees from the plane's normal: just
    # above the frame's centre.
    scene.add(rd.PointLight((0.0, 6.0, -14.0), (150, 150, 150)))
    scene.add(rd.DirectionalLight(direction=(-0.4, -1.0, 0.3), intensity=(0.6, 0.6, 0.6)))
    down = math.radians(90.0 - angle_degrees)
    eye = np.array([0.0, 1.0, 0.0])
    target = eye + np.array([0.0, -math.sin(down), -math.cos(down)])
    camera = rd.Camera.look_at(eye, target, (0, 1, 0), yfov=math.radians(45), znear=0.05,
                               zfar=200)
    return scene, camera


@functools.lru_cache(maxsize=1)
def sky_cube_map() -> rd.Environment:
    """bench/surface_detail.py's cube map: six 256 x 256 faces resampled from the lat-long sky
    (built once per process)."""
    return cube_from_latlong(rd.Environment(SKY, format="latlong"))


def mirror_sphere_scene():
    """bench/surface_detail.py's reflective sphere: a 20k-triangle icosphere with reflectivity
    0.8 in sky_cube_map(), which is also drawn as the skybox behind it. Returns (scene, camera)."""
    return surface_sphere_scene(True, sky_cube_map())


ACCURACY_SCENES = {
    "spot": SCENES["spot"],
    "grazing": SCENES["grazing"],
    "normal_plane": normal_plane_scene,
    "sphere330k": SCENES["sphere330k"],
    "mirror_sphere": mirror_sphere_scene,
}
