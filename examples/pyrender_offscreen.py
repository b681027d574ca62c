"""Spot, rendered offscreen by pyrender: a plain pyrender 0.1.45 script, unchanged for this
renderer. It writes the colour image to OUT (default pyrender_offscreen.png, in the current
folder) and the depth beside it (OUT's name with .depth.npy), SIZE x SIZE pixels (default 512).

    python examples/pyrender_offscreen.py [OUT] [SIZE]                      # pyrender, OpenGL
    python -m renderer.pyrender examples/pyrender_offscreen.py [OUT] [SIZE]  # this renderer
"""
import os
import sys

import numpy as np
import pyrender
import trimesh
from PIL import Image

HERE = os.path.dirname(os.path.abspath(__file__))
out = sys.argv[1] if len(sys.argv) > 1 else "pyrender_offscreen.png"
size = int(sys.argv[2]) if len(sys.argv) > 2 else 512


def look_at(eye, target, up=(0.0, 1.0, 0.0)):
    """Camera-to-world pose of a camera at eye looking at target (OpenGL: it looks down -Z)."""
    eye, target, up = (np.asarray(v, float) for v in (eye, target, up))
    z = eye - target
    z /= np.linalg.norm(z)
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    pose[:3, 3] = eye
    return pose


spot = trimesh.load(os.path.join(HERE, "..", "scenes", "spot", "spot.obj"), force="mesh")
scene = pyrender.Scene(ambient_light=[0.1, 0.1, 0.1], bg_color=[0.0, 0.0, 0.0])
scene.add(pyrender.Mesh.from_trimesh(spot))
pose = look_at(eye=(1.4, 0.9, -2.0), target=(0.0, 0.1, 0.0))  # Spot faces -Z
scene.add(pyrender.PerspectiveCamera(yfov=np.pi / 4), pose=pose)
scene.add(pyrender.DirectionalLight(color=np.ones(3), intensity=3.0), pose=pose)

renderer = pyrender.OffscreenRenderer(size, size)
color, depth = renderer.render(scene)
renderer.delete()

Image.fromarray(color).save(out)
np.save(os.path.splitext(out)[0] + ".depth.npy", depth)
print(f"{out}: {color.shape[1]}x{color.shape[0]}, Spot covers {np.count_nonzero(depth)} pixels")
