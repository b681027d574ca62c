"""The ambient convention for files (docs/conventions.md, "Ambient light from files"): an OBJ
exported by Blender says Ka 1 beside its texture, and the command line must still show the
texture rather than a white surface. The formula stays exact when the user sets Ia."""
from __future__ import annotations

import imageio.v3 as iio
import numpy as np

from renderer import cli
from renderer.cli import main

# What Blender 4's OBJ exporter writes for a Principled BSDF with an image texture.
BLENDER_MTL = """# Blender 4.2.0 MTL File: 'None'
# www.blender.org

newmtl Material
Ns 250.000000
Ka 1.000000 1.000000 1.000000
Kd 0.800000 0.800000 0.800000
Ks 0.500000 0.500000 0.500000
Ke 0.000000 0.000000 0.000000
Ni 1.450000
d 1.000000
illum 2
map_Kd checker.png
"""
BLENDER_OBJ = """# Blender 4.2.0
# www.blender.org
mtllib quad.mtl
o Plane
v -1.000000 -1.000000 0.000000
v 1.000000 -1.000000 0.000000
v 1.000000 1.000000 0.000000
v -1.000000 1.000000 0.000000
vn -0.0000 -0.0000 1.0000
vt 0.000000 0.000000
vt 1.000000 0.000000
vt 1.000000 1.000000
vt 0.000000 1.000000
s 0
usemtl Material
f 1/1/1 2/2/1 3/3/1 4/4/1
"""


def _write(tmp_path):
    checker = np.kron((np.indices((4, 4)).sum(axis=0) % 2), np.ones((8, 8))).astype(np.uint8)
    rgb = np.stack([checker * 200 + 30, checker * 120 + 20, checker * 40 + 10], axis=2).astype(np.uint8)
    iio.imwrite(tmp_path / "checker.png", rgb)
    (tmp_path / "quad.mtl").write_text(BLENDER_MTL)
    (tmp_path / "quad.obj").write_text(BLENDER_OBJ)
    return tmp_path / "quad.obj"


def _render(path, out, *extra):
    assert main(["render", str(path), "-o", str(out), "--size", "64x64", "--eye", "0,0,3",
                 "--target", "0,0,0", *extra]) == 0
    return iio.imread(out).astype(int)


def test_blender_obj_shows_its_texture(tmp_path):
    img = _render(_write(tmp_path), tmp_path / "q.png")
    quad = img[16:48, 16:48].reshape(-1, 3)
    white = np.all(quad >= 250, axis=1).mean()
    assert white < 0.05  # not flat white (at most a highlight)
    # The checker's dark and bright squares stay apart: the texture is what one sees.
    red = quad[:, 0]
    assert np.percentile(red, 90) - np.percentile(red, 10) > 80


def test_user_ambient_is_exact(tmp_path):
    """With --ambient given and the light turned off, every quad pixel is ka Ia exactly (sRGB-
    encoded): Ka 1 x Ia 0.25, whatever the convention for the default."""
    img = _render(_write(tmp_path), tmp_path / "a.png", "--ambient", "0.25",
                  "--light", "dir:0,0,-1:0,0,0")
    want = round(255 * (1.055 * 0.25 ** (1 / 2.4) - 0.055))
    assert np.all(img[16:48, 16:48] == want)
    assert cli.DEFAULT_AMBIENT < 0.25  # the default is the small one
