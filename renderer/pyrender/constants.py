"""pyrender 0.1.45's constants, with its names and values: the render flags a script combines
with `|`, glTF's sampler and primitive-mode codes, and the default clip distances.

The values are pyrender's own, since scripts pass them around as plain ints.
"""

DEFAULT_Z_NEAR = 0.05      # pyrender's default near plane, in scene units (metres)
DEFAULT_Z_FAR = 100.0      # its default far plane for orthographic and intrinsics cameras
DEFAULT_SCENE_SCALE = 2.0
MAX_N_LIGHTS = 4
# pyrender's shadow-map side; the facade draws no shadows but keeps the textures' size.
SHADOW_TEX_SZ = 2048
TEXT_PADDING = 20


class RenderFlags:
    """Bit flags for `OffscreenRenderer.render(scene, flags=...)`, combined with `|`.

    Drawn by the facade: NONE, DEPTH_ONLY, OFFSCREEN (implied: every render here is offscreen),
    SKIP_CULL_FACES, RGBA, FLAT, SEG. Accepted but not drawn, with a warning the first time:
    the shadow flags, the wireframe flags and the normal-debug flags (ALL_SOLID is the default
    look and needs no warning)."""
    NONE = 0
    DEPTH_ONLY = 1
    OFFSCREEN = 2
    FLIP_WIREFRAME = 4
    ALL_WIREFRAME = 8
    ALL_SOLID = 16
    SHADOWS_DIRECTIONAL = 32
    SHADOWS_POINT = 64
    SHADOWS_SPOT = 128
    SHADOWS_ALL = 32 | 64 | 128
    VERTEX_NORMALS = 256
    FACE_NORMALS = 512
    SKIP_CULL_FACES = 1024
    RGBA = 2048
    FLAT = 4096
    SEG = 8192


class TextAlign:
    """Caption alignment codes (pyrender's viewer; kept so that scripts importing them run)."""
    CENTER = 0
    CENTER_LEFT = 1
    CENTER_RIGHT = 2
    BOTTOM_LEFT = 3
    BOTTOM_RIGHT = 4
    BOTTOM_CENTER = 5
    TOP_LEFT = 6
    TOP_RIGHT = 7
    TOP_CENTER = 8


class GLTF:
    """glTF's (= OpenGL's) sampler filter and wrap codes and primitive modes."""
    NEAREST = 9728
    LINEAR = 9729
    NEAREST_MIPMAP_NEAREST = 9984
    LINEAR_MIPMAP_NEAREST = 9985
    NEAREST_MIPMAP_LINEAR = 9986
    LINEAR_MIPMAP_LINEAR = 9987
    CLAMP_TO_EDGE = 33071
    MIRRORED_REPEAT = 33648
    REPEAT = 10497
    POINTS = 0
    LINES = 1
    LINE_LOOP = 2
    LINE_STRIP = 3
    TRIANGLES = 4
    TRIANGLE_STRIP = 5
    TRIANGLE_FAN = 6


# Flags whose effect the facade does not draw, and what the warning calls them.
UNDRAWN_FLAGS = {
    RenderFlags.SHADOWS_DIRECTIONAL: "SHADOWS_DIRECTIONAL (shadows)",
    RenderFlags.SHADOWS_POINT: "SHADOWS_POINT (shadows)",
    RenderFlags.SHADOWS_SPOT: "SHADOWS_SPOT (shadows)",
    RenderFlags.FLIP_WIREFRAME: "FLIP_WIREFRAME (wireframes)",
    RenderFlags.ALL_WIREFRAME: "ALL_WIREFRAME (wireframes)",
    RenderFlags.VERTEX_NORMALS: "VERTEX_NORMALS (normal lines)",
    RenderFlags.FACE_NORMALS: "FACE_NORMALS (normal lines)",
}

__all__ = ["RenderFlags", "TextAlign", "GLTF"]
