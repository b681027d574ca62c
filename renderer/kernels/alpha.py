"""Alpha of a point of a triangle, for the raster stage's mask test (renderer/kernels/raster.py).

A surface's alpha is the material's factor (layout.M_ALPHA) times its alpha map (layout.MAP_ALPHA,
the base colour texture's alpha channel, sampled with the texture's own filter) times the
interpolated vertex alpha. The raster stage evaluates it at every covered sample of a masked
triangle, before the sample may write depth, so that cut-outs are antialiased per sample. The
gather pass computes the same product for blended pixels from the attributes it has already
interpolated (renderer/kernels/gather.py).
"""
import functools

import numpy as np

from .jit import kernel
from .layout import FIRST_MIP_FILTER, M_ALPHA, MAP_ALPHA, TI_FILTER
from .texture_sample import make_sample_texture, uv_and_derivatives


@functools.lru_cache(maxsize=None)
def make_sample_alpha(filters: int, vertex_colors: bool):
    """sample_alpha compiled for the texture filters in the bit set `filters` (0: no alpha maps
    are read) and with or without vertex alpha."""
    MAPS = filters != 0
    MIP = bool(filters >> FIRST_MIP_FILTER)
    COLORS = vertex_colors
    sample = make_sample_texture(filters) if MAPS else None

    @kernel
    def sample_alpha(s, t, mat, px, py, footprint, planes, geometry, materials, textures):
        """The alpha (float64) of sub-triangle s (of source triangle t, material mat) at the
        screen point (px, py) in pixels (pixel (x, y) spans [x, x + 1) x [y, y + 1)).
        planes: setup's (k, 4, 3) float64 planes; footprint scales the derivatives that choose
        the alpha map's mip level, as in the gather pass; the bundles as
        renderer/kernels/layout.py describes them."""
        table = materials.table
        a = np.float64(table[mat, M_ALPHA])
        w = 1.0 / (planes[s, 0, 0] * px + planes[s, 0, 1] * py + planes[s, 0, 2])
        b1 = (planes[s, 1, 0] * px + planes[s, 1, 1] * py + planes[s, 1, 2]) * w
        b2 = (planes[s, 2, 0] * px + planes[s, 2, 1] * py + planes[s, 2, 2]) * w
        b0 = 1.0 - b1 - b2
        faces = geometry.faces
        i0 = faces[t, 0]; i1 = faces[t, 1]; i2 = faces[t, 2]
        if COLORS:
            colors = geometry.colors
            a *= b0 * colors[i0, 3] + b1 * colors[i1, 3] + b2 * colors[i2, 3]
        if MAPS:
            tex = materials.map_tex[mat, MAP_ALPHA]
            if tex >= 0:
                uvs = geometry.uvs
                u0 = np.float64(uvs[i0, 0]); u1 = np.float64(uvs[i1, 0]); u2 = np.float64(uvs[i2, 0])
                v0 = np.float64(uvs[i0, 1]); v1 = np.float64(uvs[i1, 1]); v2 = np.float64(uvs[i2, 1])
                d1x = 0.0; d2x = 0.0; d1y = 0.0; d2y = 0.0
                tex_info = textures.info
                if MIP and tex_info[tex, TI_FILTER] >= FIRST_MIP_FILTER:
                    # The exact derivatives of the barycentrics, as the gather pass takes them.
                    pa0 = planes[s, 0, 0]; pb0 = planes[s, 0, 1]
                    d1x = (planes[s, 1, 0] - b1 * pa0) * w * footprint
                    d2x = (planes[s, 2, 0] - b2 * pa0) * w * footprint
                    d1y = (planes[s, 1, 1] - b1 * pb0) * w * footprint
                    d2y = (planes[s, 2, 1] - b2 * pb0) * w * footprint
                u, v, dudx, dvdx, dudy, dvdy = uv_and_derivatives(
                    b0, b1, b2, u0, u1, u2, v0, v1, v2, d1x, d2x, d1y, d2y)
                r, _, _, _ = sample(textures.texels, textures.levels, tex_info, textures.lod, tex,
                                    u, v, dudx, dvdx, dudy, dvdy, textures.max_aniso)
                a *= r
        return a

    return sample_alpha
