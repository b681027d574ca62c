"""The texture cases of bench/vs_llvmpipe.py: one texture stored in each format both renderers
read, at several sizes, repeat counts and angles, on the 20k and 330k spheres.

Each case starts from one base, the 20k icosphere at 1920x1080 with a 1024 x 1024 colour
checker (cells of 32 texels, bench/scenes.colour_checker) repeated 8 x 8 times, minified 4 to 8
texels per pixel over most of the sphere, stored as 8-bit sRGB RGB, and changes one thing:

- the storage: 8-bit sRGB, 8-bit linear (unorm), 16-bit linear (unorm) or float32, each as RGB
  and as RGBA (alpha 1);
- the size: 1000 x 600 texels, not powers of two;
- the repeat count: 1 (magnified over most of the sphere) or 4;
- the angle: the checker on a ground plane seen at 80 degrees from its normal (grazing);
- the mesh: the 330k sphere (8-bit sRGB and float32);
- the frame: 700x700.

Both renderers read the same stored values: ours from a renderer.Texture of the array (its
integer codes scaled by their maximum, sRGB-decoded for the sRGB cases, to float32 linear texels),
llvmpipe from the same array uploaded in the matching GL internal format (GL_SRGB8[_ALPHA8],
GL_RGB8 / GL_RGBA8, GL_RGB16 / GL_RGBA16, GL_RGB32F / GL_RGBA32F), so that each side decodes
and filters its own storage.
"""
from __future__ import annotations

import numpy as np

import renderer as rd
from scenes import checker_sphere_scene, colour_checker, grazing_plane_scene

# storage -> (our colorspace, the stored values' dtype and scale)
STORAGE = {
    "srgb8": ("srgb", np.uint8, 255),
    "unorm8": ("linear", np.uint8, 255),
    "unorm16": ("linear", np.uint16, 65535),
    "float32": ("linear", np.float32, 1),
}


def stored(values: np.ndarray, storage: str) -> np.ndarray:
    """`values` (float, [0, 1]) as `storage` stores them: integer codes or float32."""
    _, dtype, scale = STORAGE[storage]
    if scale == 1:
        return values.astype(dtype)
    return np.round(values * scale).astype(dtype)


def checker_texture(storage: str = "srgb8", alpha: bool = False, width: int = 1024,
                    height: int = 1024, cell: int = 32):
    """(renderer.Texture, the GL source: (H, W, C) array with row 0 at v = 0, upload kind) of
    colour_checker stored as `storage`."""
    image = stored(colour_checker(width, height, cell, alpha=alpha), storage)
    colorspace = STORAGE[storage][0]
    kind = f"{storage}-{'rgba' if alpha else 'rgb'}"
    return rd.Texture(image, colorspace=colorspace), np.ascontiguousarray(image[::-1]), kind


def sphere_case(subdivisions=5, repeats=(8, 8), **texture):
    """A factory of (scene, camera, [(Texture, GL source, kind)]) for the checker sphere."""
    def make():
        tex, source, kind = checker_texture(**texture)
        scene, camera = checker_sphere_scene(subdivisions, tex, repeats)
        return scene, camera, [(tex, source, kind)]
    return make


def grazing_case(**texture):
    """A factory of (scene, camera, sources) for the checker on the grazing ground plane."""
    def make():
        tex, source, kind = checker_texture(**texture)
        scene, camera = grazing_plane_scene(texture=tex)
        return scene, camera, [(tex, source, kind)]
    return make


# case -> (factory, width, height)
TEXTURE_CASES = {}
for _storage in STORAGE:
    for _alpha in (False, True):
        _name = f"tex_{_storage}_{'rgba' if _alpha else 'rgb'}"
        TEXTURE_CASES[_name] = (sphere_case(storage=_storage, alpha=_alpha), 1920, 1080)
TEXTURE_CASES.update({
    "tex_npot_1000x600": (sphere_case(width=1000, height=600), 1920, 1080),
    "tex_repeat_1": (sphere_case(repeats=(1, 1)), 1920, 1080),
    "tex_repeat_4": (sphere_case(repeats=(4, 4)), 1920, 1080),
    "tex_grazing_plane": (grazing_case(), 1920, 1080),
    "tex_330k_srgb8": (sphere_case(subdivisions=7), 1920, 1080),
    "tex_330k_float32": (sphere_case(subdivisions=7, storage="float32"), 1920, 1080),
    "tex_700x700": (sphere_case(), 700, 700),
})
