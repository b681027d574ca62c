"""`Renderer`: pyrender's render call (scene, flags, seg_node_map) -> (colour uint8, depth
float32) drawn by this renderer, with pyrender's output conventions:

- colour: (H, W, 3) uint8, or (H, W, 4) with RGBA; the shaded linear colour c written as
  round(255 clip(c)^(1/2.2)), pyrender's own encoding (its shader ends with pow(c, 1/2.2));
  FLAT colours are written without it, as pyrender's flat shader does; where nothing is drawn,
  the scene's bg_color as it is (black for SEG). Antialiased with 4 MSAA samples, as
  pyrender's framebuffer is (SEG and DEPTH_ONLY are not).
- depth: (H, W) float32 eye depth (distance along the view axis), 0 where nothing is drawn.
- SEG: each node of seg_node_map drawn in its colour (an int is grey), the others not at all;
  back faces culled, as pyrender always does for SEG and DEPTH_ONLY.
- RGBA alpha is coverage (the renderer's "alpha" AOV): the share of a pixel's MSAA samples some
  triangle covers, plus bg_color's alpha over the rest; the colour stays composited over bg_color,
  as pyrender's framebuffer resolves it. Material alpha (baseColorFactor[3], texture alpha) is not
  drawn.
"""
from __future__ import annotations

import numpy as np

from .camera import renderer_camera
from .constants import UNDRAWN_FLAGS, RenderFlags
from .convert import Options, frame_scene
from .utils import warn_once

GAMMA = 2.2   # pyrender's output curve, c^(1/2.2), not the sRGB curve
MSAA = 4      # pyrender's multisampled framebuffer has 4 samples


def encode(linear: np.ndarray, gamma: bool = True) -> np.ndarray:
    """(H, W, C) linear float -> uint8: clip to [0, 1], c^(1/2.2) when gamma, round."""
    c = np.clip(np.asarray(linear, np.float64), 0.0, 1.0)
    if gamma:
        c = c ** (1.0 / GAMMA)
    return np.rint(c * 255.0).astype(np.uint8)


def seg_color(value) -> np.ndarray:
    """(3,) uint8 of a seg_node_map value: a (3,) colour in 0..255, or one number for grey."""
    if not isinstance(value, (list, tuple, np.ndarray)):
        value = np.repeat(value, 3)
    value = np.asanyarray(value, np.float64).reshape(-1)[:3] / 255.0
    return np.rint(np.clip(value, 0.0, 1.0) * 255.0).astype(np.uint8)


def _warn_undrawn(flags: int) -> None:
    for bit, name in UNDRAWN_FLAGS.items():
        if flags & bit:
            warn_once(f"flag-{bit}", f"renderer.pyrender: RenderFlags.{name} is not drawn by "
                                     f"this renderer; the image is rendered without it")


class Renderer:
    """Draws pyrender scenes into viewport_width x viewport_height images; point_size: the
    side in pixels of the square each point of a point cloud is drawn as."""

    def __init__(self, viewport_width, viewport_height, point_size=1.0):
        self.viewport_width = viewport_width
        self.viewport_height = viewport_height
        self.point_size = point_size

    viewport_width = property(lambda self: self._viewport_width,
                              lambda self, v: setattr(self, "_viewport_width", int(v)))
    viewport_height = property(lambda self: self._viewport_height,
                               lambda self, v: setattr(self, "_viewport_height", int(v)))
    point_size = property(lambda self: self._point_size,
                          lambda self, v: setattr(self, "_point_size", float(v)))

    def render(self, scene, flags=RenderFlags.NONE, seg_node_map=None):
        """(color, depth), or depth alone with DEPTH_ONLY; see the module docstring."""
        import renderer as rd
        from renderer.flatten import blended

        flags = int(flags)
        _warn_undrawn(flags)
        node = scene.main_camera_node
        if node is None:
            raise ValueError("Cannot render scene without a camera")
        W, H = self.viewport_width, self.viewport_height
        camera = renderer_camera(node.camera, scene.get_pose(node), W, H)
        if flags & RenderFlags.DEPTH_ONLY:
            mode = "depth"
        elif flags & RenderFlags.SEG:
            mode = "seg"
        else:
            mode = "flat" if flags & RenderFlags.FLAT else "color"
        shaded = mode in ("color", "flat")
        cull_back = not (shaded and flags & RenderFlags.SKIP_CULL_FACES)
        options = Options(mode, cull_back, self.point_size, camera, W, H,
                          seg_node_map if seg_node_map is not None else {})
        frame = frame_scene(scene, options)
        bg = np.asarray(scene.bg_color, np.float64)
        if mode == "color":
            frame.scene.background = np.clip(bg[:3], 0.0, 1.0) ** GAMMA  # written back as bg
        elif mode == "flat":
            frame.scene.background = bg[:3]
        settings = dict(width=W, height=H, shading="phong", cull="back" if cull_back else "none",
                        msaa=MSAA if shaded else 1,
                        # Shaded frames ask for coverage with or without RGBA, so that both
                        # share one kernel variant (writing it costs next to nothing); SEG and
                        # DEPTH_ONLY ask for the library's default AOVs (plus the instance
                        # lookup), whose variant a plain untextured render shares.
                        aovs=("depth", "instance", "alpha") if shaded
                        else ("depth", "normal", "triangle_id", "instance"))
        out = rd.render(frame.scene, camera, **settings)
        depth = np.asarray(out.depth, np.float32)
        if mode == "depth":
            return depth
        if shaded and any(blended(mesh) for mesh, _ in frame.scene.meshes):
            # pyrender's blended surfaces write depth (the renderer's do not): the depth
            # comes from a second, depth-only frame, as RenderFlags.DEPTH_ONLY draws it.
            depth = self.render(scene, RenderFlags.DEPTH_ONLY)
        if mode == "seg":
            table = np.zeros((len(frame.nodes) + 1, 3), np.uint8)  # row 0: background
            for i, seg_node in enumerate(frame.nodes):
                table[i + 1] = seg_color(options.seg_nodes[seg_node])
            color = table[out.instance_id + 1]
            if flags & RenderFlags.RGBA:
                color = np.concatenate([color, np.full((H, W, 1), 255, np.uint8)], axis=2)
            return color, depth
        color = encode(out.color, gamma=mode == "color")
        if flags & RenderFlags.RGBA:
            coverage = np.asarray(out.alpha, np.float64)
            alpha = coverage + (1.0 - coverage) * float(bg[3])
            color = np.concatenate([color, np.rint(np.clip(alpha, 0, 1) * 255.0).astype(np.uint8)[..., None]],
                                   axis=2)
        return color, depth

    def delete(self):
        """Nothing to free: no OpenGL context or buffers are held."""

