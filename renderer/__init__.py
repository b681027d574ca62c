"""A JIT-compiled, tile-based CPU renderer: Blinn-Phong shading of OBJ and glTF scenes.

The public names are those of docs/conventions.md#public-api.
"""
from . import views
from .caches import cache_sizes, clear_caches
from .camera import Camera
from .environment import Environment
from .frame import Frame
from .render import render, render_views
from .scene import DirectionalLight, Material, Mesh, PointLight, Scene, SpotLight
from .texture import Texture
from .turntable import turntable
from .turntable_output import save_turntable

__all__ = ["Camera", "DirectionalLight", "Environment", "Frame", "Material", "Mesh", "PointLight", "Scene", "SpotLight",
           "Texture", "cache_sizes", "clear_caches", "render", "render_views", "save_turntable", "turntable",
           "views"]
