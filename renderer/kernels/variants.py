"""Kernel variants: the tile kernel compiled for one frame's feature signature.

A frame's features (shading frequency, texture filters, maps, environment, MSAA, AOVs,
visibility and precision) are compile-time constants of its tile kernel, so the branches of the
features a scene does not use are not compiled at all: a textured Phong frame compiles in
seconds where one kernel for every feature took over a minute. Each variant is built by the
factories in renderer/kernels/tiles.py on first use, kept in a bounded in-process table and
cached on disk by Numba (renderer/kernels/jit.py).
"""
from __future__ import annotations

from collections import OrderedDict
from typing import NamedTuple

from .layout import (AOV_ALPHA, AOV_DEPTH, AOV_ID, AOV_NORMAL, ENV_CUBE, ENV_LATLONG, ENV_NONE,
                     ENV_REFLECTED, SHADE_FLAT, SHADE_GOURAUD, SHADE_PHONG)
from .layout import FILTER_NAMES, FIRST_MIP_FILTER

SHADING_NAMES = {SHADE_FLAT: "flat", SHADE_GOURAUD: "gouraud", SHADE_PHONG: "phong"}
MAX_VARIANTS = 64  # compiled tile kernels held in one process


class Features(NamedTuple):
    """What one frame's tile kernel is compiled for.

    shading: SHADE_FLAT | SHADE_GOURAUD | SHADE_PHONG; filters: bit set (1 << FILTER_*) of the
    filters its textures are read with (0: no texture); diffuse_texture, normal_map, bump_map:
    whether some material has one (maps apply in Phong shading only); vertex_colors: whether some
    mesh has per-vertex colours (multiplying kd); emission: whether some material emits (a
    colour or a texture); occlusion: whether some material has an ambient occlusion map; unlit: whether some material is unlit; double_sided: whether some
    material is lit on both sides; alpha_mask, alpha_blend: whether some material is drawn with
    ALPHA_MASK / ALPHA_BLEND; second_uv: whether some material's occlusion or emission map
    reads the second UV set; environment: ENV_NONE |
    ENV_BACKGROUND | ENV_REFLECTED, environment_format: its ENV_LATLONG | ENV_SPHEREMAP |
    ENV_CUBE layout (ENV_LATLONG without one); msaa: more than one coverage sample per pixel; aovs: bit
    set of AOV_*; depth_test: z-buffer (False: the painter's order); hierarchical_z: skip
    triangles hidden behind a tile's depth bound; precision: "float32" or "float64".
    """
    shading: int = SHADE_PHONG
    filters: int = 0
    diffuse_texture: bool = False
    normal_map: bool = False
    bump_map: bool = False
    vertex_colors: bool = False
    emission: bool = False
    occlusion: bool = False
    unlit: bool = False
    double_sided: bool = False
    alpha_mask: bool = False
    alpha_blend: bool = False
    second_uv: bool = False
    environment: int = ENV_NONE
    environment_format: int = ENV_LATLONG
    msaa: bool = False
    aovs: int = 0
    depth_test: bool = True
    hierarchical_z: bool = True
    precision: str = "float32"

    @property
    def detail(self) -> bool:
        """Normal or bump maps drawn (per-pixel normals exist in Phong shading only)."""
        return self.shading == SHADE_PHONG and (self.normal_map or self.bump_map)

    @property
    def toksvig(self) -> bool:
        """Normal maps drawn in Phong shading, whose filtered length adjusts the highlight."""
        return self.shading == SHADE_PHONG and self.normal_map

    @property
    def additive(self) -> bool:
        """Whether some pixel adds a term on top of ka Ia + kd D + ks S: the environment's
        reflection, emission or an unlit colour."""
        return self.environment == ENV_REFLECTED or self.emission or self.unlit

    @property
    def derivatives(self) -> bool:
        """Whether some pixel needs screen-space derivatives of its attributes (mip levels)."""
        mip_filters = self.filters >> FIRST_MIP_FILTER
        return bool(mip_filters) or self.detail or self.environment == ENV_REFLECTED

    def describe(self) -> str:
        """A short name of the variant, e.g. 'phong+trilinear'."""
        parts = [SHADING_NAMES[self.shading]]
        parts += [name for code, name in enumerate(FILTER_NAMES) if self.filters & (1 << code)]
        if self.filters and not self.diffuse_texture:
            parts.append("maps-only")  # textures, but no base colour texture
        if self.normal_map and self.shading == SHADE_PHONG:
            parts.append("normal-map")
        if self.bump_map and self.shading == SHADE_PHONG:
            parts.append("bump-map")
        if self.vertex_colors:
            parts.append("vertex-colors")
        if self.emission:
            parts.append("emission")
        if self.occlusion:
            parts.append("occlusion")
        if self.unlit:
            parts.append("unlit")
        if self.double_sided:
            parts.append("two-sided")
        if self.alpha_mask:
            parts.append("mask")
        if self.alpha_blend:
            parts.append("blend")
        if self.second_uv:
            parts.append("uv2")
        if self.environment != ENV_NONE:
            parts.append("reflections" if self.environment == ENV_REFLECTED else "skybox")
            parts[-1] += ({ENV_LATLONG: "(latlong)", ENV_CUBE: "(cube)"}
                          .get(self.environment_format, "(spheremap)"))
        if self.msaa:
            parts.append("msaa")
        aovs = [name for bit, name in ((AOV_DEPTH, "depth"), (AOV_NORMAL, "normal"),
                                       (AOV_ID, "id"), (AOV_ALPHA, "alpha")) if self.aovs & bit]
        if aovs:
            parts.append("aov:" + ",".join(aovs))
        if not self.depth_test:
            parts.append("painter")
        elif not self.hierarchical_z:
            parts.append("no-hiz")
        if self.precision != "float32":
            parts.append(self.precision)
        return "+".join(parts)


_variants: OrderedDict = OrderedDict()


def tile_kernel(features: Features):
    """The tile kernel (renderer/kernels/tiles.py, render_tiles) for `features`, built on
    first use and kept while it is among the MAX_VARIANTS most recently used. Features that
    differ only in what the tile kernel calls by address (tiles.tile_constants) share one."""
    from .tiles import make_render_tiles, tile_constants

    key = tile_constants(features)
    hit = _variants.get(key)
    if hit is not None:
        _variants.move_to_end(key)
        return hit
    kernel = make_render_tiles(features)
    _variants[key] = kernel
    if len(_variants) > MAX_VARIANTS:
        _variants.popitem(last=False)
    return kernel


def clear_variants() -> None:
    """Forget the tile kernels and gathers built in this process, the kernels they are handed
    by address (tiles.tile_stages) and the typing memo that compiling them filled (the
    on-disk cache stays)."""
    from . import tiles, typing_memo
    from .gather import make_gather_row

    _variants.clear()
    make_gather_row.cache_clear()
    tiles.clear_stages()
    typing_memo.clear()
