"""Gather pass of the tile kernel: per visible pixel of a row, the perspective-correct attributes,
the texture and map lookups and the environment's reflection, into structure-of-arrays scratch
that the lighting pass (renderer/kernels/shade.py, light_sums_span) then reads in vectorised
loops. Empty pixels get the background (a colour or the environment).

`make_gather_row` compiles it for one feature signature (renderer/kernels/variants.py): the
branches of features the frame does not use are pruned before typing, so they cost neither
compile time nor run time. It is a kernel of its own, called once per chunk of a row, and the
tile kernel receives it by address (renderer/kernels/tiles.py, tile_stages): it is compiled and
cached once, and the tile kernels of every variant that shares the rest of its features are
one kernel. (Inlined into the tile kernel, the tile kernel's own compile took twice as long
and frames ran no faster; linked into it by name, LLVM optimised and emitted it again in
every variant.)
"""
import functools
import math

import numpy as np

from .environment_sample import ENV_FILTER_TRILINEAR, make_sample_environment
from .jit import kernel
from .layout import (ENV_NONE, ENV_REFLECTED, M_ALPHA, M_EMISSION, M_KD, MAP_ALPHA, M_UV_SETS,
                     UV2_EMISSION, UV2_OCCLUSION,
                     M_DOUBLE_SIDED, M_SHININESS, M_UNLIT, MAP_BUMP, MAP_EMISSION, MAP_NORMAL,
                     MAP_OCCLUSION, MAP_REFLECTIVITY,
                     SHADE_FLAT, SHADE_GOURAUD, SHADE_PHONG)
from .shade import (F_ALPHA, F_AO, F_DEPTH, F_DR, F_EB, F_EG, F_ER, F_KB, F_KG, F_KR, F_NX, F_NY, F_NZ,
                    F_PX, F_PY, F_PZ, F_SHIN, F_SPEC)
from .surface_detail import make_perturb_normal
from .texture_sample import (FILTER_TRILINEAR, FIRST_MIP_FILTER, TI_FILTER, TI_FIRST, TI_LEVELS,
                             TI_WRAP_S, TI_WRAP_T, footprint_in_texels, footprint_levels,
                             make_sample_texture, trilinear_blend, uv_and_derivatives)


@kernel(inline=True)
def _unit_and_derivatives(x, y, z, ax, ay, az, bx, by, bz):
    """u = d / |d| and its derivatives du = (dd - u (u . dd)) / |d| for two derivatives a, b
    of d; zeros for a zero d."""
    length = math.sqrt(x * x + y * y + z * z)
    if not (length > 0.0):
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    inv = 1.0 / length
    x *= inv; y *= inv; z *= inv
    da = x * ax + y * ay + z * az
    db = x * bx + y * by + z * bz
    return (x, y, z, (ax - x * da) * inv, (ay - y * da) * inv, (az - z * da) * inv,
            (bx - x * db) * inv, (by - y * db) * inv, (bz - z * db) * inv)


@functools.lru_cache(maxsize=None)
def make_environment_lookups(environment_format: int):
    """(environment_row, reflection) compiled for one environment layout (ENV_LATLONG,
    ENV_SPHEREMAP or ENV_CUBE), trilinear: a frame compiles its own environment's lookups."""
    # Inlined into both of its callers: a call per pixel with four arrays and ten scalars cost
    # a third of a skybox lookup (cube map, 1.4 M background pixels of a 1080p frame). (The
    # reflection itself inlined into the gather made frames 5 % faster but its first compile
    # 1.7 s longer, and stays a call.)
    sample_env = make_sample_environment(1 << environment_format, 1 << ENV_FILTER_TRILINEAR,
                                         inline=True)

    @kernel
    def environment_row(y, x_begin, x_end, grid, environment, color):
        """The environment seen through pixels [x_begin, x_end) of row y (the skybox), mip-filtered
        with the exact derivatives of the view direction across the pixel, times grid.footprint.
        grid, environment: layout.Grid and layout.Environment bundles; color (H, W, 3)."""
        width = grid.width; height = grid.height; footprint = grid.footprint
        cam = environment.camera
        env_texels = environment.texels; env_levels = environment.levels
        env_info = environment.info; env_params = environment.params
        ndc_y = 1.0 - 2.0 * (y + 0.5) / height
        sx = 2.0 * footprint / width  # d(ndc x) per pixel
        sy = -2.0 * footprint / height
        rx = cam[0, 0]; ry = cam[0, 1]; rz = cam[0, 2]
        ux = cam[1, 0]; uy = cam[1, 1]; uz = cam[1, 2]
        fx = cam[2, 0] + ndc_y * ux; fy = cam[2, 1] + ndc_y * uy; fz = cam[2, 2] + ndc_y * uz
        for r in range(x_begin, x_end):
            ndc_x = 2.0 * (r + 0.5) / width - 1.0
            dx, dy, dz, ax, ay, az, bx, by, bz = _unit_and_derivatives(
                fx + ndc_x * rx, fy + ndc_x * ry, fz + ndc_x * rz,
                rx * sx, ry * sx, rz * sx, ux * sy, uy * sy, uz * sy)
            er, eg, eb = sample_env(env_texels, env_levels, env_info, env_params, dx, dy, dz,
                                            ax, ay, az, bx, by, bz, ENV_FILTER_TRILINEAR)
            color[y, r, 0] = er
            color[y, r, 1] = eg
            color[y, r, 2] = eb


    @kernel
    def reflection(nx, ny, nz, smooth, b0, b1, b2, d1x, d2x, d1y, d2y, i0, i1, i2, P, N, env_texels,
                   env_levels, env_info, env_params, eye):
        """The environment along the mirror reflection r = 2 (n . v) n - v of the view vector v
        (unit, towards the eye) about the shading normal n, mip-filtered with the screen-space
        derivatives of r: those of v = normalize(e - e_w p) from the interpolated camera-relative
        position p and the homogeneous eye (e, e_w) = eye ((4,) float64, layout.Lights: the
        origin for a perspective camera, a direction with e_w = 0 for an orthographic one, whose
        v is constant) and those of n from the interpolated vertex normals (smooth = 1; 0 for a constant
        normal). b0..b2 are the pixel's barycentrics in the triangle of vertices i0..i2 of the
        camera-relative positions P and vertex normals N (n, 3), d1x..d2y the derivatives of b1 and
        b2 across the pixel; the environment packed as renderer/kernels/environment_sample.py says.
        A normal or bump map's own variation is not in the derivatives. Returns linear RGB, float64.
        (Arrays rather than bundles: reading a bundle's field counts a reference, per pixel here.)"""
        p0x = np.float64(P[i0, 0]); p0y = np.float64(P[i0, 1]); p0z = np.float64(P[i0, 2])
        p1x = np.float64(P[i1, 0]); p1y = np.float64(P[i1, 1]); p1z = np.float64(P[i1, 2])
        p2x = np.float64(P[i2, 0]); p2y = np.float64(P[i2, 1]); p2z = np.float64(P[i2, 2])
        n0x = np.float64(N[i0, 0]); n0y = np.float64(N[i0, 1]); n0z = np.float64(N[i0, 2])
        n1x = np.float64(N[i1, 0]); n1y = np.float64(N[i1, 1]); n1z = np.float64(N[i1, 2])
        n2x = np.float64(N[i2, 0]); n2y = np.float64(N[i2, 1]); n2z = np.float64(N[i2, 2])
        # v = (e - e_w P) / |e - e_w P| and its derivatives (-P / |P| in perspective).
        px = b0 * p0x + b1 * p1x + b2 * p2x
        py = b0 * p0y + b1 * p1y + b2 * p2y
        pz = b0 * p0z + b1 * p1z + b2 * p2z
        ew = eye[3]
        vx, vy, vz, vax, vay, vaz, vbx, vby, vbz = _unit_and_derivatives(
            eye[0] - ew * px, eye[1] - ew * py, eye[2] - ew * pz,
            -ew * ((p1x - p0x) * d1x + (p2x - p0x) * d2x), -ew * ((p1y - p0y) * d1x + (p2y - p0y) * d2x),
            -ew * ((p1z - p0z) * d1x + (p2z - p0z) * d2x),
            -ew * ((p1x - p0x) * d1y + (p2x - p0x) * d2y), -ew * ((p1y - p0y) * d1y + (p2y - p0y) * d2y),
            -ew * ((p1z - p0z) * d1y + (p2z - p0z) * d2y))
        # Derivatives of the unit normal from the interpolated (unnormalised) one.
        mx = b0 * n0x + b1 * n1x + b2 * n2x
        my = b0 * n0y + b1 * n1y + b2 * n2y
        mz = b0 * n0z + b1 * n1z + b2 * n2z
        _, _, _, nax, nay, naz, nbx, nby, nbz = _unit_and_derivatives(
            mx, my, mz,
            (n1x - n0x) * d1x + (n2x - n0x) * d2x, (n1y - n0y) * d1x + (n2y - n0y) * d2x,
            (n1z - n0z) * d1x + (n2z - n0z) * d2x,
            (n1x - n0x) * d1y + (n2x - n0x) * d2y, (n1y - n0y) * d1y + (n2y - n0y) * d2y,
            (n1z - n0z) * d1y + (n2z - n0z) * d2y)
        nax *= smooth; nay *= smooth; naz *= smooth
        nbx *= smooth; nby *= smooth; nbz *= smooth
        nv = nx * vx + ny * vy + nz * vz
        rx = 2.0 * nv * nx - vx
        ry = 2.0 * nv * ny - vy
        rz = 2.0 * nv * nz - vz
        # dr = 2 [(dn . v + n . dv) n + (n . v) dn] - dv
        ka = 2.0 * (nax * vx + nay * vy + naz * vz + nx * vax + ny * vay + nz * vaz)
        kb = 2.0 * (nbx * vx + nby * vy + nbz * vz + nx * vbx + ny * vby + nz * vbz)
        rax = ka * nx + 2.0 * nv * nax - vax
        ray = ka * ny + 2.0 * nv * nay - vay
        raz = ka * nz + 2.0 * nv * naz - vaz
        rbx = kb * nx + 2.0 * nv * nbx - vbx
        rby = kb * ny + 2.0 * nv * nby - vby
        rbz = kb * nz + 2.0 * nv * nbz - vbz
        return sample_env(env_texels, env_levels, env_info, env_params, rx, ry, rz,
                                  rax, ray, raz, rbx, rby, rbz, ENV_FILTER_TRILINEAR)

    return environment_row, reflection


def gather_features(features):
    """What of `features` (a variants.Features) gather_row depends on: all but the AOVs (the
    tile kernel writes them from what the gather leaves in its scratch), the visibility and
    the alpha mask (the raster stage's); nor normal and bump maps outside Phong shading
    (per-pixel normals exist in Phong shading only), nor the filters when nothing the gather
    draws reads a texture. A flat-shaded scene with a normal map gathers as one without."""
    features = features._replace(aovs=0, depth_test=True, hierarchical_z=True, alpha_mask=False)
    if features.shading != SHADE_PHONG:
        features = features._replace(normal_map=False, bump_map=False)
    if not (features.diffuse_texture or features.detail or features.emission
            or features.occlusion or features.alpha_blend):
        features = features._replace(filters=0)
    return features


def gather_callees(features, tile_args):
    """[(gather_row, label, argument types)] as render_tiles calls it for `features` and the
    tile kernel's arguments after (worker, counter): what a compile-ahead child compiles
    before the tile kernel itself, while the frame compiles the raster (renderer/compile_ahead.py;
    tests/test_compile_ahead.py checks the types)."""
    from numba import typeof
    from numba.core import types

    _, bins, grid, geometry, materials, textures, environment, lights, target, scratch = tile_args[:10]
    count = types.int64  # the row, the chunk's ends, the sid base
    sig = ((count,) * 3 + (typeof(scratch.zbuf[0]), typeof(scratch.sid[0]), count, types.boolean,
                           typeof(scratch.pass_dx[0][0]), typeof(scratch.pass_dy[0][0]))
           + tuple(typeof(b) for b in (bins, grid, geometry, materials, textures, environment,
                                       lights, target))
           + (typeof(scratch.F[0]), typeof(scratch.xs[0]), typeof(scratch.mats[0]),
              typeof(scratch.tris[0])))
    return [(make_gather_row(gather_features(features)), "gather", sig)]


MAX_GATHERS = 64  # gather kernels held in one process (as many as tile kernels)


@functools.lru_cache(maxsize=MAX_GATHERS)
def make_gather_row(features):
    """gather_row compiled for `features` (a variants.Features, as gather_features gives it:
    tile kernels that differ in AOVs or visibility only share one gather_row)."""
    FLAT = features.shading == SHADE_FLAT
    GOURAUD = features.shading == SHADE_GOURAUD
    PHONG = features.shading == SHADE_PHONG
    TEXTURED = features.diffuse_texture
    COLORS = features.vertex_colors
    DETAIL = features.detail
    EMISSIVE = features.emission
    OCCLUSION = features.occlusion  # an ambient occlusion map scales some material's ka Ia
    UNLIT = features.unlit
    TWO_SIDED = features.double_sided
    BLEND = features.alpha_blend  # blended pixels carry their alpha (F_ALPHA)
    ALPHA_MAPS = BLEND and features.filters != 0  # some blended material may have an alpha map
    UVS = TEXTURED or DETAIL or EMISSIVE or OCCLUSION or ALPHA_MAPS
    SECOND_UV = features.second_uv  # occlusion or emission maps that read Geometry.uvs2
    DERIVATIVES = features.derivatives
    ENVIRONMENT = features.environment != ENV_NONE
    REFLECTED = features.environment == ENV_REFLECTED
    ADDITIVE = features.additive  # the F_ER..F_EB rows: reflection, emission, unlit colour
    MSAA = features.msaa
    TOKSVIG = features.toksvig  # normal maps in Phong shading: their filtered length widens highlights
    # (Inlined into the gather, the sampler made bilinear frames 15 % and anisotropic ones 5 %
    # faster, but the variants' first compiles 1.7 s and 0.8 s longer (EWA's 2 s): it stays a
    # call. Variants are many, in the tests above all.)
    sample = make_sample_texture(features.filters)
    # Every texture trilinear (the default): the diffuse lookup computes its level of detail
    # here and calls trilinear itself. Through sample_texture, a call whose four arrays and
    # eight scalars are passed on the stack, the same lookup took 40 % longer.
    DIRECT_TRILINEAR = TEXTURED and features.filters == 1 << FILTER_TRILINEAR
    environment_row, reflection = (make_environment_lookups(features.environment_format)
                                   if ENVIRONMENT else (None, None))
    perturb = (make_perturb_normal(features.normal_map, features.bump_map, sample,
                                   features.filters == 1 << FILTER_TRILINEAR)
               if DETAIL else None)

    @kernel
    def gather_row(y, x_begin, x_end, zbuf, sid, sid_base, first, shade_dx, shade_dy, bins,
                   grid, geometry, materials, textures, environment, lights, target, F, xs, mats,
                   tris):
        """Write the background of row y in [x_begin, x_end), and gather the visible pixels'
        shading inputs into F / xs / mats, clearing zbuf / sid behind it for the next unit.
        Returns how many were gathered. Also left per gathered pixel, for the tile kernel's
        AOVs: its eye depth (F row F_DEPTH), shading normal (F_NX..F_NZ) and triangle (tris).

        zbuf, sid: the span buffers (pixel x at sid_base + x); first: the first (or only) pass
        over the row, which writes the empty pixels; shade_dx, shade_dy: with MSAA,
        where each pixel's triangle is shaded, from the pixel centre (indexed like sid); the
        bundles as renderer/kernels/layout.py describes them; F (N_FIELDS, chunk) float64, xs,
        mats, tris (chunk,) int64 scratch.
        """
        # Every field read once, here: reading a bundle's field counts a reference (an atomic
        # operation on memory the other workers share), far too slow inside the pixel loop.
        # (Only the fields this variant uses: each read is a reference count, per call.)
        planes = bins.planes; sub_src = bins.sub_src
        faces = geometry.faces; rel_pos = geometry.rel_pos; normals = geometry.normals
        face_normals = geometry.face_normals; face_material = geometry.face_material
        table = materials.table
        color = target.color
        background = lights.background
        footprint = grid.footprint
        if UVS:
            uvs = geometry.uvs
            texels = textures.texels; levels = textures.levels; tex_info = textures.info
            tex_lod = textures.lod; max_aniso = textures.max_aniso
        if TEXTURED:
            material_texture = materials.texture
        if SECOND_UV:
            uvs2 = geometry.uvs2
        if COLORS:
            colors = geometry.colors
        if DETAIL:
            tangents = geometry.tangents
        if DETAIL or EMISSIVE or OCCLUSION or BLEND:
            map_tex = materials.map_tex
        if DETAIL or REFLECTED or OCCLUSION:
            map_scale = materials.map_scale
        if FLAT:
            face_light = geometry.face_light
        if GOURAUD:
            vertex_light = geometry.vertex_light
        if TWO_SIDED and not REFLECTED:
            eye = lights.eye
        if REFLECTED:
            env_texels = environment.texels; env_levels = environment.levels
            env_info = environment.info; env_params = environment.params
            eye = lights.eye
        py = y + 0.5
        n = 0
        x = x_begin
        while x < x_end:
            s = sid[sid_base + x]
            if s < 0:
                # A run of background: plain fills, which LLVM turns into wide stores.
                run_end = x + 1
                while run_end < x_end and sid[sid_base + run_end] < 0:
                    run_end += 1
                if not first:  # a later MSAA pass: nothing more to draw here
                    x = run_end
                    continue
                if ENVIRONMENT:
                    environment_row(y, x, run_end, grid, environment, color)
                else:
                    for r in range(x, run_end):
                        color[y, r, 0] = background[0]
                        color[y, r, 1] = background[1]
                        color[y, r, 2] = background[2]
                x = run_end
                continue
            # A run of pixels of one sub-triangle: its data is loaded once for the run.
            run_end = x + 1
            while run_end < x_end and sid[sid_base + run_end] == s:
                run_end += 1
            t = sub_src[s]
            pa0 = planes[s, 0, 0]; pb0 = planes[s, 0, 1]; pc0 = planes[s, 0, 2] + planes[s, 0, 1] * py
            pa1 = planes[s, 1, 0]; pb1 = planes[s, 1, 1]; pc1 = planes[s, 1, 2] + pb1 * py
            pa2 = planes[s, 2, 0]; pb2 = planes[s, 2, 1]; pc2 = planes[s, 2, 2] + pb2 * py
            # d/w: the depth is d = w (d/w), w itself in perspective
            pa3 = planes[s, 3, 0]; pb3 = planes[s, 3, 1]; pc3 = planes[s, 3, 2] + pb3 * py
            i0 = faces[t, 0]; i1 = faces[t, 1]; i2 = faces[t, 2]
            mat = face_material[t]
            kr0 = np.float64(table[mat, M_KD]); kg0 = np.float64(table[mat, M_KD + 1])
            kb0 = np.float64(table[mat, M_KD + 2])
            shin = table[mat, M_SHININESS]
            tex = material_texture[mat] if TEXTURED else -1
            tex_first = 0; tex_levels = 1; tex_ws = 0; tex_wt = 0
            if DIRECT_TRILINEAR and tex >= 0:  # the texture's row, read once per run
                tex_first = tex_info[tex, TI_FIRST]; tex_levels = tex_info[tex, TI_LEVELS]
                tex_ws = tex_info[tex, TI_WRAP_S]; tex_wt = tex_info[tex, TI_WRAP_T]
            normal_tex = -1
            bump_tex = -1
            if DETAIL:
                normal_tex = map_tex[mat, MAP_NORMAL]
                bump_tex = map_tex[mat, MAP_BUMP]
            detail = DETAIL and (normal_tex >= 0 or bump_tex >= 0)
            reflectivity = map_scale[mat, MAP_REFLECTIVITY] if REFLECTED else 0.0
            mipmapped = detail or reflectivity > 0.0
            if TEXTURED and tex >= 0 and tex_info[tex, TI_FILTER] >= FIRST_MIP_FILTER:
                mipmapped = True
            emission_tex = -1
            if EMISSIVE:
                emission_tex = map_tex[mat, MAP_EMISSION]
                if emission_tex >= 0 and tex_info[emission_tex, TI_FILTER] >= FIRST_MIP_FILTER:
                    mipmapped = True
                emr = np.float64(table[mat, M_EMISSION]); emg = np.float64(table[mat, M_EMISSION + 1])
                emb = np.float64(table[mat, M_EMISSION + 2])
            unlit = UNLIT and table[mat, M_UNLIT] > 0.0
            occlusion_tex = -1
            if OCCLUSION:
                occlusion_tex = map_tex[mat, MAP_OCCLUSION]
                if occlusion_tex >= 0 and tex_info[occlusion_tex, TI_FILTER] >= FIRST_MIP_FILTER:
                    mipmapped = True
                strength = np.float64(map_scale[mat, MAP_OCCLUSION])
            alpha_tex = -1
            if BLEND:
                alpha0 = np.float64(table[mat, M_ALPHA])
                if ALPHA_MAPS:
                    alpha_tex = map_tex[mat, MAP_ALPHA]
                    if alpha_tex >= 0 and tex_info[alpha_tex, TI_FILTER] >= FIRST_MIP_FILTER:
                        mipmapped = True
            uses_uv = tex >= 0 or detail or emission_tex >= 0 or occlusion_tex >= 0 or alpha_tex >= 0
            u0 = 0.0; u1 = 0.0; u2 = 0.0; v0 = 0.0; v1 = 0.0; v2 = 0.0
            if UVS and uses_uv:
                u0 = np.float64(uvs[i0, 0]); u1 = np.float64(uvs[i1, 0]); u2 = np.float64(uvs[i2, 0])
                v0 = np.float64(uvs[i0, 1]); v1 = np.float64(uvs[i1, 1]); v2 = np.float64(uvs[i2, 1])
            uv2 = 0  # the maps that read the second set (layout.UV2_* bits)
            s0 = 0.0; s1 = 0.0; s2 = 0.0; t0 = 0.0; t1 = 0.0; t2 = 0.0
            if SECOND_UV:
                uv2 = int(table[mat, M_UV_SETS])
                if uv2 != 0:
                    s0 = np.float64(uvs2[i0, 0]); s1 = np.float64(uvs2[i1, 0]); s2 = np.float64(uvs2[i2, 0])
                    t0 = np.float64(uvs2[i0, 1]); t1 = np.float64(uvs2[i1, 1]); t2 = np.float64(uvs2[i2, 1])
            if COLORS:
                c0r = np.float64(colors[i0, 0]); c0g = np.float64(colors[i0, 1]); c0b = np.float64(colors[i0, 2])
                c1r = np.float64(colors[i1, 0]); c1g = np.float64(colors[i1, 1]); c1b = np.float64(colors[i1, 2])
                c2r = np.float64(colors[i2, 0]); c2g = np.float64(colors[i2, 1]); c2b = np.float64(colors[i2, 2])
                if BLEND:
                    c0a = np.float64(colors[i0, 3]); c1a = np.float64(colors[i1, 3]); c2a = np.float64(colors[i2, 3])
            fnx = np.float64(face_normals[t, 0]); fny = np.float64(face_normals[t, 1]); fnz = np.float64(face_normals[t, 2])
            # Vertex attributes in locals: the stores below could alias them as far as LLVM knows.
            n0x = np.float64(normals[i0, 0]); n0y = np.float64(normals[i0, 1]); n0z = np.float64(normals[i0, 2])
            n1x = np.float64(normals[i1, 0]); n1y = np.float64(normals[i1, 1]); n1z = np.float64(normals[i1, 2])
            n2x = np.float64(normals[i2, 0]); n2y = np.float64(normals[i2, 1]); n2z = np.float64(normals[i2, 2])
            p0x = np.float64(rel_pos[i0, 0]); p0y = np.float64(rel_pos[i0, 1]); p0z = np.float64(rel_pos[i0, 2])
            p1x = np.float64(rel_pos[i1, 0]); p1y = np.float64(rel_pos[i1, 1]); p1z = np.float64(rel_pos[i1, 2])
            p2x = np.float64(rel_pos[i2, 0]); p2y = np.float64(rel_pos[i2, 1]); p2z = np.float64(rel_pos[i2, 2])
            flip = False
            if TWO_SIDED and table[mat, M_DOUBLE_SIDED] > 0.0:
                # Seen from behind (the view vector at a corner against the face normal): a
                # double-sided material is lit with its normals reversed, as glTF says.
                vx = eye[0] - eye[3] * p0x; vy = eye[1] - eye[3] * p0y; vz = eye[2] - eye[3] * p0z
                if fnx * vx + fny * vy + fnz * vz < 0.0:
                    flip = True
                    fnx = -fnx; fny = -fny; fnz = -fnz
                    n0x = -n0x; n0y = -n0y; n0z = -n0z
                    n1x = -n1x; n1y = -n1y; n1z = -n1z
                    n2x = -n2x; n2y = -n2y; n2z = -n2z
            back = 6 if flip else 0  # Gouraud: the light sums of the reversed normals
            for xr in range(x, run_end):
                sid[sid_base + xr] = -1
                zbuf[sid_base + xr] = 0.0
                px = xr + 0.5
                q0 = pc0; q1 = pc1; q2 = pc2
                if MSAA:  # shaded at the centroid of the samples it covers
                    px += shade_dx[sid_base + xr]
                    dy = shade_dy[sid_base + xr]
                    q0 += pb0 * dy; q1 += pb1 * dy; q2 += pb2 * dy
                w = 1.0 / (pa0 * px + q0)
                # Perspective-correct barycentrics in the source triangle: b_i = (b_i / w) / (1 / w).
                b1 = (pa1 * px + q1) * w
                b2 = (pa2 * px + q2) * w
                b0 = 1.0 - b1 - b2
                kr = kr0; kg = kg0; kb = kb0
                if COLORS:  # vertex colours multiply kd, at every shading frequency
                    kr *= b0 * c0r + b1 * c1r + b2 * c2r
                    kg *= b0 * c0g + b1 * c1g + b2 * c2g
                    kb *= b0 * c0b + b1 * c1b + b2 * c2b
                u = 0.0; v = 0.0
                dudx = 0.0; dvdx = 0.0; dudy = 0.0; dvdy = 0.0
                d1x = 0.0; d2x = 0.0; d1y = 0.0; d2y = 0.0
                if DERIVATIVES and mipmapped:
                    # Exact screen-space derivatives: b_i = P_i / Q with P_i, Q linear in x, y,
                    # so d b_i / dx = (P_i,x - b_i Q_x) w (and b_0 = 1 - b_1 - b_2).
                    d1x = (pa1 - b1 * pa0) * w; d2x = (pa2 - b2 * pa0) * w
                    d1y = (pb1 - b1 * pb0) * w; d2y = (pb2 - b2 * pb0) * w
                    if footprint != 1.0:  # a sample's footprint is a fraction of the pixel's
                        d1x *= footprint; d2x *= footprint; d1y *= footprint; d2y *= footprint
                if UVS and uses_uv:  # (the derivatives are 0 where no mip level is chosen)
                    u, v, dudx, dvdx, dudy, dvdy = uv_and_derivatives(
                        b0, b1, b2, u0, u1, u2, v0, v1, v2, d1x, d2x, d1y, d2y)
                # The second set, for the maps that read it (its own derivatives, mip levels).
                us = u; vs = v; dusdx = dudx; dvsdx = dvdx; dusdy = dudy; dvsdy = dvdy
                if SECOND_UV and uv2 != 0:
                    us, vs, dusdx, dvsdx, dusdy, dvsdy = uv_and_derivatives(
                        b0, b1, b2, s0, s1, s2, t0, t1, t2, d1x, d2x, d1y, d2y)
                if DIRECT_TRILINEAR and tex >= 0:  # sample_texture's trilinear path
                    _, _, _, _, fpx, fpy = footprint_in_texels(levels, tex_first, dudx, dvdx,
                                                               dudy, dvdy)
                    tex_level, tex_blend = footprint_levels(tex_lod, tex, tex_first, tex_levels,
                                                            max(fpx, fpy))
                    tr, tg, tb = trilinear_blend(texels, levels, tex_level, tex_blend, tex_ws,
                                                 tex_wt, u, v)
                    kr *= tr; kg *= tg; kb *= tb
                elif TEXTURED and tex >= 0:
                    tr, tg, tb, _ = sample(texels, levels, tex_info, tex_lod, tex, u, v, dudx,
                                           dvdx, dudy, dvdy, max_aniso)
                    kr *= tr; kg *= tg; kb *= tb
                if BLEND:  # the alpha map and the vertex alpha, as renderer/kernels/alpha.py
                    a = alpha0
                    if COLORS:
                        a *= b0 * c0a + b1 * c1a + b2 * c2a
                    if ALPHA_MAPS and alpha_tex >= 0:
                        ta, _, _, _ = sample(texels, levels, tex_info, tex_lod, alpha_tex, u, v, dudx,
                                             dvdx, dudy, dvdy, max_aniso)
                        a *= ta
                    F[F_ALPHA, n] = a
                if OCCLUSION:  # glTF: ka Ia times 1 + strength (ao - 1), ao the map's first channel
                    ao = 1.0
                    if occlusion_tex >= 0:
                        if SECOND_UV and uv2 & UV2_OCCLUSION:
                            ao, _, _, _ = sample(texels, levels, tex_info, tex_lod, occlusion_tex,
                                                 us, vs, dusdx, dvsdx, dusdy, dvsdy, max_aniso)
                        else:
                            ao, _, _, _ = sample(texels, levels, tex_info, tex_lod, occlusion_tex,
                                                 u, v, dudx, dvdx, dudy, dvdy, max_aniso)
                        ao = 1.0 + strength * (ao - 1.0)
                    F[F_AO, n] = ao
                if FLAT:
                    nx = fnx; ny = fny; nz = fnz
                    for c in range(6):
                        F[F_DR + c, n] = face_light[t, c]
                else:
                    nx = b0 * n0x + b1 * n1x + b2 * n2x
                    ny = b0 * n0y + b1 * n1y + b2 * n2y
                    nz = b0 * n0z + b1 * n1z + b2 * n2z
                    n2 = nx * nx + ny * ny + nz * nz
                    if n2 > 1e-24:
                        inv = 1.0 / math.sqrt(n2)
                        nx *= inv; ny *= inv; nz *= inv
                    else:  # opposite or zero vertex normals: fall back to the face's own
                        nx = fnx; ny = fny; nz = fnz
                    spread = 1.0  # the filtered normal map's length (1: its normals agree)
                    if DETAIL and detail:
                        tx = b0 * tangents[i0, 0] + b1 * tangents[i1, 0] + b2 * tangents[i2, 0]
                        ty = b0 * tangents[i0, 1] + b1 * tangents[i1, 1] + b2 * tangents[i2, 1]
                        tz = b0 * tangents[i0, 2] + b1 * tangents[i1, 2] + b2 * tangents[i2, 2]
                        hand = b0 * tangents[i0, 3] + b1 * tangents[i1, 3] + b2 * tangents[i2, 3]
                        nx, ny, nz, spread = perturb(nx, ny, nz, tx, ty, tz, hand, u, v, dudx, dvdx, dudy,
                                             dvdy, normal_tex, map_scale[mat, MAP_NORMAL], bump_tex,
                                             map_scale[mat, MAP_BUMP], texels, levels, tex_info,
                                             tex_lod, max_aniso)
                    if GOURAUD:
                        for c in range(6):
                            F[F_DR + c, n] = (b0 * vertex_light[i0, back + c]
                                              + b1 * vertex_light[i1, back + c]
                                              + b2 * vertex_light[i2, back + c])
                    if PHONG:
                        F[F_PX, n] = b0 * p0x + b1 * p1x + b2 * p2x
                        F[F_PY, n] = b0 * p0y + b1 * p1y + b2 * p2y
                        F[F_PZ, n] = b0 * p0z + b1 * p1z + b2 * p2z
                        F[F_SHIN, n] = shin
                        if TOKSVIG:
                            # Toksvig (2005): normals averaged by the mip filter to length L < 1
                            # spread the highlight as exponent s' = f s, f = L / (L + s (1 - L)),
                            # with its peak scaled by (1 + s') / (1 + s) to keep its energy.
                            scale = 1.0
                            if spread < 1.0:
                                f = spread / (spread + shin * (1.0 - spread))
                                F[F_SHIN, n] = shin * f
                                scale = (1.0 + shin * f) / (1.0 + shin)
                            F[F_SPEC, n] = scale
                if ADDITIVE:  # what combine adds on top of ka Ia + kd D + ks S
                    er = 0.0; eg = 0.0; eb = 0.0
                    if REFLECTED and reflectivity > 0.0:
                        # Flat shading's normal is constant over the face; the others interpolate.
                        smooth = 0.0 if FLAT else (-1.0 if flip else 1.0)  # n reversed: dn too
                        er, eg, eb = reflection(nx, ny, nz, smooth, b0, b1, b2, d1x, d2x, d1y, d2y,
                                                i0, i1, i2, rel_pos, normals, env_texels,
                                                env_levels, env_info, env_params, eye)
                        er *= reflectivity; eg *= reflectivity; eb *= reflectivity
                    if EMISSIVE:
                        qr = emr; qg = emg; qb = emb
                        if emission_tex >= 0:
                            eu = u; ev = v; eux = dudx; evx = dvdx; euy = dudy; evy = dvdy
                            if SECOND_UV and uv2 & UV2_EMISSION:
                                eu = us; ev = vs; eux = dusdx; evx = dvsdx; euy = dusdy; evy = dvsdy
                            tr, tg, tb, _ = sample(texels, levels, tex_info, tex_lod, emission_tex,
                                                   eu, ev, eux, evx, euy, evy, max_aniso)
                            qr *= tr; qg *= tg; qb *= tb
                        er += qr; eg += qg; eb += qb
                    if UNLIT and unlit:  # kd as it is: added here, with no kd D term
                        er += kr; eg += kg; eb += kb
                        kr = 0.0; kg = 0.0; kb = 0.0
                    F[F_ER, n] = er
                    F[F_EG, n] = eg
                    F[F_EB, n] = eb
                F[F_KR, n] = kr; F[F_KG, n] = kg; F[F_KB, n] = kb
                # The shading normal (the lights' input in Phong shading) and the depth: a few
                # stores, so that every AOV set shares this gather.
                F[F_NX, n] = nx; F[F_NY, n] = ny; F[F_NZ, n] = nz
                q3 = pc3
                if MSAA:
                    q3 += pb3 * shade_dy[sid_base + xr]
                F[F_DEPTH, n] = w * (pa3 * px + q3)
                xs[n] = xr
                mats[n] = mat
                tris[n] = t
                n += 1
            x = run_end
        return n

    return gather_row
