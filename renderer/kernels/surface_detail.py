"""Surface detail in the shading stage: bump mapping and tangent-space normal mapping.

Both perturb the interpolated shading normal N in the tangent frame (T, B, N): T the vertex
tangent interpolated and made orthogonal to N, B = cross(N, T) * w with w = +-1 the tangent's
handedness (glTF's convention). The maps are textures in the packed layout of
renderer/kernels/texture_sample.py, sampled with their own filter; normal and height maps hold linear
data.

- Normal map: c in [0, 1]^3 -> t = 2 c - 1, t.x and t.y scaled by the material's normal scale
  (glTF normalTexture.scale), n = normalize(T t.x + B t.y + N t.z).
- Bump map (the lecture notes): with the height h (first channel) and differences taken one
  texel apart, dp/du = c1 (h(u + 1) - h(u)), dp/dv = c2 (h(v + 1) - h(v)), c1 = c2 = the bump
  scale; the local normal is normalize(-dp/du, -dp/dv, 1), brought to world space through
  T, B, N.
"""
import functools
import math


from .texture_sample import (TI_FIRST, TI_WRAP_S, TI_WRAP_T, sample_texture, trilinear_blend_of,
                             trilinear_heights, trilinear_weights)
from .jit import kernel

MAP_NORMAL = 0  # columns of the per-material map table
MAP_BUMP = 1


@kernel(inline=True)
def tangent_frame(nx, ny, nz, tx, ty, tz, handedness):
    """(T, B) for the unit normal N and an interpolated tangent: T made orthogonal to N by
    Gram-Schmidt and normalised, B = cross(N, T) * sign(handedness). A tangent parallel to N
    (or zero) is replaced by any unit vector perpendicular to N."""
    d = tx * nx + ty * ny + tz * nz
    tx -= d * nx
    ty -= d * ny
    tz -= d * nz
    t2 = tx * tx + ty * ty + tz * tz
    if not (t2 > 1e-24):
        # Perpendicular to N: cross N with the axis it is least aligned with.
        if abs(nx) < 0.9:
            tx, ty, tz = 0.0, nz, -ny
        else:
            tx, ty, tz = -nz, 0.0, nx
        t2 = tx * tx + ty * ty + tz * tz
    inv = 1.0 / math.sqrt(t2)
    tx *= inv
    ty *= inv
    tz *= inv
    s = 1.0 if handedness >= 0.0 else -1.0
    bx = (ny * tz - nz * ty) * s
    by = (nz * tx - nx * tz) * s
    bz = (nx * ty - ny * tx) * s
    return tx, ty, tz, bx, by, bz


@kernel(inline=True)
def _to_world(lx, ly, lz, tx, ty, tz, bx, by, bz, nx, ny, nz):
    """normalize(T lx + B ly + N lz); N itself when that is degenerate."""
    wx = tx * lx + bx * ly + nx * lz
    wy = ty * lx + by * ly + ny * lz
    wz = tz * lx + bz * ly + nz * lz
    n2 = wx * wx + wy * wy + wz * wz
    if not (n2 > 1e-24):
        return nx, ny, nz
    inv = 1.0 / math.sqrt(n2)
    return wx * inv, wy * inv, wz * inv


@functools.lru_cache(maxsize=None)
def make_perturb_normal(normal_map: bool, bump_map: bool, sample, direct_trilinear: bool = False):
    """perturb_normal compiled for normal maps and/or bump maps only, reading them with
    `sample` (a kernels.texture_sample.make_sample_texture kernel), or, with
    `direct_trilinear` (every texture of the frame is trilinear), with sample_texture's
    trilinear path written out: the level of detail here, then trilinear itself. The same
    texels and weights, without sample_texture's call and dispatch per lookup; the bump map's
    three lookups share one footprint, so one level of detail."""
    NORMAL_MAP = normal_map
    BUMP_MAP = bump_map
    DIRECT = direct_trilinear

    @kernel
    def perturb_normal(nx, ny, nz, tx, ty, tz, handedness, u, v, dudx, dvdx, dudy, dvdy,
                       normal_tex, normal_scale, bump_tex, bump_scale, texels, levels, tex_info,
                       tex_lod, max_aniso):
        """The shading normal after the material's normal map (normal_tex >= 0) and bump map
        (bump_tex >= 0), in that order, as (nx, ny, nz, length) float64: length is that of the
        normal map's filtered tangent-space normal (1 without a normal map), below 1 where the
        filter averaged normals that disagree (Toksvig's measure of their spread). N is the unit interpolated normal,
        (tx, ty, tz, handedness) the interpolated vertex tangent, u, v and their screen-space
        derivatives the perspective-correct texture coordinates; the packed textures as
        renderer/kernels/texture_sample.py says (arrays, not a bundle: this runs per pixel,
        where reading a bundle's field would count a reference)."""
        tx, ty, tz, bx, by, bz = tangent_frame(nx, ny, nz, tx, ty, tz, handedness)
        length = 1.0
        if NORMAL_MAP and normal_tex >= 0:
            if DIRECT:
                lv, f = trilinear_weights(levels, tex_info, tex_lod, normal_tex, dudx, dvdx, dudy, dvdy)
                r, g, b = trilinear_blend_of(texels, levels, tex_info, normal_tex, lv, f, u, v)
            else:
                r, g, b, _ = sample(texels, levels, tex_info, tex_lod, normal_tex, u, v,
                                    dudx, dvdx, dudy, dvdy, max_aniso)
            lx = 2.0 * r - 1.0
            ly = 2.0 * g - 1.0
            lz = 2.0 * b - 1.0
            length = min(math.sqrt(lx * lx + ly * ly + lz * lz), 1.0)  # before the scale: the map's own
            lx *= normal_scale
            ly *= normal_scale
            nx, ny, nz = _to_world(lx, ly, lz, tx, ty, tz, bx, by, bz, nx, ny, nz)
            if BUMP_MAP and bump_tex >= 0:  # the bump map then perturbs the mapped normal
                tx, ty, tz, bx, by, bz = tangent_frame(nx, ny, nz, tx, ty, tz, handedness)
        if BUMP_MAP and bump_tex >= 0:
            first = tex_info[bump_tex, TI_FIRST]
            du = 1.0 / levels[first, 1]  # one texel of the base level
            dv = 1.0 / levels[first, 2]
            if DIRECT:
                lv, f = trilinear_weights(levels, tex_info, tex_lod, bump_tex, dudx, dvdx, dudy, dvdy)
                h, hu, hv = trilinear_heights(texels, levels, lv, f, tex_info[bump_tex, TI_WRAP_S],
                                              tex_info[bump_tex, TI_WRAP_T], u, v, du, dv)
            else:
                h, _, _, _ = sample(texels, levels, tex_info, tex_lod, bump_tex, u, v,
                                    dudx, dvdx, dudy, dvdy, max_aniso)
                hu, _, _, _ = sample(texels, levels, tex_info, tex_lod, bump_tex, u + du, v,
                                     dudx, dvdx, dudy, dvdy, max_aniso)
                hv, _, _, _ = sample(texels, levels, tex_info, tex_lod, bump_tex, u, v + dv,
                                     dudx, dvdx, dudy, dvdy, max_aniso)
            dpdu = bump_scale * (hu - h)
            dpdv = bump_scale * (hv - h)
            nx, ny, nz = _to_world(-dpdu, -dpdv, 1.0, tx, ty, tz, bx, by, bz, nx, ny, nz)
        return nx, ny, nz, length

    return perturb_normal


perturb_normal = make_perturb_normal(True, True, sample_texture)  # both maps: for tests
