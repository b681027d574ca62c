"""pyrender's lights (`DirectionalLight`, `PointLight`, `SpotLight`) with its checks and
defaults, and `renderer_lights`, the renderer lights that draw one.

Units. pyrender's shader lights a Lambertian surface of albedo c with c / pi times the light's
`color` x `intensity` (lux for a directional light; candela, divided by r^2, for point and
spot lights) times n.l, and this renderer with kd I n.l (docs/conventions.md#blinn-phong-shading).
So a pyrender light of `intensity` i becomes a renderer light of intensity color x i / pi,
with the same 1 / r^2 falloff: a white diffuse surface is as bright as pyrender draws it (up
to pyrender's 4 % dielectric loss and its (1 - metallic) darkening, which the Blinn-Phong
mapping does not apply). `range` is kept and not used, as in pyrender 0.1.45.
"""
from __future__ import annotations

import math

import numpy as np

from .camera import OrthographicCamera, PerspectiveCamera
from .constants import SHADOW_TEX_SZ
from .texture import GL_FLOAT, Texture
from .utils import format_color_vector

# pyrender intensity -> renderer intensity (see the module docstring).
INTENSITY_SCALE = 1.0 / math.pi


class Light:
    """color (3,) (default white), intensity (default 1), name."""

    def __init__(self, color=None, intensity=None, name=None):
        self.name = name
        self.color = np.ones(3) if color is None else color
        self.intensity = 1.0 if intensity is None else intensity
        self._shadow_texture = None

    @property
    def name(self):
        return self._name

    @name.setter
    def name(self, value):
        self._name = None if value is None else str(value)

    @property
    def color(self) -> np.ndarray:
        return self._color

    @color.setter
    def color(self, value):
        self._color = format_color_vector(value, 3)

    @property
    def intensity(self) -> float:
        return self._intensity

    @intensity.setter
    def intensity(self, value):
        self._intensity = float(value)

    @property
    def shadow_texture(self):
        """The shadow map pyrender would render into (a `Texture` without data: the facade
        draws no shadows)."""
        return self._shadow_texture

    @shadow_texture.setter
    def shadow_texture(self, value):
        self._shadow_texture = value

    def _shadow_map(self, size):
        self.shadow_texture = Texture(width=size or SHADOW_TEX_SZ, height=size or SHADOW_TEX_SZ,
                                      source_channels="D", data_format=GL_FLOAT)

    def _rgb(self) -> np.ndarray:
        return np.asarray(self.color, np.float64) * self.intensity * INTENSITY_SCALE


def _range(value):
    if value is not None:
        value = float(value)
        if value <= 0:
            raise ValueError("Range must be > 0")
    return value


class DirectionalLight(Light):
    """Shines along its node's -Z axis; intensity in lux."""

    def _generate_shadow_texture(self, size=None):
        self._shadow_map(size)

    def _get_shadow_camera(self, scene_scale):
        return OrthographicCamera(znear=0.01 * scene_scale, zfar=10 * scene_scale,
                                  xmag=scene_scale, ymag=scene_scale)


class PointLight(Light):
    """At its node's origin; intensity in candela; range (> 0 or None) kept, not used."""

    def __init__(self, color=None, intensity=None, range=None, name=None):
        super().__init__(color=color, intensity=intensity, name=name)
        self.range = range

    range = property(lambda self: self._range, lambda self, v: setattr(self, "_range", _range(v)))

    def _generate_shadow_texture(self, size=None):
        raise NotImplementedError("Shadows not implemented for point lights")

    def _get_shadow_camera(self, scene_scale):
        raise NotImplementedError("Shadows not implemented for point lights")


class SpotLight(Light):
    """At its node's origin, shining along its -Z axis; intensity in candela; innerConeAngle
    in [0, outerConeAngle], outerConeAngle in [0, pi / 2] (radians), with glTF's smooth falloff
    between them; range kept, not used."""

    def __init__(self, color=None, intensity=None, range=None, innerConeAngle=0.0,
                 outerConeAngle=np.pi / 4.0, name=None):
        super().__init__(color=color, intensity=intensity, name=name)
        self.outerConeAngle = outerConeAngle
        self.innerConeAngle = innerConeAngle
        self.range = range

    range = property(lambda self: self._range, lambda self, v: setattr(self, "_range", _range(v)))

    @property
    def innerConeAngle(self) -> float:
        return self._innerConeAngle

    @innerConeAngle.setter
    def innerConeAngle(self, value):
        if value < 0.0 or value > self.outerConeAngle:
            raise ValueError("Invalid value for inner cone angle")
        self._innerConeAngle = float(value)

    @property
    def outerConeAngle(self) -> float:
        return self._outerConeAngle

    @outerConeAngle.setter
    def outerConeAngle(self, value):
        if value < 0.0 or value > np.pi / 2.0 + 1e-9:
            raise ValueError("Invalid value for outer cone angle")
        self._outerConeAngle = float(value)

    def _generate_shadow_texture(self, size=None):
        self._shadow_map(size)

    def _get_shadow_camera(self, scene_scale):
        return PerspectiveCamera(znear=0.01 * scene_scale, zfar=10 * scene_scale,
                                 yfov=np.clip(2 * self.outerConeAngle + np.pi / 16.0, 0.0, np.pi),
                                 aspectRatio=1.0)


def renderer_lights(light: Light, pose) -> list:
    """The renderer lights (world space) that draw the pyrender `light` at its node's world
    `pose` ((4, 4)): position = the pose's translation, direction = its -Z axis."""
    from .. import scene as rd_scene

    pose = np.asarray(pose, dtype=np.float64)
    position, direction = pose[:3, 3], -pose[:3, 2]
    intensity = light._rgb()
    if isinstance(light, DirectionalLight):
        return [rd_scene.DirectionalLight(direction, intensity)]
    if isinstance(light, SpotLight):
        return [spot_light(position, direction, intensity, light.innerConeAngle, light.outerConeAngle)]
    if isinstance(light, PointLight):
        return [rd_scene.PointLight(position, intensity)]
    raise TypeError(f"not a pyrender light: {type(light).__name__}")


def spot_light(position, direction, intensity, inner_cone: float, outer_cone: float):
    """The one place where a pyrender SpotLight meets the renderer: `rd.SpotLight` when the
    renderer has it (looked up at call time), else a point light of the same intensity at
    the same place (no cone: everything around it is lit as the cone's axis is)."""
    import renderer as rd

    if hasattr(rd, "SpotLight"):
        # pyrender allows inner == outer (a hard edge; its falloff divides by at least 1e-3,
        # as glTF's and rd.SpotLight's do); rd.SpotLight wants inner < outer.
        outer_cone = max(outer_cone, 1e-6)
        inner_cone = min(inner_cone, outer_cone * (1.0 - 1e-6))
        return rd.SpotLight(position=position, direction=direction, intensity=intensity,
                            inner_cone=inner_cone, outer_cone=outer_cone)
    from .utils import warn_once

    warn_once("spot", "renderer.pyrender: this renderer has no spot lights yet; SpotLight is "
                      "drawn as a PointLight (no cone)")
    return rd.PointLight(position, intensity)
