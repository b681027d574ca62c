"""The cost of each surface-detail and environment feature, beside plain Phong: Spot at
1920x1080 with a bump map, with a normal map, with displacement (tessellation timed apart), and
a reflective sphere in a cube map beside the same sphere without it. Writes
bench/results/surface_detail.md.

    python bench/surface_detail.py [--frames N] [--threads T]

The normal map is derived from Spot's height map (scenes/spot/spot_rivets.png) by central
differences; the cube map is the six faces of scenes/sky/sky_latlong.hdr resampled here.
"""
from __future__ import annotations

import argparse
import math
import pathlib
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import renderer as rd  # noqa: E402
from scenes import SPOT, spot_scene  # noqa: E402

WIDTH, HEIGHT = 1920, 1080
RIVETS = SPOT.parent / "spot_rivets.png"
SKY = ROOT / "scenes" / "sky" / "sky_latlong.hdr"


def normal_map_from_heights(texture: rd.Texture, strength: float = 4.0) -> rd.Texture:
    """A tangent-space normal map (linear RGB) from a height texture: n = normalize(-k dh/du,
    -k dh/dv, 1) by central differences in texels, encoded as (n + 1) / 2."""
    h = texture.texels[..., 0].astype(np.float64)
    du = 0.5 * (np.roll(h, -1, axis=1) - np.roll(h, 1, axis=1))
    dv = 0.5 * (np.roll(h, -1, axis=0) - np.roll(h, 1, axis=0))
    n = np.stack([-strength * du, -strength * dv, np.ones_like(h)], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return rd.Texture(((n + 1) / 2)[::-1].astype(np.float32), colorspace="linear")


def cube_from_latlong(env: rd.Environment, size: int = 256) -> rd.Environment:
    """Six faces (GL order) sampled from a lat-long environment, for the cube-map benchmark."""
    s = (np.arange(size) + 0.5) / size * 2 - 1
    sc, tc = np.meshgrid(s, s)  # tc grows down the face, as GL's t
    one = np.ones_like(sc)
    # (x, y, z) of each face's texels from the GL table (sc, tc, ma).
    dirs = [np.stack([one, -tc, -sc], -1), np.stack([-one, -tc, sc], -1),
            np.stack([sc, one, tc], -1), np.stack([sc, -one, -tc], -1),
            np.stack([sc, -tc, one], -1), np.stack([-sc, -tc, -one], -1)]
    faces = [env.sample(d.reshape(-1, 3)).reshape(size, size, 3).astype(np.float32) for d in dirs]
    return rd.Environment(faces, format="faces")


def sphere_scene(reflective: bool, env: rd.Environment):
    import trimesh

    ico = trimesh.creation.icosphere(subdivisions=5)
    scene = rd.Scene(ambient=(0.05, 0.05, 0.05))
    if reflective:
        scene.environment = env
    scene.add(rd.Mesh(ico.vertices, ico.faces, normals=ico.vertices,
                      material=rd.Material(diffuse=(0.2, 0.2, 0.2), specular=(0.5, 0.5, 0.5),
                                           shininess=64, reflectivity=0.8 if reflective else 0.0)))
    scene.add(rd.PointLight((3, 3, 4), (30, 30, 30)))
    camera = rd.Camera.look_at((0, 0, 3.0), (0, 0, 0), (0, 1, 0), yfov=math.radians(45),
                               znear=0.1, zfar=50)
    return scene, camera


def spot_with(**fields):
    scene, camera = spot_scene(textured=True)
    for mesh, _ in scene.meshes:
        for name, value in fields.items():
            setattr(mesh.material, name, value)
    return scene, camera


def timed(scene, camera, threads, frames):
    from renderer.displacement import displace

    tessellation = time.perf_counter()
    for mesh, _ in scene.meshes:
        displace(mesh)  # once per mesh and parameters (cached): timed apart
    tessellation = time.perf_counter() - tessellation
    first = time.perf_counter()
    frame = rd.render(scene, camera, WIDTH, HEIGHT, threads=threads)  # warm-up: caches, pyramids
    first = time.perf_counter() - first
    times = []
    for _ in range(frames):
        start = time.perf_counter()
        frame = rd.render(scene, camera, WIDTH, HEIGHT, threads=threads)
        times.append((time.perf_counter() - start) * 1e3)
    return np.array(times), frame, first, tessellation


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=15)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--out", default=str(HERE / "results" / "surface_detail.md"))
    args = parser.parse_args(argv)

    rivets = rd.Texture(RIVETS, colorspace="linear")
    sky = rd.Environment(SKY, format="latlong")
    cube = cube_from_latlong(sky)
    cases = [
        ("Spot, plain Phong (textured)", lambda: spot_with()),
        ("Spot + bump map", lambda: spot_with(bump_texture=rivets, bump_scale=2.0)),
        ("Spot + normal map", lambda: spot_with(normal_texture=normal_map_from_heights(rivets))),
        ("Spot + displacement", lambda: spot_with(displacement_texture=rivets, displacement_scale=0.01)),
        ("sphere 20k, plain Phong", lambda: sphere_scene(False, cube)),
        ("sphere 20k + cube-map reflection and skybox", lambda: sphere_scene(True, cube)),
    ]
    rows = []
    for label, make in cases:
        scene, camera = make()
        times, frame, first, tess = timed(scene, camera, args.threads, args.frames)
        rows.append((label, frame.stats.get("triangles", 0), times, first * 1e3, tess * 1e3))
        print(f"{label:45s} {np.median(times):7.1f} ms (min {times.min():.1f}), first frame "
              f"{first * 1e3:.0f} ms, {frame.stats.get('triangles')} triangles, tessellation {tess * 1e3:.0f} ms")
    lines = [
        "# Surface detail and environment maps: the cost of each feature",
        "",
        f"{WIDTH}x{HEIGHT}, Phong, {args.threads} threads, {args.frames} frames after a warm-up "
        "frame; ms per frame (median, min). The first frame includes one-off work: building mip "
        "pyramids and generating tangents. Tessellation and displacement run once per mesh and "
        "parameters, before the first frame, and are timed apart (cached afterwards).",
        "",
        f"Command: `python bench/surface_detail.py --frames {args.frames} --threads {args.threads}`",
        "",
        "| scene | triangles drawn | median ms | min ms | first frame ms | tessellation ms (once) |",
        "|---|---|---|---|---|---|",
    ]
    for label, tris, times, first, tess in rows:
        lines.append(f"| {label} | {tris:,} | {np.median(times):.1f} | {times.min():.1f} | {first:.0f} | "
                     f"{tess:.0f} |")
    pathlib.Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
