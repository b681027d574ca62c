"""An independent reference renderer: plain numpy, float64, ray casting.

It shares no code with `renderer/kernels/` or `renderer/flatten.py` / `renderer/render.py`; it only reads
the public attributes of the scene objects (duck typing: anything with the same attributes works):

    scene.meshes      list of (mesh, pose 4x4)      mesh.vertices, .faces, .normals, .uvs, .material,
                                                    .colors (n, 3|4) linear, multiplying kd (optional)
    scene.lights      PointLight(.position, .intensity) / DirectionalLight(.direction, .intensity) /
                      SpotLight(.position, .direction, .intensity, .inner_cone, .outer_cone)
    scene.ambient     Ia (3,)        scene.background (3,)
    material          .ambient, .diffuse, .specular, .shininess, .diffuse_texture, and optionally
                      .emission (3,), .emission_texture, .unlit, .double_sided,
                      .occlusion_texture, .occlusion_strength (ka Ia times 1 + s (ao - 1)),
                      .alpha, .alpha_mode "opaque" | "mask" | "blend", .alpha_cutoff,
                      .occlusion_uv_set, .emission_uv_set (1: the mesh's .uvs2)
    texture           .texels (H, W, 3) linear, row 0 at v = 0; .wrap "repeat" | "clamp" | "mirror";
                      .alpha (H, W) or None
    camera            .pose (camera-to-world), .yfov, .znear, .zfar (None = infinite); an
                      orthographic camera has .projection == "orthographic" and .xmag, .ymag

Conventions (docs/conventions.md): the ray of pixel (i, j) goes through its centre, NDC
x = 2(i + 0.5)/W - 1, y = 1 - 2(j + 0.5)/H, row 0 at the top; the camera looks down its local -Z.
A hit counts when its eye depth (-z_eye) lies in [znear, zfar]; the nearest hit wins, and on an
exact tie the lower triangle index. Ray-triangle barycentrics are the true 3-D (perspective-correct)
ones.

Alpha (docs/conventions.md#alpha): a hit's alpha is the material's alpha times its diffuse
texture's alpha (bilinear) times the interpolated vertex alpha. A "mask" hit whose alpha is below
the cutoff is no hit at all; "blend" hits in front of the nearest other hit are composited over
it, c = a s + (1 - a) c, from the farthest to the nearest along each ray (the exact per-pixel
order, where the renderer sorts per tile). An orthographic camera casts parallel rays along its -Z, from the points (x xmag, y ymag, 0)
of its local frame, and its view vector is its +Z axis everywhere. Shading is the Blinn-Phong model of §2 without extra clamps, at flat / Gouraud / Phong frequency.
"""
from __future__ import annotations

import math

import numpy as np

# Slack on the barycentric inside test, so that a sample lying exactly on a shared edge is never
# missed by both neighbours through rounding (the reference then counts it for both and the depth
# test, then the lower index, decides).
_BARY_EPS = 1e-12


def _normalize(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row-wise unit vectors and a mask of rows whose length was > 0 (zero rows stay zero)."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    ok = n[..., 0] > 0
    out = np.zeros_like(v)
    np.divide(v, n, out=out, where=n > 0)
    return out, ok


def _gather_scene(scene):
    """World-space triangle soup: positions (T,3,3), corner normals (T,3,3), face normals (T,3)
    (unit cross(v1 - v0, v2 - v0), negated under a mirroring pose; zero when degenerate),
    uvs (T,3,2) or None per triangle (has_uv mask), per-triangle material index, the materials,
    and corner colours (T,3,4) RGBA (ones for meshes without vertex colours, alpha 1 for RGB)."""
    pos, cnorm, fnorm, uvs, has_uv, mat_id, colors = [], [], [], [], [], [], []
    materials = []
    for mesh, pose in scene.meshes:
        faces = np.asarray(mesh.faces, dtype=np.int64).reshape(-1, 3)
        if len(faces) == 0:
            continue
        pose = np.asarray(pose, dtype=np.float64)
        verts = np.asarray(mesh.vertices, dtype=np.float64)
        vw = verts @ pose[:3, :3].T + pose[:3, 3]
        tri = vw[faces]                                        # (m, 3, 3)
        fn_raw = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        if np.linalg.det(pose[:3, :3]) < 0:
            # A mirroring pose reverses the winding (glTF: a negative determinant makes the faces
            # clockwise); the face normal stays the transformed model-space one.
            fn_raw = -fn_raw
        fn, _ = _normalize(fn_raw)
        if mesh.normals is not None:
            nm = np.linalg.inv(pose[:3, :3]).T
            vn, vok = _normalize(np.asarray(mesh.normals, dtype=np.float64) @ nm.T)
        else:
            weighting = getattr(mesh, "normal_weighting", "uniform")
            acc = np.zeros_like(vw)
            if weighting == "uniform":
                w = np.ones((len(faces), 3))
                contrib = fn
            elif weighting == "area":
                w = np.ones((len(faces), 3))
                contrib = fn_raw                               # |cross| = 2 * area
            elif weighting == "angle":
                w = np.zeros((len(faces), 3))
                for k in range(3):
                    a, _ = _normalize(tri[:, (k + 1) % 3] - tri[:, k])
                    b, _ = _normalize(tri[:, (k + 2) % 3] - tri[:, k])
                    w[:, k] = np.arccos(np.clip(np.sum(a * b, axis=1), -1.0, 1.0))
                contrib = fn
            else:
                raise ValueError(f"unknown normal weighting {weighting!r}")
            for k in range(3):
                np.add.at(acc, faces[:, k], contrib * w[:, k:k + 1])
            vn, vok = _normalize(acc)
        cn = vn[faces]                                         # (m, 3, 3)
        cok = vok[faces]                                       # (m, 3)
        # A zero-length vertex normal falls back to this triangle's face normal (zero if degenerate).
        cn = np.where(cok[..., None], cn, fn[:, None, :])
        pos.append(tri)
        cnorm.append(cn)
        fnorm.append(fn)
        if mesh.uvs is not None:
            uvs.append(np.asarray(mesh.uvs, dtype=np.float64)[faces])
            has_uv.append(np.ones(len(faces), bool))
        else:
            uvs.append(np.zeros((len(faces), 3, 2)))
            has_uv.append(np.zeros(len(faces), bool))
        vc = getattr(mesh, "colors", None)
        if vc is not None:
            vc = np.asarray(vc, dtype=np.float64)
            if vc.shape[1] == 3:
                vc = np.concatenate([vc, np.ones((len(vc), 1))], axis=1)
        colors.append(vc[faces] if vc is not None else np.ones((len(faces), 3, 4)))
        materials.append(mesh.material)
        mat_id.append(np.full(len(faces), len(materials) - 1, np.int64))
    if not pos:
        z3 = np.zeros((0, 3, 3))
        return (z3, z3, np.zeros((0, 3)), np.zeros((0, 3, 2)), np.zeros(0, bool), np.zeros(0, np.int64),
                [], np.zeros((0, 3, 4)))
    return (np.concatenate(pos), np.concatenate(cnorm), np.concatenate(fnorm), np.concatenate(uvs),
            np.concatenate(has_uv), np.concatenate(mat_id), materials, np.concatenate(colors))


def _second_uvs(scene):
    """(uvs2 (T, 3, 2), has (T,)) per triangle, in _gather_scene's order: each mesh's .uvs2
    (a second UV set, read by occlusion and emission maps whose *_uv_set is 1)."""
    uvs, has = [], []
    for mesh, _ in scene.meshes:
        faces = np.asarray(mesh.faces, dtype=np.int64).reshape(-1, 3)
        if len(faces) == 0:
            continue
        second = getattr(mesh, "uvs2", None)
        uvs.append(np.asarray(second, np.float64)[faces] if second is not None else np.zeros((len(faces), 3, 2)))
        has.append(np.full(len(faces), second is not None))
    if not uvs:
        return np.zeros((0, 3, 2)), np.zeros(0, bool)
    return np.concatenate(uvs), np.concatenate(has)


def pixel_rays(camera, width: int, height: int) -> np.ndarray:
    """Eye-space ray directions (H, W, 3) through the pixel centres, scaled so that z = -1
    (so the ray parameter t equals the eye depth -z_eye)."""
    t = math.tan(camera.yfov / 2.0)
    aspect = width / height
    x = 2.0 * (np.arange(width) + 0.5) / width - 1.0
    y = 1.0 - 2.0 * (np.arange(height) + 0.5) / height
    d = np.empty((height, width, 3))
    d[..., 0] = (x * t * aspect)[None, :]
    d[..., 1] = (y * t)[:, None]
    d[..., 2] = -1.0
    return d


def snap_triangles(tris_eye: np.ndarray, camera, width: int, height: int, bits: int) -> np.ndarray:
    """Emulate a rasteriser's sub-pixel snapping (docs/conventions.md#coverage-and-the-fill-rule:
    8 bits): move every vertex of the triangles that lie wholly beyond znear, within its
    eye-depth plane, so that its screen position falls on the 1/2^bits pixel grid. Casting rays at the moved triangle then gives exactly the
    coverage, perspective-correct barycentrics and depth of a rasteriser working from the snapped
    screen positions. Triangles that reach znear (which a rasteriser clips first) are left alone."""
    out = tris_eye.copy()
    depth = -tris_eye[..., 2]
    front = np.all(depth > camera.znear, axis=1)
    tan_y = math.tan(camera.yfov / 2.0)
    tan_x = tan_y * width / height
    scale = float(2 ** bits)
    d = depth[front]
    sx = (tris_eye[front, :, 0] / d / tan_x + 1.0) * 0.5 * width
    sy = (1.0 - tris_eye[front, :, 1] / d / tan_y) * 0.5 * height
    sx = np.floor(sx * scale + 0.5) / scale
    sy = np.floor(sy * scale + 0.5) / scale
    out[front, :, 0] = (2.0 * sx / width - 1.0) * tan_x * d
    out[front, :, 1] = (1.0 - 2.0 * sy / height) * tan_y * d
    return out


def cast(scene_tris_eye: np.ndarray, camera, width: int, height: int):
    """Nearest-hit ray casting of eye-space triangles (T, 3, 3).

    Returns triangle id (H, W) int64 (-1 = none), depth t (H, W), barycentrics (H, W, 3) and the
    screen-space gradient (H, W, 2) of 1/depth of the hit triangle's plane, per pixel in x (right)
    and y (down)."""
    H, W = height, width
    D = pixel_rays(camera, W, H)
    best_t = np.full((H, W), np.inf)
    best_id = np.full((H, W), -1, np.int64)
    best_b = np.zeros((H, W, 3))
    inv_grad = np.zeros((len(scene_tris_eye), 2))
    znear = float(camera.znear)
    zfar = math.inf if camera.zfar is None else float(camera.zfar)
    tan_y = math.tan(camera.yfov / 2.0)
    tan_x = tan_y * W / H
    for k in range(len(scene_tris_eye)):
        v0, v1, v2 = scene_tris_eye[k]
        depth = -np.array([v0[2], v1[2], v2[2]])
        if depth.max() < znear or depth.min() > zfar:
            continue
        if depth.min() <= znear:
            i0, i1, j0, j1 = 0, W - 1, 0, H - 1
        else:
            tri = scene_tris_eye[k]
            sx = (tri[:, 0] / depth / tan_x + 1.0) * 0.5 * W        # continuous pixel coordinates
            sy = (1.0 - tri[:, 1] / depth / tan_y) * 0.5 * H
            # pixel centres c = i + 0.5 inside [min, max], one pixel of margin
            i0 = max(int(math.floor(sx.min() - 0.5)) - 1, 0)
            i1 = min(int(math.ceil(sx.max() - 0.5)) + 1, W - 1)
            j0 = max(int(math.floor(sy.min() - 0.5)) - 1, 0)
            j1 = min(int(math.ceil(sy.max() - 0.5)) + 1, H - 1)
            if i0 > i1 or j0 > j1:
                continue
        e1 = v1 - v0
        e2 = v2 - v0
        tvec = -v0                                   # ray origin is the eye (0, 0, 0)
        # Möller–Trumbore with the origin fixed: every term is linear in the direction d.
        c_det = np.cross(e2, e1)                     # det = e1 . (d x e2) = d . (e2 x e1)
        a_u = np.cross(e2, tvec)                     # u*det = tvec . (d x e2) = d . (e2 x tvec)
        b_v = np.cross(tvec, e1)                     # v*det = d . (tvec x e1)
        t_num = float(np.dot(e2, b_v))               # t*det = e2 . (tvec x e1)
        if t_num != 0:
            # 1/t = (d . c_det) / t_num and d is affine in the pixel position
            inv_grad[k, 0] = c_det[0] * 2.0 * tan_x / W / t_num
            inv_grad[k, 1] = -c_det[1] * 2.0 * tan_y / H / t_num
        d = D[j0:j1 + 1, i0:i1 + 1]
        det = d @ c_det
        ok = det != 0
        if not ok.any():
            continue
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
            u = (d @ a_u) * inv
            v = (d @ b_v) * inv
            t = t_num * inv
        hit = ok & (u >= -_BARY_EPS) & (v >= -_BARY_EPS) & (u + v <= 1.0 + _BARY_EPS)
        hit &= (t >= znear) & (t <= zfar)
        sub_t = best_t[j0:j1 + 1, i0:i1 + 1]
        hit &= t < sub_t                             # strict: lower index wins exact ties
        if not hit.any():
            continue
        sub_t[hit] = t[hit]
        best_id[j0:j1 + 1, i0:i1 + 1][hit] = k
        sb = best_b[j0:j1 + 1, i0:i1 + 1]
        sb[hit, 0] = 1.0 - u[hit] - v[hit]
        sb[hit, 1] = u[hit]
        sb[hit, 2] = v[hit]
    best_t[best_id < 0] = 0.0
    grad = np.where((best_id >= 0)[..., None], inv_grad[np.maximum(best_id, 0)], 0.0)
    return best_id, best_t, best_b, grad


def _orthographic(camera) -> bool:
    return getattr(camera, "projection", "perspective") == "orthographic"


def cast_orthographic(scene_tris_eye: np.ndarray, camera, width: int, height: int):
    """`cast` for an orthographic camera: the ray of a pixel starts at (x xmag, y ymag, 0) in eye
    space (x, y its centre's NDC) and runs along -Z, so a triangle's hit is where the pixel's
    (x, y) lies in the triangle's projection onto the image plane, with the 2-D barycentrics
    of that projection (the 3-D ones: the projection is affine) and depth t = sum b_i d_i."""
    H, W = height, width
    xe = (2.0 * (np.arange(W) + 0.5) / W - 1.0) * camera.xmag
    ye = (1.0 - 2.0 * (np.arange(H) + 0.5) / H) * camera.ymag
    X, Y = np.meshgrid(xe, ye)
    best_t = np.full((H, W), np.inf)
    best_id = np.full((H, W), -1, np.int64)
    best_b = np.zeros((H, W, 3))
    best_g = np.zeros((H, W, 2))
    znear = float(camera.znear)
    zfar = math.inf if camera.zfar is None else float(camera.zfar)
    for k in range(len(scene_tris_eye)):
        v = scene_tris_eye[k]
        depth = -v[:, 2]
        if depth.max() < znear or depth.min() > zfar:
            continue
        (x0, y0), (x1, y1), (x2, y2) = v[:, :2]
        det = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if det == 0:
            continue
        b1 = ((X - x0) * (y2 - y0) - (x2 - x0) * (Y - y0)) / det
        b2 = ((x1 - x0) * (Y - y0) - (X - x0) * (y1 - y0)) / det
        b0 = 1.0 - b1 - b2
        t = b0 * depth[0] + b1 * depth[1] + b2 * depth[2]
        hit = (b0 >= -_BARY_EPS) & (b1 >= -_BARY_EPS) & (b2 >= -_BARY_EPS)
        hit &= (t >= znear) & (t <= zfar) & (t < best_t)
        if not hit.any():
            continue
        best_t[hit] = t[hit]
        best_id[hit] = k
        best_b[hit] = np.stack([b0[hit], b1[hit], b2[hit]], axis=-1)
        # d t / d(pixel x, y): t is affine in the eye-space (x, y) of the image plane.
        dtdx = ((depth[1] - depth[0]) * (y2 - y0) - (depth[2] - depth[0]) * (y1 - y0)) / det
        dtdy = ((x1 - x0) * (depth[2] - depth[0]) - (x2 - x0) * (depth[1] - depth[0])) / det
        g = np.array([dtdx * 2.0 * camera.xmag / W, -dtdy * 2.0 * camera.ymag / H])
        best_g[hit] = -g[None, :] / (t[hit] ** 2)[:, None]
    best_t[best_id < 0] = 0.0
    return best_id, best_t, best_b, best_g


def light_sums(points: np.ndarray, normals: np.ndarray, eye: np.ndarray, lights, shininess: np.ndarray,
               view: np.ndarray | None = None):
    """Blinn-Phong light sums at (N, 3) points with (N, 3) unit (or zero) normals.

    Dsum = sum I/r² max(0, n·l), Ssum = sum I/r² max(0, n·h)^p (per RGB channel), with l, v unit
    vectors from the point to the light and to the eye, h = (l + v)/|l + v|; a directional light
    (rays along .direction) has l = -direction and no falloff. shininess: (N,) exponents p.
    view: the constant unit view vector of an orthographic camera (then eye is not used)."""
    N = len(points)
    dsum = np.zeros((N, 3))
    ssum = np.zeros((N, 3))
    if view is None:
        v, _ = _normalize(eye[None, :] - points)
    else:
        v = np.broadcast_to(np.asarray(view, dtype=np.float64), points.shape)
    for light in lights:
        intensity = np.asarray(light.intensity, dtype=np.float64)
        if hasattr(light, "position"):
            to_l = np.asarray(light.position, dtype=np.float64)[None, :] - points
            r2 = np.sum(to_l * to_l, axis=1)
            l, _ = _normalize(to_l)
            with np.errstate(divide="ignore"):
                fall = np.where(r2 > 0, 1.0 / np.where(r2 > 0, r2, 1.0), 0.0)
            if hasattr(light, "outer_cone"):
                # glTF KHR_lights_punctual's spot: smoothstep-like falloff between the cones,
                # written from the extension's formula with the angles themselves
                axis = np.asarray(light.direction, dtype=np.float64)
                axis = axis / np.linalg.norm(axis)
                cos_angle = -(l @ axis)
                cos_outer, cos_inner = math.cos(light.outer_cone), math.cos(light.inner_cone)
                t = np.clip((cos_angle - cos_outer) / max(1e-3, cos_inner - cos_outer), 0.0, 1.0)
                fall = fall * t * t
        else:
            d = np.asarray(light.direction, dtype=np.float64)
            d = d / np.linalg.norm(d)
            l = np.broadcast_to(-d, points.shape)
            fall = np.ones(N)
        h, _ = _normalize(l + v)
        ndl = np.maximum(0.0, np.sum(normals * l, axis=1))
        ndh = np.maximum(0.0, np.sum(normals * h, axis=1))
        spec = ndh ** shininess
        dsum += (fall * ndl)[:, None] * intensity[None, :]
        ssum += (fall * spec)[:, None] * intensity[None, :]
    return dsum, ssum


def _wrap_index(k: np.ndarray, n: int, mode: str) -> np.ndarray:
    if mode == "repeat":
        return np.mod(k, n)
    if mode == "clamp":
        return np.clip(k, 0, n - 1)
    if mode == "mirror":                             # GL_MIRRORED_REPEAT
        m = np.mod(k, 2 * n)
        return np.where(m >= n, 2 * n - 1 - m, m)
    raise ValueError(f"unknown wrap mode {mode!r}")


def sample_bilinear(texture, uv: np.ndarray) -> np.ndarray:
    """Bilinear sample (N, 3) of texture at (N, 2) uvs: texel k spans [k, k+1), centre k + 0.5,
    taps floor(u W - 0.5) and the next; texels row 0 is v = 0."""
    tex = np.asarray(texture.texels, dtype=np.float64)
    th, tw = tex.shape[:2]
    mode = getattr(texture, "wrap", "repeat")
    mode_s = getattr(texture, "wrap_s", mode)
    mode_t = getattr(texture, "wrap_t", mode)
    x = uv[:, 0] * tw - 0.5
    y = uv[:, 1] * th - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = (x - x0)[:, None]
    fy = (y - y0)[:, None]
    x0 = x0.astype(np.int64)
    y0 = y0.astype(np.int64)
    xa, xb = _wrap_index(x0, tw, mode_s), _wrap_index(x0 + 1, tw, mode_s)
    ya, yb = _wrap_index(y0, th, mode_t), _wrap_index(y0 + 1, th, mode_t)
    top = tex[ya, xa] * (1 - fx) + tex[ya, xb] * fx
    bot = tex[yb, xa] * (1 - fx) + tex[yb, xb] * fx
    return top * (1 - fy) + bot * fy


class _AlphaTexture:
    """A texture's alpha channel seen as a grey texture, for sample_bilinear."""

    def __init__(self, texture):
        self.texels = np.repeat(np.asarray(texture.alpha, dtype=np.float64)[..., None], 3, axis=2)
        self.wrap = getattr(texture, "wrap", "repeat")
        self.wrap_s = getattr(texture, "wrap_s", self.wrap)
        self.wrap_t = getattr(texture, "wrap_t", self.wrap)


def hit_alpha(ids: np.ndarray, b: np.ndarray, mat_id, materials, uvs, has_uv, corner_colors) -> np.ndarray:
    """(N,) alpha of N hits (triangle ids, barycentrics (N, 3)): the material's alpha times its
    alpha map (bilinear, where the mesh has uvs: .alpha_texture's alpha channel, or its first
    channel without one, else the diffuse texture's alpha channel) times the vertex alpha."""
    mid = mat_id[ids]
    alpha = np.array([float(getattr(m, "alpha", 1.0)) for m in materials])[mid]
    alpha = alpha * np.einsum("nk,nk->n", b, corner_colors[ids][..., 3])
    for m_index, mat in enumerate(materials):
        sel = (mid == m_index) & has_uv[ids]
        if not sel.any():
            continue
        own = getattr(mat, "alpha_texture", None)  # its alpha channel, or its first channel
        tex = getattr(mat, "diffuse_texture", None)
        if own is not None:
            source = _AlphaTexture(own) if getattr(own, "alpha", None) is not None else own
        elif tex is not None and getattr(tex, "alpha", None) is not None:
            source = _AlphaTexture(tex)
        else:
            continue
        uv = np.einsum("nk,nkc->nc", b[sel], uvs[ids[sel]])
        alpha[sel] *= sample_bilinear(source, uv)[:, 0]
    return alpha


def _alpha_visibility(pos_eye, camera, W, H, mat_id, materials, modes, uvs, has_uv, corner_colors):
    """Visibility with alpha: every triangle cast on its own (the same coverage as `cast`), mask
    hits below their cutoff dropped, the nearest remaining opaque or mask hit kept (the lower
    index on a tie), and the blend hits in front of it returned as layers, farthest first:
    (tid, depth, bary, inv_grad, [(layer id (H, W), layer bary (H, W, 3), layer alpha (H, W))])."""
    caster = cast_orthographic if _orthographic(camera) else cast
    T = len(pos_eye)
    t_all = np.full((T, H, W), np.inf)
    b_all = np.zeros((T, H, W, 3))
    g_all = np.zeros((T, H, W, 2))
    a_all = np.ones((T, H, W))
    for k in range(T):
        tid_k, t_k, b_k, g_k = caster(pos_eye[k:k + 1], camera, W, H)
        on = tid_k >= 0
        if not on.any():
            continue
        t_all[k][on] = t_k[on]
        b_all[k][on] = b_k[on]
        g_all[k][on] = g_k[on]
        a_all[k][on] = hit_alpha(np.full(int(on.sum()), k), b_k[on], mat_id, materials, uvs, has_uv,
                                 corner_colors)
    mode = np.array([modes[m] for m in mat_id])
    cutoff = np.array([float(getattr(materials[m], "alpha_cutoff", 0.5)) for m in mat_id])
    solid_t = t_all.copy()
    solid_t[mode == "blend"] = np.inf
    masked = (mode == "mask")[:, None, None] & (a_all < cutoff[:, None, None])
    solid_t[masked] = np.inf
    tid = np.argmin(solid_t, axis=0)  # the first (lowest) index among equal depths
    best = np.take_along_axis(solid_t, tid[None], axis=0)[0]
    found = np.isfinite(best)
    tid = np.where(found, tid, -1)
    rows, cols = np.indices((H, W))
    k = np.maximum(tid, 0)
    bary = np.where(found[..., None], b_all[k, rows, cols], 0.0)
    inv_grad = np.where(found[..., None], g_all[k, rows, cols], 0.0)
    depth = np.where(found, best, 0.0)
    layers = []
    blend_ids = [k for k in range(T) if mode[k] == "blend"]
    if blend_ids:
        bt = t_all[blend_ids]  # (B, H, W)
        in_front = np.isfinite(bt) & (bt < np.where(found, best, np.inf)[None])
        order = np.argsort(-np.where(in_front, bt, -np.inf), axis=0, kind="stable")  # farthest first
        for rank in range(len(blend_ids)):
            j = order[rank]
            on = np.take_along_axis(in_front, j[None], axis=0)[0]
            ids = np.where(on, np.array(blend_ids)[j], -1)
            kk = np.maximum(ids, 0)
            layers.append((ids, b_all[kk, rows, cols], a_all[kk, rows, cols]))
    return tid, depth, bary, inv_grad, layers


def reference_render(scene, camera, width: int, height: int, shading: str = "phong",
                     snap_bits: int | None = None) -> dict:
    """Render `scene` through `camera` at width x height.

    Returns a dict of float64 / int64 buffers: 'color' (H, W, 3) linear, 'depth' (H, W) eye depth
    (0 = background), 'normal' (H, W, 3) world-space shading normal (0 = background),
    'triangle_id' (H, W) (-1 = background), 'barycentric' (H, W, 3), and 'inv_depth_grad' (H, W, 2),
    the screen-space gradient of 1/depth per pixel (to bound the effect of sub-pixel snapping).

    snap_bits: if given, emulate sub-pixel vertex snapping to that many bits (see snap_triangles);
    shading still uses the unsnapped world-space vertices, as a rasteriser does."""
    if shading not in ("flat", "gouraud", "phong"):
        raise ValueError(f"unknown shading {shading!r}")
    W, H = int(width), int(height)
    pos, cnorm, fnorm, uvs, has_uv, mat_id, materials, corner_colors = _gather_scene(scene)
    pose = np.asarray(camera.pose, dtype=np.float64)
    view = np.linalg.inv(pose)
    eye = pose[:3, 3].copy()
    pos_eye = pos @ view[:3, :3].T + view[:3, 3]
    view_vec = None
    if _orthographic(camera):
        view_vec = pose[:3, 2] / np.linalg.norm(pose[:3, 2])
        if snap_bits is not None:  # x_s = (x / xmag + 1) W / 2 onto the grid, depth unchanged
            scale = float(2 ** snap_bits)
            for axis, mag, size, sign in ((0, camera.xmag, W, 1.0), (1, camera.ymag, H, -1.0)):
                s_ = (sign * pos_eye[..., axis] / mag + 1.0) * 0.5 * size
                s_ = np.floor(s_ * scale + 0.5) / scale
                pos_eye[..., axis] = sign * (2.0 * s_ / size - 1.0) * mag
        tid, depth, bary, inv_grad = cast_orthographic(pos_eye, camera, W, H)
    else:
        if snap_bits is not None:
            pos_eye = snap_triangles(pos_eye, camera, W, H, snap_bits)
        tid, depth, bary, inv_grad = cast(pos_eye, camera, W, H)

    # Double-sided materials are lit on both sides: a triangle seen from behind (the eye on the
    # back of its plane; for an orthographic camera, the view direction against its normal)
    # is shaded with its face and corner normals reversed, as glTF says.
    two_sided = np.array([bool(getattr(m, "double_sided", False)) for m in materials] + [False])
    if len(mat_id) and two_sided[mat_id].any():
        towards_eye = (view_vec[None, :] if view_vec is not None else eye[None, :] - pos[:, 0])
        behind = two_sided[mat_id] & (np.einsum("tc,tc->t", fnorm, np.broadcast_to(towards_eye, fnorm.shape)) < 0)
        fnorm = np.where(behind[:, None], -fnorm, fnorm)
        cnorm = np.where(behind[:, None, None], -cnorm, cnorm)

    background = np.asarray(scene.background, dtype=np.float64)
    color = np.broadcast_to(background, (H, W, 3)).copy()
    normal = np.zeros((H, W, 3))
    modes = [getattr(m, "alpha_mode", "opaque") for m in materials]
    coverage = (tid >= 0).astype(np.float64)
    if any(mode != "opaque" for mode in modes):
        tid, depth, bary, inv_grad, layers = _alpha_visibility(
            pos_eye, camera, W, H, mat_id, materials, modes, uvs, has_uv, corner_colors)
        coverage = (tid >= 0).astype(np.float64)
    else:
        layers = []
    hit = tid >= 0
    shade = _shader(scene, camera, shading, pos, cnorm, fnorm, uvs, has_uv, mat_id, materials,
                    corner_colors, eye, view_vec, _second_uvs(scene))
    if hit.any():
        color[hit], normal[hit] = shade(tid[hit], bary[hit])
    # Blended layers, farthest first: each composited over what lies behind it.
    for layer_id, layer_b, layer_alpha in layers:
        on = layer_id >= 0
        if not on.any():
            continue
        col, _ = shade(layer_id[on], layer_b[on])
        a = layer_alpha[on][:, None]
        color[on] = a * col + (1.0 - a) * color[on]
        coverage[on] = a[:, 0] + (1.0 - a[:, 0]) * coverage[on]
    return {"color": color, "depth": depth, "normal": normal, "triangle_id": tid, "barycentric": bary,
            "inv_depth_grad": inv_grad, "alpha": coverage}


def _shader(scene, camera, shading, pos, cnorm, fnorm, uvs, has_uv, mat_id, materials,
            corner_colors, eye, view_vec, second_uvs):
    """shade(ids (N,), b (N, 3)) -> (colour (N, 3), shading normal (N, 3)) of N hits."""
    if not materials:
        return None
    ka = np.array([m.ambient for m in materials], dtype=np.float64)
    kd = np.array([m.diffuse for m in materials], dtype=np.float64)
    ks = np.array([m.specular for m in materials], dtype=np.float64)
    pexp = np.array([m.shininess for m in materials], dtype=np.float64)
    Ia = np.asarray(scene.ambient, dtype=np.float64)
    lights = list(scene.lights)

    def uv_set(k):
        """(uvs (T, 3, 2), has (T,)) of the mesh's UV set k: uvs, or uvs2."""
        return (uvs, has_uv) if k == 0 else second_uvs

    def shade(ids, b):
        mid = mat_id[ids]
        # Diffuse texture factor at the interpolated uv.
        tex_factor = np.ones((len(ids), 3))
        for m_index, mat in enumerate(materials):
            tex = getattr(mat, "diffuse_texture", None)
            if tex is None:
                continue
            sel = (mid == m_index) & has_uv[ids]
            if sel.any():
                uv = np.einsum("nk,nkc->nc", b[sel], uvs[ids[sel]])
                tex_factor[sel] = sample_bilinear(tex, uv)
        # Vertex colours: interpolated with the hit's (perspective-correct) barycentrics.
        tex_factor *= np.einsum("nk,nkc->nc", b, corner_colors[ids][..., :3])

        fn = fnorm[ids]
        if shading == "flat":
            # Evaluate once per triangle (at the centroid, with the face normal).
            centroid = pos.mean(axis=1)
            uniq, inverse = np.unique(ids, return_inverse=True)
            dsum_t, ssum_t = light_sums(centroid[uniq], fnorm[uniq], eye, lights, pexp[mat_id[uniq]], view_vec)
            dsum, ssum = dsum_t[inverse], ssum_t[inverse]
            n_out = fn
        elif shading == "gouraud":
            uniq, inverse = np.unique(ids, return_inverse=True)
            P = pos[uniq].reshape(-1, 3)
            Nv = cnorm[uniq].reshape(-1, 3)
            dv, sv = light_sums(P, Nv, eye, lights, np.repeat(pexp[mat_id[uniq]], 3), view_vec)
            dv = dv.reshape(-1, 3, 3)[inverse]                      # (N, corner, rgb)
            sv = sv.reshape(-1, 3, 3)[inverse]
            dsum = np.einsum("nk,nkc->nc", b, dv)
            ssum = np.einsum("nk,nkc->nc", b, sv)
            n_out = None
        else:
            P = np.einsum("nk,nkc->nc", b, pos[ids])
            n_out = None
        if shading in ("gouraud", "phong"):
            n_interp = np.einsum("nk,nkc->nc", b, cnorm[ids])
            n_unit, ok = _normalize(n_interp)
            n_out = np.where(ok[:, None], n_unit, fn)
            if shading == "phong":
                dsum, ssum = light_sums(P, n_out, eye, lights, pexp[mid], view_vec)

        # Ambient occlusion: the ambient term times 1 + strength (ao - 1), ao the map's first channel.
        occlusion = np.ones(len(ids))
        for m_index, mat in enumerate(materials):
            otex = getattr(mat, "occlusion_texture", None)
            set_uvs, set_has = uv_set(getattr(mat, "occlusion_uv_set", 0))
            sel = (mid == m_index) & set_has[ids]
            if otex is not None and sel.any():
                uv = np.einsum("nk,nkc->nc", b[sel], set_uvs[ids[sel]])
                ao = sample_bilinear(otex, uv)[:, 0]
                occlusion[sel] = 1.0 + float(getattr(mat, "occlusion_strength", 1.0)) * (ao - 1.0)
        col = (ka[mid] * Ia[None, :] * occlusion[:, None] + kd[mid] * tex_factor * dsum
               + ks[mid] * ssum)
        # Emission (times its texture) on top; an unlit material is kd x texture x colour alone.
        for m_index, mat in enumerate(materials):
            sel = mid == m_index
            if not sel.any():
                continue
            if getattr(mat, "unlit", False):
                col[sel] = kd[m_index] * tex_factor[sel]
            emission = np.asarray(getattr(mat, "emission", np.zeros(3)), dtype=np.float64)
            if emission.any():
                glow = np.broadcast_to(emission, (int(sel.sum()), 3)).copy()
                etex = getattr(mat, "emission_texture", None)
                set_uvs, set_has = uv_set(getattr(mat, "emission_uv_set", 0))
                with_uv = set_has[ids[sel]]
                if etex is not None and with_uv.any():
                    uv = np.einsum("nk,nkc->nc", b[sel][with_uv], set_uvs[ids[sel][with_uv]])
                    glow[with_uv] *= sample_bilinear(etex, uv)
                col[sel] += glow
        return col, n_out

    return shade

