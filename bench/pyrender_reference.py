"""Record pyrender 0.1.45's outputs for the scene of its own test_offscreen.py, as the
reference tests/test_pyrender_reference.py compares the facade (renderer.pyrender) against.

Run it with the REAL pyrender, in an environment of its own, since the project must not
depend on pyrender or OpenGL (and the test suite's `import pyrender` must stay the facade's):

    python -m venv /tmp/pyrender-venv && . /tmp/pyrender-venv/bin/activate
    pip install "numpy<2" pyrender==0.1.45 trimesh && pip install -U PyOpenGL  # 3.1.0 lacks OSMesa's
    apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6          # ... context attribs
    PYOPENGL_PLATFORM=egl EGL_PLATFORM=surfaceless python bench/pyrender_reference.py  # or osmesa

The recorded files come from EGL: that is pyrender's usual path (framebuffer objects, 4x MSAA);
through OSMesa pyrender 0.1.45 has no framebuffer objects, no MSAA and no RGBA output.

It writes tests/data/pyrender_reference/offscreen_{perspective,intrinsics}.npz, each with
`depth` (H, W) float32 (pyrender's linear depth, 0 background), `seg` (H, W) uint8 (the index
+ 1 of the mesh node seen in the SEG render, 0 background), `seg_depth` (the SEG render's
depth), `color` (H, W, 3) uint8 (the default render, for looking at; not compared) and
`info` (pyrender's version, the GL renderer string, PyOpenGL's platform).
"""
from __future__ import annotations

import os
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
OUT = os.path.join(ROOT, "tests", "data", "pyrender_reference")
WIDTH, HEIGHT = 640, 480


def main() -> None:
    sys.path.insert(0, os.path.join(ROOT, "tests", "pyrender_upstream"))
    import models  # the stand-in models and the test's scene, shared with the tests
    import pyrender

    if "renderer" in (getattr(pyrender, "__file__", "") or ""):
        raise SystemExit("this must run with the real pyrender, not renderer.pyrender")
    os.makedirs(OUT, exist_ok=True)
    with tempfile.TemporaryDirectory() as root:
        models.write_models(root)
        for camera in ("perspective", "intrinsics"):
            scene, nodes = models.offscreen_scene(pyrender, root, camera)
            r = pyrender.OffscreenRenderer(WIDTH, HEIGHT)
            color, depth = r.render(scene)
            seg_map = {node: (i + 1, 0, 0) for i, node in enumerate(nodes)}
            seg_color, seg_depth = r.render(scene, pyrender.RenderFlags.SEG, seg_map)
            from OpenGL.GL import GL_RENDERER, glGetString  # the context is still current

            r._platform.make_current()
            gl = glGetString(GL_RENDERER).decode()
            r.delete()
            info = f"pyrender {pyrender.__version__}; {gl}; PYOPENGL_PLATFORM={os.environ.get('PYOPENGL_PLATFORM')}"
            path = os.path.join(OUT, f"offscreen_{camera}.npz")
            np.savez_compressed(path, depth=depth.astype(np.float32), seg=seg_color[..., 0].astype(np.uint8),
                                seg_depth=seg_depth.astype(np.float32), color=color, info=np.array(info))
            print(f"{path}: {info}; {np.count_nonzero(depth)} depth pixels, "
                  f"{np.count_nonzero(seg_color[..., 0])} seg pixels")


if __name__ == "__main__":
    main()
