"""The README's pictures: Spot in each shading frequency, the z-buffer against the painter's
algorithm, and the AOV buffers. Writes PNGs to bench/results/gallery/.

    python bench/gallery.py
"""
from __future__ import annotations

import math
import pathlib
import sys

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import renderer as rd  # noqa: E402
from renderer.image_output import write_depth_png, write_normal_png  # noqa: E402
from scenes import spot_scene  # noqa: E402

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


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    spot_frames()
    painter_vs_zbuffer()
    print(f"wrote {sorted(p.name for p in OUT.glob('*.png'))}")


if __name__ == "__main__":
    main()
