"""pyrender.sampler's name: `Sampler` lives in `texture.py` beside the `Texture` it belongs to."""
from .texture import Sampler

__all__ = ["Sampler"]
