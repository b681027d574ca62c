"""The README's pictures: Spot in each shading frequency, the z-buffer against the painter's
algorithm, the AOV buffers, antialiasing, material alpha, files as exporters write them, and the texture filters (magnification on a zoomed texture,
minification on the grazing checkerboard beside its supersampled truth). Spot on a turntable (a GIF).
Writes them to bench/results/gallery/.

    python bench/gallery.py              # every picture
    python bench/gallery.py turntable    # only those named (the functions below)
"""
from __future__ import annotations

import math
import pathlib
import sys

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))

import renderer as rd  # noqa: E402
from renderer.image_output import write_depth_png, write_normal_png  # noqa: E402
from renderer.colorspace import linear_to_srgb  # noqa: E402
from scenes import GRAZING_PLANE_HALF, SPOT, grazing_plane_scene, spot_scene  # noqa: E402

OUT = HERE / "results" / "gallery"
SIZE = 360


def spot_frames():
    scene, _ = spot_scene(textured=True)
    camera = rd.Camera.look_at((0, 0.05, 2.9), (0, 0.05, 0), (0, 1, 0), yfov=math.radians(45),
                               znear=0.1, zfar=50)
    for shading in ("flat", "gouraud", "phong"):
        frame = rd.render(scene, camera, SIZE, SIZE, shading=shading)
        frame.save(OUT / f"spot_{shading}.png")
    write_depth_png(OUT / "spot_depth.png", frame.depth)
    write_normal_png(OUT / "spot_normal.png", frame.normal)


def painter_vs_zbuffer():
    """Two triangles that pierce each other: the z-buffer resolves the intersection per pixel;
    the painter's algorithm draws whole triangles in depth order and gets half of it wrong."""
    scene = rd.Scene(ambient=(1, 1, 1))
    red = rd.Material(ambient=(0.8, 0.1, 0.1), diffuse=(0, 0, 0), specular=(0, 0, 0))
    blue = rd.Material(ambient=(0.1, 0.2, 0.8), diffuse=(0, 0, 0), specular=(0, 0, 0))
    scene.add(rd.Mesh([[-1.2, -0.8, -4.0], [1.2, -0.8, -2.0], [0.0, 1.0, -3.0]], [[0, 1, 2]], material=red))
    scene.add(rd.Mesh([[-1.2, -0.6, -2.0], [1.2, -0.6, -4.0], [0.0, 0.9, -3.2]], [[0, 1, 2]], material=blue))
    camera = rd.Camera(yfov=math.radians(75), znear=0.1, zfar=10)
    for visibility in ("zbuffer", "painter"):
        rd.render(scene, camera, SIZE, SIZE, visibility=visibility, ssaa=2).save(OUT / f"visibility_{visibility}.png")


def magnification():
    """A 32 x 32 texel patch of Spot's texture (an eye) on a 360-pixel quad, 11 pixels a texel."""
    texture = rd.Texture(SPOT.parent / "spot_texture.png")
    u0, v0, n = 0.222, 0.272, 32 / texture.width
    scene = rd.Scene()
    material = rd.Material(ambient=(0, 0, 0), diffuse=(1, 1, 1), specular=(0, 0, 0),
                           diffuse_texture=texture)
    scene.add(rd.Mesh([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1]], [[0, 1, 2], [0, 2, 3]],
                      normals=[[0, 0, 1]] * 4,
                      uvs=[[u0, v0], [u0 + n, v0], [u0 + n, v0 + n], [u0, v0 + n]], material=material))
    scene.add(rd.DirectionalLight((0, 0, -1), (1, 1, 1)))
    camera = rd.Camera(yfov=math.radians(90), znear=0.5, zfar=2)
    for name in ("nearest", "bilinear", "bicubic"):
        rd.render(scene, camera, SIZE, SIZE, texture_filter=name).save(OUT / f"magnify_{name}.png")


def minification():
    """The grazing checkerboard (80 degrees) with each filter, and the 16 x 16 supersampled truth."""
    from texture_truth import plane_truth
    import imageio.v3 as iio

    scene, camera = grazing_plane_scene()
    for name in ("bilinear", "trilinear", "anisotropic", "ewa"):
        rd.render(scene, camera, SIZE, SIZE, texture_filter=name).save(OUT / f"grazing_{name}.png")
    half = GRAZING_PLANE_HALF
    truth, _ = plane_truth(camera, SIZE, SIZE, (0, 0, 0), (0, 1, 0), (0, 0, 0), (1, 0, 0),
                           (0, 0, -1), scene.meshes[0][0].material.diffuse_texture,
                           bounds=((-half, half), (-half, half)), k=16)
    iio.imwrite(OUT / "grazing_truth.png", np.round(linear_to_srgb(truth) * 255).astype(np.uint8))


def surface_detail():
    """The lecture notes' looks on Spot: Blinn-Phong without the texture, then bump mapped and
    displaced with scenes/spot/spot_rivets.png (the normals and the texture are above)."""
    camera = rd.Camera.look_at((0, 0.05, 2.9), (0, 0.05, 0), (0, 1, 0), yfov=math.radians(45),
                               znear=0.1, zfar=50)
    plain, _ = spot_scene(textured=False)
    rd.render(plain, camera, SIZE, SIZE).save(OUT / "spot_blinn_phong.png")
    rivets = rd.Texture(SPOT.parent / "spot_rivets.png", colorspace="linear")
    for name, fields in (("spot_bump.png", {"bump_texture": rivets, "bump_scale": 2.0}),
                         ("spot_displaced.png", {"displacement_texture": rivets,
                                                 "displacement_scale": 0.012})):
        scene, _ = spot_scene(textured=True)
        for mesh, _ in scene.meshes:
            for field, value in fields.items():
                setattr(mesh.material, field, value)
        rd.render(scene, camera, SIZE, SIZE).save(OUT / name)


def environment():
    """A mirror sphere and a half-reflective Spot over the HDR sky of scenes/sky/."""
    import trimesh

    sky = rd.Environment(HERE.parent / "scenes" / "sky" / "sky_latlong.hdr", format="latlong")
    ico = trimesh.creation.icosphere(subdivisions=5)
    scene = rd.Scene(ambient=(0.05, 0.05, 0.05))
    scene.environment = sky
    scene.add(rd.Mesh(ico.vertices, ico.faces, normals=ico.vertices,
                      material=rd.Material(ambient=(0, 0, 0), diffuse=(0.02, 0.02, 0.02),
                                           specular=(0, 0, 0), reflectivity=0.95)))
    camera = rd.Camera.look_at((0, 0.3, 3.2), (0, 0, 0), (0, 1, 0), yfov=math.radians(50),
                               znear=0.1, zfar=50)
    rd.render(scene, camera, SIZE, SIZE).save(OUT / "env_sphere.png")
    spot, camera = spot_scene(textured=True)
    spot.environment = sky
    for mesh, _ in spot.meshes:
        mesh.material.reflectivity = 0.3
    rd.render(spot, camera, SIZE, SIZE).save(OUT / "env_spot.png")


def antialiasing():
    """Spot's ear against the background at 4x zoom (a 90-pixel crop of a 360-pixel frame, each
    pixel drawn 4 x 4): no antialiasing, msaa=4, ssaa=4 with the tent, and the reference."""
    scene, _ = spot_scene(textured=True)
    camera = rd.Camera.look_at((0, 0.05, 2.9), (0, 0.05, 0), (0, 1, 0), yfov=math.radians(45),
                               znear=0.1, zfar=50)
    modes = {"none": {}, "msaa4": {"msaa": 4}, "ssaa4_tent": {"ssaa": 4, "ssaa_filter": "tent"},
             "reference": {"quality": "reference"}}
    for name, kwargs in modes.items():
        color = rd.render(scene, camera, SIZE, SIZE, aovs=(), **kwargs).color
        crop = np.repeat(np.repeat(color[40:130, 40:130], 4, axis=0), 4, axis=1)
        rd.Frame(crop.astype(np.float32), None, None, None).save(OUT / f"aa_{name}.png")


def real_files():
    """Files as exporters write them, drawn by the command line as a user would: a PLY scan with
    vertex colours, a binary STL part, a GLB with COLOR_0 (trimesh's exporters), an OBJ/MTL
    as Blender writes it (Ka 1 beside a texture), and Blender's files with material alpha."""
    import tempfile

    import imageio.v3 as iio
    import trimesh

    from renderer.cli import main as cli

    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        scan = trimesh.creation.icosphere(subdivisions=4)
        x, y, z = scan.vertices.T
        scan.vertices *= (1.0 + 0.12 * np.sin(4 * x) * np.sin(3 * y + 1) * np.sin(5 * z))[:, None]  # lumpy
        scan.visual.vertex_colors = np.c_[(scan.vertex_normals * 0.5 + 0.5) * 255,
                                          np.full(len(scan.vertices), 255)].astype(np.uint8)
        scan.export(tmp / "scan.ply")
        part = trimesh.creation.annulus(r_min=0.5, r_max=1.0, height=0.6, sections=64)
        part.export(tmp / "part.stl")
        box = trimesh.creation.box()
        box.visual.vertex_colors = np.c_[(box.vertices + 0.5) * 255, np.full(8, 255)].astype(np.uint8)
        box.export(tmp / "colors.glb")
        checker = np.kron(np.indices((8, 8)).sum(axis=0) % 2, np.ones((16, 16)))
        iio.imwrite(tmp / "checker.png", np.stack([checker * 190 + 40, checker * 120 + 40,
                                                   checker * 40 + 30], axis=2).astype(np.uint8))
        (tmp / "quad.mtl").write_text("# Blender 4.2.0 MTL File: 'None'\nnewmtl Material\nNs 250\n"
                                      "Ka 1.000000 1.000000 1.000000\nKd 0.800000 0.800000 0.800000\n"
                                      "Ks 0.500000 0.500000 0.500000\nKe 0 0 0\nNi 1.45\nd 1\nillum 2\n"
                                      "map_Kd checker.png\n")
        (tmp / "quad.obj").write_text("# Blender 4.2.0\nmtllib quad.mtl\no Plane\nv -1 0 1\nv 1 0 1\n"
                                      "v 1 0 -1\nv -1 0 -1\nvn 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                                      "usemtl Material\nf 1/1/1 2/2/1 3/3/1 4/4/1\n")
        for name, view in (("scan.ply", "30,20"), ("part.stl", "20,40"), ("colors.glb", "35,25"),
                           ("quad.obj", "0,45")):
            stem = name.replace(".", "_")
            code = cli(["render", str(tmp / name), "-o", str(OUT / f"file_{stem}.png"),
                        "--size", f"{SIZE // 2}x{SIZE // 2}", "--view", view])
            if code != 0:
                raise SystemExit(f"rendering {name} failed")
    # Material alpha as Blender 3.4's exporters wrote it (tests/data/blender_alpha/README.md).
    blender = HERE.parent / "tests" / "data" / "blender_alpha"
    for name in ("cutout.glb", "glass.glb", "leaf.obj"):
        code = cli(["render", str(blender / name), "-o", str(OUT / f"file_{name.replace('.', '_')}.png"),
                    "--size", f"{SIZE // 2}x{SIZE // 2}", "--view", "20,25"])
        if code != 0:
            raise SystemExit(f"rendering {name} failed")


def alpha():
    """Material alpha: Spot behind a pane of tinted glass (blend, alpha 0.35) and in front of a
    cut-out fence (mask: a texture whose alpha is a lattice), 4x MSAA."""
    scene, _ = spot_scene(textured=True)
    camera = rd.Camera.look_at((0, 0.05, 2.9), (0, 0.05, 0), (0, 1, 0), yfov=math.radians(45),
                               znear=0.1, zfar=50)
    uvs = [[0, 0], [1, 0], [1, 1], [0, 1]]
    lattice = np.ones((64, 64, 4), np.float32)
    lattice[..., :3] = (0.55, 0.35, 0.2)
    y, x = np.indices((64, 64))
    lattice[..., 3] = ((x % 16 < 3) | (y % 16 < 3)).astype(np.float32)  # bars, holes between
    fence = rd.Material(ambient=(0.02,) * 3, diffuse=(1, 1, 1), specular=(0.1,) * 3, shininess=20,
                        diffuse_texture=rd.Texture(lattice, colorspace="linear"), alpha_mode="mask",
                        double_sided=True)
    scene.add(rd.Mesh([[-1.6, -1.2, -0.9], [1.6, -1.2, -0.9], [1.6, 1.3, -0.9], [-1.6, 1.3, -0.9]],
                      [[0, 1, 2], [0, 2, 3]], uvs=[[0, 0], [4, 0], [4, 3], [0, 3]], material=fence))
    glass = rd.Material(ambient=(0.01,) * 3, diffuse=(0.15, 0.35, 0.6), specular=(1.0,) * 3,
                        shininess=200, alpha=0.35, alpha_mode="blend", double_sided=True)
    scene.add(rd.Mesh([[-0.05, -0.7, 0.9], [0.75, -0.7, 0.7], [0.75, 0.6, 0.7], [-0.05, 0.6, 0.9]],
                      [[0, 1, 2], [0, 2, 3]], uvs=uvs, material=glass))
    scene.background = np.array([0.55, 0.7, 0.85])
    rd.render(scene, camera, SIZE, SIZE, msaa=4).save(OUT / "alpha.png")


def turntable():
    """Spot on a turntable, drawn by the command line as the README's command does: 36 frames of
    200 x 200 at 20 degrees elevation, her face first (she faces -Z: azimuth 145), a GIF that
    loops forever at 30 frames a second."""
    from renderer.cli import main as cli

    code = cli(["turntable", str(SPOT), "-o", str(OUT / "spot_turntable.gif"), "--frames", "36",
                "--size", "200x200", "--elevation", "20", "--azimuth", "145"])
    if code != 0:
        raise SystemExit("rendering the turntable failed")


PICTURES = {f.__name__: f for f in (real_files, alpha, antialiasing, surface_detail, environment, spot_frames,
                                      painter_vs_zbuffer, magnification, minification, turntable)}


def main(names=()):
    """Write the pictures of the functions `names` (default: all of them)."""
    unknown = [n for n in names if n not in PICTURES]
    if unknown:
        raise SystemExit(f"unknown picture(s) {', '.join(unknown)}: choose from {', '.join(PICTURES)}")
    OUT.mkdir(parents=True, exist_ok=True)
    for name in names or PICTURES:
        PICTURES[name]()
    print(f"wrote {sorted(p.name for p in OUT.iterdir() if p.suffix in ('.png', '.gif'))}")


if __name__ == "__main__":
    main(sys.argv[1:])
