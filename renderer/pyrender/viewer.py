"""pyrender's interactive `Viewer` needs a window and OpenGL, which this renderer does without:
making one raises one clear error that names the offscreen path instead."""
from __future__ import annotations


class ViewerUnavailableError(RuntimeError):
    """renderer.pyrender has no interactive viewer."""


MESSAGE = ("renderer.pyrender has no interactive Viewer (it would need a window and OpenGL). "
           "Render offscreen instead: r = pyrender.OffscreenRenderer(width, height); "
           "color, depth = r.render(scene); then save or show `color` (an (H, W, 3) uint8 array).")


class Viewer:
    """Raises ViewerUnavailableError on construction (see MESSAGE)."""

    def __init__(self, *args, **kwargs):
        raise ViewerUnavailableError(MESSAGE)
