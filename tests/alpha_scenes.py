"""Test scenes with material alpha share one kernel variant: `add_unseen_alpha_features` adds,
behind the camera and out of sight, a quad with every feature those tests draw (an RGBA
texture read bilinearly, a mask, a blend, vertex colours and a double-sided material), so that
every such scene compiles the same tile kernel (each distinct feature set costs seconds of
compiling on a cold cache). The quads come last, so the scene's own triangle ids stay."""
from __future__ import annotations

import numpy as np

import renderer as rd


def add_unseen_alpha_features(scene, z: float = 40.0):
    """Add the two quads to `scene` at z (behind a camera near the origin looking down -Z)."""
    rgba = np.full((2, 2, 4), 0.5, np.float32)
    rgba[0, 0, 3] = 0.0
    mask = rd.Material(diffuse_texture=rd.Texture(rgba, colorspace="linear", filter="bilinear"),
                       alpha_mode="mask", double_sided=True)
    blend = rd.Material(alpha=0.5, alpha_mode="blend")
    for material, x in ((mask, 0.0), (blend, 3.0)):
        scene.add(rd.Mesh([[x, 0, z], [x + 1, 0, z], [x + 1, 1, z], [x, 1, z]], [[0, 1, 2], [0, 2, 3]],
                          uvs=[[0, 0], [1, 0], [1, 1], [0, 1]], colors=np.full((4, 4), 0.5),
                          material=material))
    return scene
