"""The render options' vocabularies, written once: the names that `renderer.render` accepts and
the command line offers, with the kernel codes of those the kernels read.

The codes are defined in renderer/kernels/layout.py, which imports nothing heavy, so the command
line can build its choices from here without importing Numba.
"""
from __future__ import annotations

from .kernels.layout import (AOV_ALPHA, AOV_DEPTH, AOV_ID, AOV_NORMAL, FILTER_ANISOTROPIC, FILTER_BICUBIC,
                             FILTER_BILINEAR, FILTER_EWA, FILTER_NEAREST, FILTER_TRILINEAR,
                             SHADE_FLAT, SHADE_GOURAUD, SHADE_PHONG)

# Shading frequency: name -> kernel SHADE_* code.
SHADINGS = {"flat": SHADE_FLAT, "gouraud": SHADE_GOURAUD, "phong": SHADE_PHONG}

# Texture filters: name -> kernel FILTER_* code. Bicubic reads the base level only; trilinear,
# anisotropic and EWA read the mip pyramid.
TEXTURE_FILTERS = {"nearest": FILTER_NEAREST, "bilinear": FILTER_BILINEAR,
                   "bicubic": FILTER_BICUBIC, "trilinear": FILTER_TRILINEAR,
                   "anisotropic": FILTER_ANISOTROPIC, "ewa": FILTER_EWA}

VISIBILITIES = ("zbuffer", "painter")
CULLS = ("none", "back")
QUALITIES = ("fast", "reference")
SSAA_FILTERS = ("box", "tent")

# MSAA sample positions: the standard Direct3D / Vulkan patterns, in 1/16 pixel from the
# centre (x right, y down), by sample count.
MSAA_PATTERNS = {
    1: ((0, 0),),
    2: ((4, 4), (-4, -4)),
    4: ((-2, -6), (6, -2), (-6, 2), (2, 6)),
    8: ((1, -3), (-1, 3), (5, 1), (-3, -5), (-5, 5), (-7, -1), (3, 7), (7, -7)),
}
MSAA_COUNTS = tuple(MSAA_PATTERNS)

# The buffers a frame can carry beside colour: library name -> kernel AOV_* bit. Instance ids and
# labels are looked up from the triangle ids, so they are exact wherever those are.
AOVS = {"depth": AOV_DEPTH, "normal": AOV_NORMAL, "triangle_id": AOV_ID, "instance": AOV_ID,
        "label": AOV_ID, "alpha": AOV_ALPHA}
DEFAULT_AOVS = ("depth", "normal", "triangle_id")

# The command line's shorter AOV names (`--aov depth,normal,id`, files OUT.id.npy) -> the
# library's.
CLI_AOVS = {"depth": "depth", "normal": "normal", "id": "triangle_id", "instance": "instance",
            "label": "label"}
