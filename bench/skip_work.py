"""What a frame does not pay for: each piece of work skipped beside the same scene doing it, at
1920x1080, 2 threads, colour only unless the row is about AOVs. Writes bench/results/skip_work.md.

    python bench/skip_work.py [--frames N] [--threads T]

Rows (skips | does): textures (Spot without | with its texture), tangent frames (Spot | Spot with a
normal map), environment (sphere | sphere with a cube-map skybox and reflections), specular
(sphere with ks = 0 | ks > 0), lights (1 | 4 point lights), AOV buffers (colour only | colour,
depth, normal, id), empty tiles (a sphere 1/20 of the frame's width | the frame's full sphere),
back faces (cull back | none, 330k sphere), off-screen triangles (the 20k sphere with the 330k
sphere behind the camera | in view), hierarchical z (on | off, 24 camera-facing layers drawn
nearest first). Frames of each pair alternate in turns of
three, so that a noisy machine affects both alike.
"""
from __future__ import annotations

import argparse
import math
import os
import pathlib
import statistics
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import renderer as rd  # noqa: E402
from scenes import sphere_scene, spot_scene  # noqa: E402
from surface_detail import (RIVETS, SKY, cube_from_latlong,  # noqa: E402
                            normal_map_from_heights)

WIDTH, HEIGHT = 1920, 1080
TURN = 3


def spot_with_normal_map():
    scene, camera = spot_scene(True)
    normal = normal_map_from_heights(rd.Texture(RIVETS, colorspace="linear"))
    for mesh, _ in scene.meshes:
        mesh.material.normal_texture = normal
    return scene, camera


def sphere_with(specular=True, lights=1, environment=False, subdivisions=5):
    scene, camera = sphere_scene(subdivisions)
    if not specular:
        for mesh, _ in scene.meshes:
            mesh.material.specular = np.zeros(3)
    for k in range(1, lights):
        angle = 2 * math.pi * k / lights
        scene.add(rd.PointLight((4 * math.cos(angle), 3, 4 * math.sin(angle)), (10, 10, 10)))
    if environment:
        scene.environment = cube_from_latlong(rd.Environment(SKY, format="latlong"))
        for mesh, _ in scene.meshes:
            mesh.material.reflectivity = 0.5
    return scene, camera


def small_sphere():
    """The 20k sphere seen from far: about 1/20 of the frame's width, most tiles empty."""
    scene, _ = sphere_scene(5)
    camera = rd.Camera.look_at((0, 0, 60.0), (0, 0, 0), (0, 1, 0), yfov=math.radians(45),
                               znear=0.1, zfar=100)
    return scene, camera


def with_big_sphere(on_screen: bool):
    """The 20k sphere and the 330k sphere beside it: in view (behind the small one, larger), or
    moved behind the camera, where every one of its triangles fails the frustum test."""
    scene, camera = sphere_scene(5)
    big, _ = sphere_scene(7)
    pose = np.eye(4)
    pose[:3, 3] = (0.0, 0.0, -3.0) if on_screen else (0.0, 0.0, 10.0)
    pose[:3, :3] *= 2.0
    for mesh, _ in big.meshes:
        scene.add(mesh, pose=pose)
    return scene, camera


def layers(n_layers=24, cells=32):
    """n_layers camera-facing grids (2 cells^2 triangles each) filling the view, nearest first."""
    scene = rd.Scene(ambient=(0.3, 0.3, 0.3), background=(0, 0, 0))
    g = np.linspace(-1.0, 1.0, cells + 1)
    X, Y = np.meshgrid(g, g)
    i = np.arange(cells)
    a = (i[:, None] * (cells + 1) + i[None, :]).ravel()
    faces = np.concatenate([np.stack([a, a + 1, a + cells + 2], 1),
                            np.stack([a, a + cells + 2, a + cells + 1], 1)])
    for k in range(n_layers):
        d = 2.0 + k
        verts = np.stack([X.ravel() * 1.2 * d, Y.ravel() * 0.7 * d, np.full(X.size, -d)], 1)
        mat = rd.Material(ambient=(1, 1, 1), diffuse=(0.5, 0.4 + 0.02 * k, 0.3),
                          specular=(0.3, 0.3, 0.3), shininess=20)
        scene.add(rd.Mesh(verts, faces, normals=np.tile([0.0, 0.0, 1.0], (len(verts), 1)),
                          material=mat))
    scene.add(rd.PointLight((0, 1, 0), (5, 5, 5)))
    camera = rd.Camera(pose=np.eye(4), yfov=math.radians(45), znear=0.1, zfar=100)
    return scene, camera


# (row, what is skipped when off, (label, scene factory, render kwargs, before-frame hook) x 2)
ROWS = [
    ("textures", "no texture lookups or derivatives",
     ("no texture", lambda: spot_scene(False), {}, None),
     ("diffuse texture", lambda: spot_scene(True), {}, None)),
    ("tangent frames", "no tangents packed or interpolated, no map lookups",
     ("textured", lambda: spot_scene(True), {}, None),
     ("+ normal map", spot_with_normal_map, {}, None)),
    ("environment", "no skybox or reflection lookups",
     ("no environment", lambda: sphere_with(), {}, None),
     ("cube skybox + reflections", lambda: sphere_with(environment=True), {}, None)),
    ("specular", "no view or half vectors, no powers",
     ("ks = 0", lambda: sphere_with(specular=False), {}, None),
     ("ks = 0.5", lambda: sphere_with(), {}, None)),
    ("lights", "the light loop runs over the lights present only",
     ("1 light", lambda: sphere_with(lights=1), {}, None),
     ("4 lights", lambda: sphere_with(lights=4), {}, None)),
    ("AOV buffers", "depth, normal and id buffers not written",
     ("colour only", lambda: sphere_with(), {"aovs": ()}, None),
     ("+ depth, normal, id", lambda: sphere_with(), {"aovs": ("depth", "normal", "triangle_id")}, None)),
    ("empty tiles", "tiles without triangles: no raster or shading, background fill only",
     ("small sphere", small_sphere, {}, None),
     ("full sphere", lambda: sphere_with(), {}, None)),
    ("back faces", "back-facing triangles dropped in setup, before binning",
     ("cull back", lambda: sphere_with(subdivisions=7), {"cull": "back"}, None),
     ("cull none", lambda: sphere_with(subdivisions=7), {"cull": "none"}, None)),
    ("off-screen triangles", "triangles outside the frustum dropped in clip, before setup and binning",
     ("20k sphere + 330k sphere behind the camera", lambda: with_big_sphere(False), {}, None),
     ("20k sphere + 330k sphere in view", lambda: with_big_sphere(True), {}, None)),
    ("hierarchical z", "triangles hidden behind a covered tile's depth bound skipped whole",
     ("hi-z on", layers, {"hierarchical_z": True}, None),
     ("hi-z off", layers, {"hierarchical_z": False}, None)),
]


def time_pair(sides, frames, threads):
    """Median and min ms and the fastest frame's stats of each side, alternating in turns."""
    built = []
    for label, factory, kwargs, hook in sides:
        scene, camera = factory()
        kw = dict({"aovs": ()}, **kwargs)
        if hook:
            hook()
        rd.render(scene, camera, WIDTH, HEIGHT, threads=threads, **kw)  # warm-up (and pyramids)
        built.append((label, scene, camera, kw, hook, []))
    best = {}
    for _ in range(0, frames, TURN):
        for label, scene, camera, kw, hook, times in built:
            if hook:
                hook()
            for _ in range(TURN):
                t0 = time.perf_counter()
                frame = rd.render(scene, camera, WIDTH, HEIGHT, threads=threads, **kw)
                times.append(time.perf_counter() - t0)
                if times[-1] == min(times):
                    best[label] = frame.stats
                del frame
    return [(label, statistics.median(t) * 1e3, min(t) * 1e3, best[label])
            for label, _, _, _, _, t in built]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=15)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rows", nargs="*", help="a subset of the rows, by name")
    args = ap.parse_args()
    lines = ["# What a frame does not pay for", "",
             f"`python bench/skip_work.py --frames {args.frames} --threads {args.threads}`: "
             f"{WIDTH}x{HEIGHT}, {os.cpu_count()} cores, {args.threads} threads, colour only unless "
             "the row is about AOVs; median ms per frame over the frames after a warm-up, the "
             "minimum in brackets; the two sides of a row alternate in turns of three frames. "
             "Each row shows a frame that skips a piece of work beside one that does it: what "
             "the work costs when it is needed, and that a frame without it does not pay.", "",
             "| work | what is skipped | frame that skips it | ms | frame that does it | ms | triangles binned (skips / does) | hidden by hi-z (skips / does) |",
             "|---|---|---|---|---|---|---|---|"]
    for name, skipped, off, on in ROWS:
        if args.rows and name not in args.rows:
            continue
        (l0, m0, n0, s0), (l1, m1, n1, s1) = time_pair((off, on), args.frames, args.threads)
        lines.append(f"| {name} | {skipped} | {l0} | {m0:.1f} [{n0:.1f}] | {l1} | {m1:.1f} [{n1:.1f}] | "
                     f"{s0['binned']:,} / {s1['binned']:,} | {s0['hidden_by_hiz']:,} / {s1['hidden_by_hiz']:,} |")
        print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / "skip_work.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
