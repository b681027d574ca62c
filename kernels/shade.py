"""Shade stage: the Blinn-Phong model of DESIGN.md §2, evaluated per face (flat), per vertex
(Gouraud) or per pixel (Phong, inside kernels.tiles).

All positions are camera-relative world coordinates (the eye is at the origin), so the view
vector of a point p is -p / |p|. Lights: light_vec (L, 3) float32 holds a point light's
camera-relative position, or a directional light's unit vector towards the light;
light_rgb (L, 3) float32 intensity; light_kind (L,) int32, 0 = point, 1 = directional.

The model is split into light sums so that textures can modulate kd per pixel in every frequency:
  D = sum I/r² max(0, n.l),  S = sum I/r² max(0, n.h)^p,  L = ka Ia + kd D + ks S.
"""
import math

import numba as nb
import numpy as np

LIGHT_POINT = 0
LIGHT_DIRECTIONAL = 1
MIN_R2 = 1e-20  # a light on the surface gives a huge but finite I/r²


@nb.njit(cache=True, inline="always")
def light_sums(px, py, pz, nx, ny, nz, shininess, light_vec, light_rgb, light_kind):
    """(Dr, Dg, Db, Sr, Sg, Sb) at camera-relative point p with unit normal n (float64 scalars)."""
    dr = 0.0; dg = 0.0; db = 0.0
    sr = 0.0; sg = 0.0; sb = 0.0
    v2 = px * px + py * py + pz * pz
    inv_v = 1.0 / math.sqrt(v2) if v2 > 0.0 else 0.0
    vx = -px * inv_v; vy = -py * inv_v; vz = -pz * inv_v
    p32 = np.float32(shininess)
    for k in range(light_kind.shape[0]):
        if light_kind[k] == LIGHT_POINT:
            lx = light_vec[k, 0] - px
            ly = light_vec[k, 1] - py
            lz = light_vec[k, 2] - pz
            r2 = max(lx * lx + ly * ly + lz * lz, MIN_R2)
            inv_r = 1.0 / math.sqrt(r2)
            lx *= inv_r; ly *= inv_r; lz *= inv_r
            att = inv_r * inv_r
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
            # float32 pow is about three times faster than float64 and exact to ~1e-7 relative.
            cos_h = np.float32(ndh / math.sqrt(hx * hx + hy * hy + hz * hz))
            spec = att * np.float64(math.pow(cos_h, p32))
        elif shininess == 0.0:
            spec = att  # max(0, n.h)^0 = 1, as pow(0, 0) is
        dr += light_rgb[k, 0] * diff; dg += light_rgb[k, 1] * diff; db += light_rgb[k, 2] * diff
        sr += light_rgb[k, 0] * spec; sg += light_rgb[k, 1] * spec; sb += light_rgb[k, 2] * spec
    return dr, dg, db, sr, sg, sb


@nb.njit(parallel=True, cache=True)
def shade_vertices(rel_pos, normals, vertex_material, materials, light_vec, light_rgb, light_kind,
                   out):
    """Gouraud: light sums at every vertex. rel_pos, normals (n, 3) float32; vertex_material (n,)
    int32; materials (k, 10) float32 (ka, kd, ks, shininess); out (n, 6) float32 (D, S)."""
    for i in nb.prange(rel_pos.shape[0]):
        p = materials[vertex_material[i], 9]
        d = light_sums(np.float64(rel_pos[i, 0]), np.float64(rel_pos[i, 1]), np.float64(rel_pos[i, 2]),
                       np.float64(normals[i, 0]), np.float64(normals[i, 1]), np.float64(normals[i, 2]),
                       np.float64(p), light_vec, light_rgb, light_kind)
        for c in range(6):
            out[i, c] = d[c]


@nb.njit(parallel=True, cache=True)
def shade_faces(rel_pos, faces, face_normals, face_material, materials, light_vec, light_rgb,
                light_kind, out):
    """Flat: light sums once per triangle, at its centroid with its face normal.
    faces (m, 3) int32; face_normals (m, 3) float32; face_material (m,) int32; out (m, 6) float32."""
    for t in nb.prange(faces.shape[0]):
        i0 = faces[t, 0]; i1 = faces[t, 1]; i2 = faces[t, 2]
        cx = (np.float64(rel_pos[i0, 0]) + rel_pos[i1, 0] + rel_pos[i2, 0]) / 3.0
        cy = (np.float64(rel_pos[i0, 1]) + rel_pos[i1, 1] + rel_pos[i2, 1]) / 3.0
        cz = (np.float64(rel_pos[i0, 2]) + rel_pos[i1, 2] + rel_pos[i2, 2]) / 3.0
        p = materials[face_material[t], 9]
        d = light_sums(cx, cy, cz, np.float64(face_normals[t, 0]), np.float64(face_normals[t, 1]),
                       np.float64(face_normals[t, 2]), np.float64(p), light_vec, light_rgb, light_kind)
        for c in range(6):
            out[t, c] = d[c]
