"""pyrender's `OffscreenRenderer`: the object scripts render through. Here it needs no
OpenGL context (PYOPENGL_PLATFORM is not read) and every render is offscreen."""
from __future__ import annotations

from .constants import RenderFlags
from .renderer import Renderer


class OffscreenRenderer:
    """viewport_width, viewport_height: the image size in pixels; point_size: the side in
    pixels of the square drawn for each point of a point cloud (default 1)."""

    def __init__(self, viewport_width, viewport_height, point_size=1.0):
        self.viewport_width = viewport_width
        self.viewport_height = viewport_height
        self.point_size = point_size
        self._renderer = Renderer(self.viewport_width, self.viewport_height, self.point_size)

    viewport_width = property(lambda self: self._viewport_width,
                              lambda self, v: setattr(self, "_viewport_width", int(v)))
    viewport_height = property(lambda self: self._viewport_height,
                               lambda self, v: setattr(self, "_viewport_height", int(v)))
    point_size = property(lambda self: self._point_size,
                          lambda self, v: setattr(self, "_point_size", float(v)))

    def render(self, scene, flags=RenderFlags.NONE, seg_node_map=None):
        """Render `scene` from its main camera. Returns (color (H, W, 3) uint8, or (H, W, 4)
        with RenderFlags.RGBA; depth (H, W) float32 linear eye depth, 0 for background), or
        depth alone with RenderFlags.DEPTH_ONLY. seg_node_map: {Node: colour} for
        RenderFlags.SEG. See `renderer.pyrender.renderer` for what each flag draws."""
        if self._renderer is None:
            raise RuntimeError("this OffscreenRenderer was deleted; make a new one")
        r = self._renderer
        r.viewport_width, r.viewport_height = self.viewport_width, self.viewport_height
        r.point_size = self.point_size
        return r.render(scene, flags | RenderFlags.OFFSCREEN, seg_node_map)

    def delete(self):
        """Release the renderer (there is no GL context to free); render() then raises."""
        self._renderer = None
