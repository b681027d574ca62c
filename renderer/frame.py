"""The frame buffers a render returns."""
from __future__ import annotations

import numpy as np

from .image_output import write_color_image


class Frame:
    """The result of `render`.

    color (H, W, 3) float32 linear; depth (H, W) float32 eye-space depth (-z_eye), 0 = background;
    normal (H, W, 3) float32 world-space shading normal, 0 = background; triangle_id (H, W) int32
    index into the scene's triangles in the order added, -1 = background; instance_id (H, W) int32
    index into scene.meshes, -1 = background; label (H, W) int32 the instance's scene.labels entry,
    0 = background; stats: per-stage seconds. The buffers a render was not asked for are None.
    """

    def __init__(self, color, depth, normal, triangle_id, stats=None, instance_id=None, label=None):
        self.color = color
        self.depth = depth
        self.normal = normal
        self.triangle_id = triangle_id
        self.instance_id = instance_id
        self.label = label
        self.stats = stats or {}

    @property
    def width(self) -> int:
        return self.color.shape[1]

    @property
    def height(self) -> int:
        return self.color.shape[0]

    def save(self, path, linear: bool = False) -> None:
        """Write `color` to a PNG or JPEG: sRGB-encoded, or linear values clipped to [0, 1]."""
        write_color_image(path, self.color, linear=linear)

    def _repr_png_(self) -> bytes:
        """PNG bytes of the image `save` writes (sRGB; RGBA when the frame has alpha), which
        Jupyter and IPython display inline (renderer/frame_display.py)."""
        from .frame_display import png_bytes

        return png_bytes(self)

    def show(self, aovs: bool = True):
        """A matplotlib Figure of `color` and, when `aovs`, of each buffer the frame has (depth
        with a colour bar, normal, ids); needs matplotlib (renderer/frame_display.py)."""
        from .frame_display import show

        return show(self, aovs=aovs)

    def __repr__(self):
        return f"Frame({self.width}x{self.height})"
