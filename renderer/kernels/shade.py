"""Shade stage: the Blinn-Phong model of docs/conventions.md#blinn-phong-shading, evaluated per
face (flat), per vertex (Gouraud) or per pixel (Phong, inside kernels.tiles).

All positions are camera-relative world coordinates (world orientation, the camera's position at
the origin). The view vector of a point p is v = normalize(e - e_w p) with eye = (e, e_w) (4,)
float64 the eye in homogeneous coordinates: (0, 0, 0, 1) for a perspective camera, so that
v = -p / |p|, and (b, 0) for an orthographic one, b its unit back axis (a point at infinity), so
that v = b at every point. Lights: light_vec (L, LIGHT_FIELDS) float32 holds (the LV_* columns of
renderer/kernels/layout.py) a positional light's camera-relative position, or a directional
light's unit vector towards the light, and a spot light's axis and cone; light_rgb (L, 3)
float32 intensity; light_kind (L,) int32 LIGHT_POINT, LIGHT_DIRECTIONAL or LIGHT_SPOT.

A spot light is a point light times glTF's smooth cone falloff (KHR_lights_punctual):
  c = clamp(cos(axis, -l) * scale + offset, 0, 1)²,  scale = 1 / max(1e-3, cos inner - cos outer),
  offset = -cos(outer) scale,
so c = 0 outside the outer cone, 1 inside the inner one, and smooth between.

The model is split into light sums so that textures can modulate kd per pixel in every frequency:
  D = sum I/r² max(0, n.l),  S = sum I/r² max(0, n.h)^p,  L = ka Ia + kd D + ks S.
"""
import math

import numba as nb
import numpy as np

from .shade_pow import pow_unit
from .jit import kernel

from .layout import (LIGHT_DIRECTIONAL, LIGHT_POINT, LIGHT_SPOT, LV_CONE_OFFSET,  # noqa: F401
                     LV_CONE_SCALE, LV_DIRECTION, M_DOUBLE_SIDED, M_SHININESS)
MIN_R2 = 1e-20  # a light on the surface gives a huge but finite I/r²


@kernel(inline=True)
def light_sums(px, py, pz, nx, ny, nz, shininess, light_vec, light_rgb, light_kind, eye):
    """(Dr, Dg, Db, Sr, Sg, Sb) at camera-relative point p with unit normal n (float64 scalars),
    seen from the homogeneous eye (4,) float64."""
    dr = 0.0; dg = 0.0; db = 0.0
    sr = 0.0; sg = 0.0; sb = 0.0
    ew = eye[3]
    vx = eye[0] - ew * px; vy = eye[1] - ew * py; vz = eye[2] - ew * pz
    v2 = vx * vx + vy * vy + vz * vz
    inv_v = 1.0 / math.sqrt(v2) if v2 > 0.0 else 0.0
    vx *= inv_v; vy *= inv_v; vz *= inv_v
    for k in range(light_kind.shape[0]):
        if light_kind[k] != LIGHT_DIRECTIONAL:
            lx = light_vec[k, 0] - px
            ly = light_vec[k, 1] - py
            lz = light_vec[k, 2] - pz
            r2 = max(lx * lx + ly * ly + lz * lz, MIN_R2)
            inv_r = 1.0 / math.sqrt(r2)
            lx *= inv_r; ly *= inv_r; lz *= inv_r
            att = inv_r * inv_r
            if light_kind[k] == LIGHT_SPOT:
                cd = -(light_vec[k, LV_DIRECTION] * lx + light_vec[k, LV_DIRECTION + 1] * ly
                       + light_vec[k, LV_DIRECTION + 2] * lz)
                c = min(max(cd * light_vec[k, LV_CONE_SCALE] + light_vec[k, LV_CONE_OFFSET], 0.0), 1.0)
                att *= c * c
        else:
            lx = np.float64(light_vec[k, 0])
            ly = np.float64(light_vec[k, 1])
            lz = np.float64(light_vec[k, 2])
            att = 1.0
        ndl = nx * lx + ny * ly + nz * lz
        diff = att * max(ndl, 0.0)
        hx = lx + vx; hy = ly + vy; hz = lz + vz
        ndh = nx * hx + ny * hy + nz * hz
        spec = 0.0
        if ndh > 0.0:
            spec = att * math.pow(min(ndh / math.sqrt(hx * hx + hy * hy + hz * hz), 1.0), shininess)
        elif shininess == 0.0:
            spec = att  # max(0, n.h)^0 = 1, as pow(0, 0) is
        dr += light_rgb[k, 0] * diff; dg += light_rgb[k, 1] * diff; db += light_rgb[k, 2] * diff
        sr += light_rgb[k, 0] * spec; sg += light_rgb[k, 1] * spec; sb += light_rgb[k, 2] * spec
    return dr, dg, db, sr, sg, sb


@kernel(parallel=True)
def shade_vertices(rel_pos, normals, vertex_material, materials, light_vec, light_rgb, light_kind,
                   eye, out):
    """Gouraud: light sums at every vertex. rel_pos, normals (n, 3) float32; vertex_material (n,)
    int32; materials (k, MATERIAL_FIELDS) float32 (layout.M_*); eye (4,) float64 the homogeneous
    eye; out (n, 6) float32 (D, S), or (n, 12) with the sums of the reversed normal after them
    for the vertices of double-sided materials (their back faces' light; zeros elsewhere)."""
    both = out.shape[1] >= 12 and materials.shape[1] > M_DOUBLE_SIDED
    for i in nb.prange(rel_pos.shape[0]):
        mat = vertex_material[i]
        p = materials[mat, M_SHININESS]
        px = np.float64(rel_pos[i, 0]); py = np.float64(rel_pos[i, 1]); pz = np.float64(rel_pos[i, 2])
        nx = np.float64(normals[i, 0]); ny = np.float64(normals[i, 1]); nz = np.float64(normals[i, 2])
        d = light_sums(px, py, pz, nx, ny, nz, np.float64(p), light_vec, light_rgb, light_kind, eye)
        for c in range(6):
            out[i, c] = d[c]
        if both:
            if materials[mat, M_DOUBLE_SIDED] > 0.0:
                d = light_sums(px, py, pz, -nx, -ny, -nz, np.float64(p), light_vec, light_rgb,
                               light_kind, eye)
                for c in range(6):
                    out[i, 6 + c] = d[c]
            else:
                for c in range(6):
                    out[i, 6 + c] = 0.0


@kernel(parallel=True)
def shade_faces(rel_pos, faces, face_normals, face_material, materials, light_vec, light_rgb,
                light_kind, eye, out):
    """Flat: light sums once per triangle, at its centroid with its face normal.
    faces (m, 3) int32; face_normals (m, 3) float32; face_material (m,) int32; eye (4,) float64
    the homogeneous eye; out (m, 6) float32."""
    for t in nb.prange(faces.shape[0]):
        i0 = faces[t, 0]; i1 = faces[t, 1]; i2 = faces[t, 2]
        cx = (np.float64(rel_pos[i0, 0]) + rel_pos[i1, 0] + rel_pos[i2, 0]) / 3.0
        cy = (np.float64(rel_pos[i0, 1]) + rel_pos[i1, 1] + rel_pos[i2, 1]) / 3.0
        cz = (np.float64(rel_pos[i0, 2]) + rel_pos[i1, 2] + rel_pos[i2, 2]) / 3.0
        mat = face_material[t]
        p = materials[mat, M_SHININESS]
        nx = np.float64(face_normals[t, 0]); ny = np.float64(face_normals[t, 1])
        nz = np.float64(face_normals[t, 2])
        if materials.shape[1] > M_DOUBLE_SIDED and materials[mat, M_DOUBLE_SIDED] > 0.0:
            # seen from behind: a double-sided material is lit with its normal reversed
            if nx * (eye[0] - eye[3] * cx) + ny * (eye[1] - eye[3] * cy) + nz * (eye[2] - eye[3] * cz) < 0.0:
                nx = -nx; ny = -ny; nz = -nz
        d = light_sums(cx, cy, cz, nx, ny, nz, np.float64(p), light_vec, light_rgb, light_kind, eye)
        for c in range(6):
            out[t, c] = d[c]


# Rows of the per-worker span scratch `F` (float64, (N_FIELDS, span width)) that
# light_sums_span reads and writes: the surface point, its normal and shininess in, the light
# sums out, the rest scratch.
F_PX, F_PY, F_PZ, F_NX, F_NY, F_NZ, F_SHIN = 0, 1, 2, 3, 4, 5, 6
F_KR, F_KG, F_KB = 7, 8, 9
F_DR, F_DG, F_DB, F_SR, F_SG, F_SB = 10, 11, 12, 13, 14, 15
F_VX, F_VY, F_VZ, F_COS, F_ATT, F_POW, F_TMP = 16, 17, 18, 19, 20, 21, 22
F_ER, F_EG, F_EB = 23, 24, 25  # the environment's reflection, already weighted
F_SPEC = 26  # Toksvig's scale of the specular sum, where a filtered normal map lowered the exponent
F_AO = 27  # the ambient term's occlusion factor
F_DEPTH = 28  # the pixel's eye depth (for the depth AOV)
F_ALPHA = 29  # a blended pixel's alpha (renderer/kernels/blend.py composites with it)
N_FIELDS = 30


@kernel
def light_sums_span(n, F, light_vec, light_rgb, light_kind, eye, scratch_i, specular):
    """Light sums D and S (F rows F_DR..F_SB) for the n surface points in F (rows F_PX..F_SHIN),
    the same model as light_sums, in loops without branches or calls so that they vectorise.
    Called once per span of pixels, as a kernel of its own that every Phong variant shares.
    eye: (4,) float64 the homogeneous eye; scratch_i: (>= n,) int64. specular False (no material has ks > 0) leaves S at zero without
    computing view vectors, half vectors or powers."""
    for i in range(n):
        F[F_DR, i] = 0.0; F[F_DG, i] = 0.0; F[F_DB, i] = 0.0
        F[F_SR, i] = 0.0; F[F_SG, i] = 0.0; F[F_SB, i] = 0.0
    if specular:
        ex = eye[0]; ey = eye[1]; ez = eye[2]; ew = eye[3]
        for i in range(n):
            x = ex - ew * F[F_PX, i]; y = ey - ew * F[F_PY, i]; z = ez - ew * F[F_PZ, i]
            inv_v = 1.0 / np.sqrt(max(x * x + y * y + z * z, 1e-300))
            F[F_VX, i] = x * inv_v
            F[F_VY, i] = y * inv_v
            F[F_VZ, i] = z * inv_v
    for k in range(light_kind.shape[0]):
        Lx = np.float64(light_vec[k, 0]); Ly = np.float64(light_vec[k, 1]); Lz = np.float64(light_vec[k, 2])
        Ir = np.float64(light_rgb[k, 0]); Ig = np.float64(light_rgb[k, 1]); Ib = np.float64(light_rgb[k, 2])
        point = light_kind[k] != LIGHT_DIRECTIONAL
        spot = light_kind[k] == LIGHT_SPOT
        Ax = 0.0; Ay = 0.0; Az = 0.0; cone_scale = 0.0; cone_offset = 1.0
        if spot:
            Ax = np.float64(light_vec[k, LV_DIRECTION]); Ay = np.float64(light_vec[k, LV_DIRECTION + 1])
            Az = np.float64(light_vec[k, LV_DIRECTION + 2])
            cone_scale = np.float64(light_vec[k, LV_CONE_SCALE])
            cone_offset = np.float64(light_vec[k, LV_CONE_OFFSET])
        for i in range(n):
            if point:
                lx = Lx - F[F_PX, i]; ly = Ly - F[F_PY, i]; lz = Lz - F[F_PZ, i]
                r2 = max(lx * lx + ly * ly + lz * lz, MIN_R2)
                inv_r = 1.0 / np.sqrt(r2)
                lx *= inv_r; ly *= inv_r; lz *= inv_r
                att = inv_r * inv_r
                if spot:  # per light, so LLVM hoists the test out of the loop
                    c = min(max(-(Ax * lx + Ay * ly + Az * lz) * cone_scale + cone_offset, 0.0), 1.0)
                    att *= c * c
            else:
                lx = Lx; ly = Ly; lz = Lz
                att = 1.0
            nx = F[F_NX, i]; ny = F[F_NY, i]; nz = F[F_NZ, i]
            diff = att * max(nx * lx + ny * ly + nz * lz, 0.0)
            F[F_DR, i] += Ir * diff; F[F_DG, i] += Ig * diff; F[F_DB, i] += Ib * diff
            if not specular:
                continue
            hx = lx + F[F_VX, i]; hy = ly + F[F_VY, i]; hz = lz + F[F_VZ, i]
            # |h| = 0 only where n.h = 0 too; the floor keeps 0 * inf out.
            inv_h = 1.0 / np.sqrt(max(hx * hx + hy * hy + hz * hz, 1e-300))
            F[F_COS, i] = min(max((nx * hx + ny * hy + nz * hz) * inv_h, 0.0), 1.0)
            F[F_ATT, i] = att
        if not specular:
            continue
        pow_unit(F[F_COS], F[F_SHIN], F[F_POW], n, scratch_i, F[F_TMP])
        for i in range(n):
            spec = F[F_ATT, i] * F[F_POW, i]
            F[F_SR, i] += Ir * spec; F[F_SG, i] += Ig * spec; F[F_SB, i] += Ib * spec
