"""The frame buffers a render returns."""
from __future__ import annotations

import numpy as np

from .image_output import write_color_image, write_rgba_image


class Frame:
    """The result of `render`.

    color (H, W, 3) float32 linear, composited over the background; depth (H, W) float32
    eye-space depth (-z_eye), 0 = background; normal (H, W, 3) float32 world-space shading
    normal, 0 = background; triangle_id (H, W) int32 index into the scene's triangles in the
    order added, -1 = background; instance_id (H, W) int32 index into scene.meshes, -1 =
    background; label (H, W) int32 the instance's scene.labels entry, 0 = background; alpha
    (H, W) float32 coverage, the share of the pixel's samples that some triangle covers (0 or 1
    without antialiasing, antialiased under msaa and ssaa); background: what colour was
    composited over where alpha < 1, (3,) float32 or (H, W, 3) under an environment (frames
    with alpha only); stats: per-stage seconds. The buffers a render was not asked for are None.
    """

    def __init__(self, color, depth, normal, triangle_id, stats=None, instance_id=None, label=None,
                 alpha=None, background=None):
        self.color = color
        self.depth = depth
        self.normal = normal
        self.triangle_id = triangle_id
        self.instance_id = instance_id
        self.label = label
        self.alpha = alpha
        self.background = background
        self.stats = stats or {}

    @property
    def width(self) -> int:
        return self.color.shape[1]

    @property
    def height(self) -> int:
        return self.color.shape[0]

    def rgba(self) -> np.ndarray:
        """(H, W, 4) float32: linear straight (not premultiplied) colour and coverage alpha, with
        a transparent background: colour = (color - (1 - alpha) background) / alpha where
        alpha > 0, 0 where it is 0. Needs a frame rendered with "alpha" among its aovs."""
        if self.alpha is None:
            raise ValueError('this frame has no alpha: render it with "alpha" among the aovs')
        a = np.asarray(self.alpha, np.float64)[..., None]
        background = 0.0 if self.background is None else np.asarray(self.background, np.float64)
        premultiplied = np.asarray(self.color, np.float64) - (1.0 - a) * background
        with np.errstate(divide="ignore", invalid="ignore"):
            straight = np.where(a > 0.0, premultiplied / np.where(a > 0.0, a, 1.0), 0.0)
        out = np.empty((self.height, self.width, 4), np.float32)
        out[..., :3] = np.maximum(straight, 0.0)  # rounding can leave -1e-7 where a is small
        out[..., 3] = a[..., 0]
        return out

    def save(self, path, linear: bool = False, rgba: bool | None = None) -> None:
        """Write `color` to a PNG or JPEG: sRGB-encoded, or linear values clipped to [0, 1].
        rgba: write `rgba()` (a PNG with a transparent background) instead; by default, when
        the frame has alpha and the file is a PNG."""
        if rgba is None:
            rgba = self.alpha is not None and str(path).lower().endswith(".png")
        if rgba:
            write_rgba_image(path, self.rgba(), linear=linear)
        else:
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
