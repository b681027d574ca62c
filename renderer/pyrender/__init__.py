"""renderer.pyrender: pyrender 0.1.45's public API for offscreen rendering, drawn by this
renderer, with no OpenGL, EGL or OSMesa.

    import renderer.pyrender
    renderer.pyrender.install()   # `import pyrender` now gives this module
    import pyrender               # an unchanged pyrender script from here on

The names, keywords and defaults are pyrender's; what is drawn differently (shading model,
light units, alpha, shadows, wireframes) is listed in docs/pyrender.md.
"""
from .camera import Camera, IntrinsicsCamera, OrthographicCamera, PerspectiveCamera
from .constants import GLTF, RenderFlags, TextAlign
from .install import RealPyrenderError, install, uninstall
from .light import DirectionalLight, Light, PointLight, SpotLight
from .material import Material, MetallicRoughnessMaterial, SpecularGlossinessMaterial
from .mesh import Mesh
from .node import Node
from .offscreen import OffscreenRenderer
from .primitive import Primitive
from .renderer import Renderer
from .scene import Scene
from .texture import Sampler, Texture
from .utils import PyrenderFacadeWarning
from .viewer import Viewer, ViewerUnavailableError

__version__ = "0.1.45"  # the pyrender release whose API this reproduces

__all__ = [
    "Camera", "PerspectiveCamera", "OrthographicCamera", "IntrinsicsCamera",
    "Light", "PointLight", "DirectionalLight", "SpotLight",
    "Sampler", "Texture", "Material", "MetallicRoughnessMaterial", "SpecularGlossinessMaterial",
    "Primitive", "Mesh", "Node", "Scene", "Renderer", "Viewer",
    "OffscreenRenderer", "__version__", "RenderFlags", "TextAlign", "GLTF",
    "install", "uninstall", "RealPyrenderError", "PyrenderFacadeWarning", "ViewerUnavailableError",
]
