"""Flatten stage: scene objects -> one structure of flat arrays per frame, the only thing the
kernels see.

World-space geometry is computed in float64 and cached per mesh and pose (mesh arrays are
read-only after construction) in the renderer's caches (renderer/caches.py); the per-frame work is subtracting the eye position, still in
float64, before the cast to float32 -- so a scene far from the origin keeps its precision.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .caches import BoundedCache
from .displacement import displace
from .normals import face_normals, normal_matrix, vertex_normals
from .scene import DirectionalLight, PointLight, Scene, SpotLight
from .texture import FILTERS, WRAP_MODES, alpha_map
from .texture_pyramid import packed_texels

from .kernels.layout import ALPHA_BLEND, ALPHA_MASK, ALPHA_OPAQUE, MAP_TEXTURES, MATERIAL_FIELDS
from .kernels.layout import UV2_EMISSION, UV2_OCCLUSION
from .kernels.layout import (LIGHT_DIRECTIONAL, LIGHT_FIELDS, LIGHT_POINT, LIGHT_SPOT, LV_CONE_OFFSET,
                             LV_CONE_SCALE, LV_DIRECTION)
from .kernels.layout import (FIRST_MIP_FILTER, TEX_INFO_FIELDS, TI_FILTER, TI_FIRST,
                                    TI_FULL_LEVELS, TI_LEVELS, TI_WRAP_S, TI_WRAP_T)

DEFAULT_FILTER = "trilinear"
TEXTURE_FILTER_CODES = {name: code for code, name in enumerate(FILTERS)}

# Keyed by (id(mesh), pose bytes), by the (id(mesh), pose) pairs of a whole scene, or by id(texels).
_WORLD = BoundedCache("world geometry", max_items=256)
_TANGENTS = BoundedCache("tangents", max_items=256)
_SCENE_GEOMETRY = BoundedCache("scene geometry", max_items=8)
_GREYSCALE = BoundedCache("greyscale check", max_items=256)
_PACKED = BoundedCache("packed textures", max_items=1)  # one scene's textures at a time


def _mesh_arrays(mesh) -> tuple:
    """The arrays a mesh's derived data comes from: a mesh whose attribute is replaced by a new
    array (mesh.colors = ...) gets new derived data."""
    return (mesh.vertices, mesh.faces, mesh.normals, mesh.uvs, mesh.tangents, mesh.colors,
            mesh.uvs2)


def _mesh_key(mesh, pose: np.ndarray) -> tuple:
    return (id(mesh),) + tuple(map(id, _mesh_arrays(mesh))) + (pose.tobytes(),)


@dataclass
class FlatGeometry:
    """World-space geometry of a whole scene, float64, concatenated in scene order."""
    positions: np.ndarray     # (n, 3) float64
    normals: np.ndarray       # (n, 3) float32 unit world-space vertex normals
    uvs: np.ndarray           # (n, 2) float32, zero where a mesh has none
    faces: np.ndarray         # (m, 3) int32 into the concatenated vertices
    face_normals: np.ndarray  # (m, 3) float32 unit, zero for degenerate triangles
    face_mesh: np.ndarray     # (m,) int32 index of the mesh in scene.meshes
    vertex_mesh: np.ndarray   # (n,) int32
    colors: np.ndarray | None  # (n, 4) float32 linear RGBA, ones where a mesh has none; None: no mesh has colours
    uvs2: np.ndarray | None   # (n, 2) float32 second UV set, zero where a mesh has none; None: no mesh has one
    meshes: list              # the (mesh, pose) drawn: displaced meshes in place of their sources


@dataclass
class FlatScene:
    """Everything one frame's kernels read (the vertex stage adds camera-relative positions)."""
    positions: np.ndarray        # (n, 3) float64 world
    normals: np.ndarray          # (n, 3) float32
    uvs: np.ndarray              # (n, 2) float32
    faces: np.ndarray            # (m, 3) int32
    face_normals: np.ndarray     # (m, 3) float32
    face_material: np.ndarray    # (m,) int32
    vertex_material: np.ndarray  # (n,) int32
    materials: np.ndarray        # (q, MATERIAL_FIELDS) float32, the M_* columns of kernels.layout
    material_texture: np.ndarray  # (q,) int32, -1 = untextured
    textures: list               # the Texture of each texture index
    texels: np.ndarray           # (T, 3) float32, every packed level of every texture
    levels: np.ndarray           # (L, 3) int64 offset, width, height of each packed level
    tex_info: np.ndarray         # (t, TEX_INFO_FIELDS) int64, see kernels.texture_sample
    tex_lod: np.ndarray          # (t, 3) float64 lod bias, min lod, max lod
    map_tex: np.ndarray          # (q, MAP_TEXTURES) int32 normal, bump, emission, occlusion and alpha texture, -1 = none
    map_scale: np.ndarray        # (q, MAP_TEXTURES) float32 normal scale, bump scale, reflectivity, occlusion strength, 0
    tangents: np.ndarray         # (n, 4) float32 world tangent xyz, handedness; zeros where unused
    colors: np.ndarray           # (n, 4) float32 linear vertex RGBA; (1, 4) ones when no mesh has any
    vertex_colors: bool          # whether some mesh has vertex colours
    uvs2: np.ndarray             # (n, 2) float32 second UV set; (1, 2) zeros when no map reads one
    env_texels: np.ndarray       # the environment, packed as renderer/kernels/environment_sample.py says
    env_levels: np.ndarray
    env_info: np.ndarray
    env_params: np.ndarray
    env_mode: int                # 0 none, 1 background only, 2 background and reflections
    light_vec: np.ndarray        # (L, LIGHT_FIELDS) float32, the LV_* columns of kernels.layout
    light_rgb: np.ndarray        # (L, 3) float32
    light_kind: np.ndarray       # (L,) int32
    ambient: np.ndarray          # (3,) float32
    background: np.ndarray       # (3,) float32


def _mesh_world(mesh, pose: np.ndarray):
    """(positions f64, faces int32, unit vertex normals f32) of a mesh placed by pose, cached
    (the mesh's own arrays where the pose leaves them as they are).

    A mirroring pose (negative determinant) turns counter-clockwise triangles clockwise; as glTF
    specifies, the winding is then reversed so that front faces, face normals and computed vertex
    normals keep facing outwards.
    """
    key = _mesh_key(mesh, pose)
    hit = _WORLD.get(key)
    if hit is not None:
        return hit
    identity = np.array_equal(pose, np.eye(4))
    positions = mesh.vertices if identity else mesh.vertices @ pose[:3, :3].T + pose[:3, 3]
    faces = mesh.faces[:, [0, 2, 1]] if np.linalg.det(pose[:3, :3]) < 0 else mesh.faces
    if mesh.normals is not None:
        # Normals transform by the inverse transpose, so non-uniform scale keeps them perpendicular.
        n = mesh.normals @ normal_matrix(pose[:3, :3]).T  # singular poses too
        length = np.linalg.norm(n, axis=1, keepdims=True)
        n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
        missing = length[:, 0] == 0
        if missing.any():  # a zero normal in the data is a missing one: use the computed N_v
            n[missing] = vertex_normals(positions, faces, mesh.normal_weighting)[missing]
    else:
        n = vertex_normals(positions, faces, mesh.normal_weighting)
    # float32: what the kernels read
    return _WORLD.put(key, (positions, faces, n.astype(np.float32)), owners=(mesh,) + _mesh_arrays(mesh))


def flatten_geometry(scene: Scene) -> FlatGeometry:
    """Concatenate every mesh's world-space geometry (cached while the meshes and poses are the same)."""
    # Meshes with a displacement map are drawn tessellated and displaced (cached per mesh and
    # parameters by renderer.displacement); the others are used as they are.
    meshes = [(displace(mesh), pose) for mesh, pose in scene.meshes]
    # per scene: the entry holds the meshes, and goes with the scene
    key = (id(scene),) + tuple(_mesh_key(mesh, pose) for mesh, pose in meshes)
    cached = _SCENE_GEOMETRY.get(key)
    if cached is not None:
        return cached
    parts = [(mesh,) + _mesh_world(mesh, pose) for mesh, pose in meshes]
    offsets = np.cumsum([0] + [len(mesh.vertices) for mesh, *_ in parts])

    def joined(arrays, dtype):
        # One mesh: its own array when the dtype already matches (no copy of 330k rows). The
        # result is always read-only (a Mesh's own arrays are): Numba types read-only arrays
        # apart, and a mix would compile the kernels again for the same features.
        if len(arrays) == 1:
            out = np.ascontiguousarray(arrays[0], dtype).view()
        else:
            out = np.concatenate(arrays).astype(dtype, copy=False)
        out.flags.writeable = False
        return out

    if parts:
        positions = joined([p for _, p, _, _ in parts], np.float64)
        normals = joined([n for *_, n in parts], np.float32)
        uvs = joined([mesh.uvs if mesh.uvs is not None else np.zeros((len(mesh.vertices), 2))
                      for mesh, *_ in parts], np.float32)
        faces = joined([f + off if off else f for (_, _, f, _), off in zip(parts, offsets)], np.int32)
        fnormals = joined([face_normals(p, f).astype(np.float32) for _, p, f, _ in parts], np.float32)
        face_mesh = np.concatenate([np.full(len(mesh.faces), i, np.int32) for i, (mesh, *_) in enumerate(parts)])
        vertex_mesh = np.concatenate([np.full(len(mesh.vertices), i, np.int32) for i, (mesh, *_) in enumerate(parts)])
        colors = None
        if any(mesh.colors is not None for mesh, *_ in parts):
            colors = joined([mesh.colors if mesh.colors is not None else np.ones((len(mesh.vertices), 4))
                             for mesh, *_ in parts], np.float32)
        uvs2 = None
        if any(mesh.uvs2 is not None for mesh, *_ in parts):
            uvs2 = joined([mesh.uvs2 if mesh.uvs2 is not None else np.zeros((len(mesh.vertices), 2))
                           for mesh, *_ in parts], np.float32)
    else:
        positions = joined([np.zeros((0, 3))], np.float64)
        normals = joined([np.zeros((0, 3))], np.float32)
        uvs = joined([np.zeros((0, 2))], np.float32)
        faces = joined([np.zeros((0, 3))], np.int32)
        fnormals = joined([np.zeros((0, 3))], np.float32)
        face_mesh = np.zeros(0, np.int32)
        vertex_mesh = np.zeros(0, np.int32)
        colors = None
        uvs2 = None
    geometry = FlatGeometry(positions, normals, uvs, faces, fnormals, face_mesh, vertex_mesh, colors, uvs2,
                            meshes)
    owners = (scene,) + tuple(x for mesh, _ in meshes for x in (mesh,) + _mesh_arrays(mesh))
    return _SCENE_GEOMETRY.put(key, geometry, owners=owners)


def _pack_textures(textures: list, filters: list):
    """Pack every texture's levels: (T, 3) float32 texels, (L, 3) int64 levels (offset, width,
    height), (t, TEX_INFO_FIELDS) int64 tex_info and (t, 3) float64 tex_lod (kernels.texture_sample).

    A texture drawn with a mipmapped filter brings its pyramid (built on its first such use,
    then kept by the texture); otherwise only the base level is packed. The texel array is
    cached while the packed images stay the same.
    """
    with_pyramid = [f >= FIRST_MIP_FILTER for f in filters]
    key = tuple((id(t._image), p) for t, p in zip(textures, with_pyramid))
    hit = _PACKED.get(key)
    if hit is None:
        chunks = []
        level_rows = []
        offset = 0
        for tex, pyramid in zip(textures, with_pyramid):
            for level in (tex.pyramid() if pyramid else [tex.texels]):
                h, w = level.shape[:2]
                level_rows.append((offset, w, h))
                chunks.append(level.reshape(-1, 3))
                offset += w * h
        # One image: its own texels (the pyramid's packed array, or the base), not a copy.
        texels = packed_texels(textures[0].pyramid()) if with_pyramid == [True] else None
        if texels is None:
            texels = (chunks[0] if len(chunks) == 1 else np.concatenate(chunks) if chunks
                      else np.zeros((1, 3), np.float32))
        levels = np.array(level_rows if level_rows else [(0, 1, 1)], np.int64)
        # The entry holds the images themselves: while it is cached, their ids cannot be
        # reused by new images (which would otherwise be handed these stale texels).
        hit = (texels, levels, [len(tex.pyramid()) if p else 1 for tex, p in zip(textures, with_pyramid)],
               [t._image for t in textures])
        _PACKED.put(key, hit)
    texels, levels, counts, _ = hit
    info = np.zeros((max(len(textures), 1), TEX_INFO_FIELDS), np.int64)
    info[:, TI_LEVELS] = 1
    info[:, TI_FULL_LEVELS] = 1
    lod = np.zeros((max(len(textures), 1), 3), np.float64)
    first = 0
    for i, (tex, f, n) in enumerate(zip(textures, filters, counts)):
        info[i, TI_FIRST] = first
        info[i, TI_LEVELS] = n
        info[i, TI_FULL_LEVELS] = tex.level_count
        info[i, TI_WRAP_S] = WRAP_MODES[tex.wrap_s]
        info[i, TI_WRAP_T] = WRAP_MODES[tex.wrap_t]
        info[i, TI_FILTER] = f
        lod[i] = (tex.lod_bias, tex.min_lod, tex.max_lod)
        first += n
    return texels, levels, info, lod


def _check_normal_map(texture) -> None:
    """A tangent-space normal map needs three channels: a greyscale image (R = G = B everywhere)
    would tilt every normal along (1, 1, 1). Height maps may have any channels (the first is
    used). Checked once per texture image."""
    t = texture.texels
    grey = _GREYSCALE.get(id(t))
    if grey is None:
        grey = bool(np.array_equal(t[..., 0], t[..., 1]) and np.array_equal(t[..., 1], t[..., 2]))
        _GREYSCALE.put(id(t), grey, owners=(t,))
    if grey:
        name = texture.path or "array"
        raise ValueError(f"normal map {name}: a tangent-space normal map needs three channels (RGB), "
                         "but this one is greyscale; use it as a bump map instead")


def _mesh_tangents(mesh, pose: np.ndarray) -> np.ndarray:
    """(n, 4) float64 world-space tangents of a mesh placed by pose, cached per pose: the file's
    (glTF TANGENT) carried by the model matrix, or generated from the UVs
    (renderer.tangents.vertex_tangents). A mirroring pose flips the handedness."""
    key = _mesh_key(mesh, pose)
    t = _TANGENTS.get(key)
    if t is None:
        positions, faces, normals = _mesh_world(mesh, pose)
        if mesh.tangents is not None:
            t = np.empty((len(mesh.tangents), 4))
            t[:, :3] = mesh.tangents[:, :3] @ pose[:3, :3].T
            t[:, 3] = np.where(mesh.tangents[:, 3] < 0, -1.0, 1.0)
            if np.linalg.det(pose[:3, :3]) < 0:
                t[:, 3] = -t[:, 3]
        else:
            from .tangents import vertex_tangents

            t = np.asarray(vertex_tangents(positions, faces, normals, mesh.uvs), np.float64)
        _TANGENTS.put(key, t, owners=(mesh,) + _mesh_arrays(mesh))
    return t


def _scene_tangents(geo: FlatGeometry, needs: np.ndarray) -> np.ndarray:
    """(n, 4) float32 tangents for the meshes that need them (zeros elsewhere), cached on the
    geometry while the set of meshes needing them is unchanged."""
    if not needs.any():
        return _NO_TANGENTS
    key = needs.tobytes()
    cached = geo.__dict__.get("_tangents")
    if cached is not None and cached[0] == key:
        return cached[1]
    out = np.zeros((len(geo.positions), 4), np.float32)
    offset = 0
    for (mesh, pose), need in zip(geo.meshes, needs):
        n = len(mesh.vertices)
        if need:
            out[offset:offset + n] = _mesh_tangents(mesh, pose)
        offset += n
    geo.__dict__["_tangents"] = (key, out)
    return out


_NO_TANGENTS = np.zeros((1, 4), np.float32)
_NO_COLORS = np.ones((1, 4), np.float32)
_NO_COLORS.flags.writeable = False  # read-only like real colours: one kernel type for both
_NO_UVS2 = np.zeros((1, 2), np.float32)
_NO_UVS2.flags.writeable = False
_NO_ENVIRONMENT = dict(env_texels=np.zeros((1, 3), np.float32), env_levels=np.array([[0, 1, 1]], np.int64),
                       env_info=np.array([0, 1], np.int64), env_params=np.array([1.0, 0.0, 0.0]),
                       env_mode=0)


def _environment(scene: Scene, map_scales: list) -> dict:
    """The packed environment (mip-mapped; built once per Environment) and how it is used."""
    env = getattr(scene, "environment", None)
    if env is None:
        return _NO_ENVIRONMENT
    packed = env.packed(mipmaps=True)
    reflective = any(row[2] > 0 for row in map_scales)
    return dict(env_texels=packed.texels, env_levels=packed.levels, env_info=packed.info,
                env_params=packed.params, env_mode=2 if reflective else 1)


def _alpha_texture(material):
    """The texture a material's alpha is sampled from (its first channel), or None: the alpha
    channel of its alpha_texture, else that texture itself (a grey map such as OBJ's map_d),
    else the diffuse texture's alpha channel."""
    if material.alpha_texture is not None:
        return alpha_map(material.alpha_texture) or material.alpha_texture
    if material.diffuse_texture is not None:
        return alpha_map(material.diffuse_texture)
    return None


def blended(mesh) -> bool:
    """Whether `mesh` is drawn blended (ALPHA_BLEND) rather than as opaque (see _alpha_mode)."""
    mat = mesh.material
    if mat.alpha_mode != "blend":
        return False
    varies = (mesh.uvs is not None and _alpha_texture(mat) is not None) or _has_vertex_alpha(mesh)
    return _alpha_mode(mat, varies) == ALPHA_BLEND


def _has_vertex_alpha(mesh) -> bool:
    """Whether some vertex of `mesh` has a colour alpha below 1."""
    return mesh.colors is not None and bool((mesh.colors[:, 3] < 1.0).any())


def _alpha_mode(material, varies: bool) -> int:
    """The ALPHA_* code a material is drawn with: its own mode, except that a mask or blend
    whose alpha is 1 everywhere (no alpha map, no vertex alpha below 1: `varies` False) is
    drawn as opaque, which gives the same colour at the cost of an opaque surface, and
    compiles no alpha code. A mask whose constant alpha is under the cutoff stays a mask (it
    draws nothing)."""
    if material.alpha_mode == "mask" and (varies or material.alpha < material.alpha_cutoff):
        return ALPHA_MASK
    if material.alpha_mode == "blend" and (varies or material.alpha < 1.0):
        return ALPHA_BLEND
    return ALPHA_OPAQUE


def _expand(geo: FlatGeometry, which: str, mesh_material: np.ndarray) -> np.ndarray:
    """Per-face or per-vertex material ids (int32) from per-mesh ones, cached on the geometry
    while the assignment is unchanged."""
    key = (which, mesh_material.tobytes())
    cache = geo.__dict__.setdefault("_material_cache", {})
    if key not in cache:
        owner = geo.face_mesh if which == "face" else geo.vertex_mesh
        cache[key] = mesh_material[owner] if len(owner) else np.zeros(0, np.int32)
    return cache[key]


def flatten_scene(scene: Scene, eye: np.ndarray, texture_filter: int | None = None) -> FlatScene:
    """All kernel inputs for one frame seen from `eye` ((3,) float64 world position); lights are
    given relative to the eye, as the vertex stage makes the positions. texture_filter is a
    kernels.texture_sample FILTER_* code for every texture, or None for each texture's own
    filter (trilinear when it has none)."""
    geo = flatten_geometry(scene)

    textures: list = []
    rows = []
    tex_ids = []
    map_rows = []
    map_scales = []
    mesh_material = np.zeros(len(scene.meshes), np.int32)
    needs_tangents = np.zeros(len(scene.meshes), bool)
    seen: dict = {}

    def texture_index(tex):
        if tex is None:
            return -1
        for k, t in enumerate(textures):
            if t is tex:
                return k
        textures.append(tex)
        return len(textures) - 1

    for i, (mesh, _) in enumerate(scene.meshes):
        mat = mesh.material
        has_uvs = mesh.uvs is not None
        vertex_alpha = mat.alpha_mode != "opaque" and _has_vertex_alpha(mesh)
        has_uvs2 = mesh.uvs2 is not None
        key = (id(mat), has_uvs, vertex_alpha, has_uvs2)
        if key not in seen:
            seen[key] = len(rows)
            alpha_tex = _alpha_texture(mat) if has_uvs and mat.alpha_mode != "opaque" else None
            mode = _alpha_mode(mat, alpha_tex is not None or vertex_alpha)
            # The occlusion and emission maps read the UV set they name, where the mesh has it.
            occlusion_uvs = has_uvs2 if mat.occlusion_uv_set else has_uvs
            emission_uvs = has_uvs2 if mat.emission_uv_set else has_uvs
            uv_sets = ((UV2_OCCLUSION if mat.occlusion_uv_set and mat.occlusion_texture is not None else 0)
                       + (UV2_EMISSION if mat.emission_uv_set and mat.emission_texture is not None else 0))
            # unlit: kd as it is, so no ambient or specular term (the kernels add kd as emission)
            dark = np.zeros(3)
            rows.append(np.concatenate([dark if mat.unlit else mat.ambient, mat.diffuse,
                                        dark if mat.unlit else mat.specular, [mat.shininess],
                                        mat.emission, [1.0 if mat.unlit else 0.0],
                                        [1.0 if mat.double_sided else 0.0],
                                        [mat.alpha, mode, mat.alpha_cutoff],
                                        [uv_sets if has_uvs2 else 0]]))
            tex_ids.append(texture_index(mat.diffuse_texture) if has_uvs else -1)
            # Maps need UVs (and tangents, made from the UVs when the mesh has none).
            if mat.normal_texture is not None:
                _check_normal_map(mat.normal_texture)
            map_rows.append((texture_index(mat.normal_texture) if has_uvs else -1,
                             texture_index(mat.bump_texture) if has_uvs else -1,
                             texture_index(mat.emission_texture) if emission_uvs else -1,
                             texture_index(mat.occlusion_texture) if occlusion_uvs else -1,
                             texture_index(alpha_tex) if mode != ALPHA_OPAQUE else -1))
            map_scales.append((mat.normal_scale, mat.bump_scale, mat.reflectivity,
                               mat.occlusion_strength, 0.0))
        mesh_material[i] = seen[key]
        needs_tangents[i] = max(map_rows[seen[key]][:2]) >= 0
    materials = np.array(rows, np.float32).reshape(-1, MATERIAL_FIELDS)
    if len(materials) == 0:
        materials = np.zeros((1, MATERIAL_FIELDS), np.float32)
        tex_ids = [-1]
        map_rows = [(-1,) * MAP_TEXTURES]
        map_scales = [(1.0, 1.0, 0.0, 1.0, 0.0)]
    if texture_filter is None:
        filters = [TEXTURE_FILTER_CODES[t.filter or DEFAULT_FILTER] for t in textures]
    else:
        filters = [texture_filter] * len(textures)
    texels, levels, tex_info, tex_lod = _pack_textures(textures, filters)

    light_vec = np.zeros((len(scene.lights), LIGHT_FIELDS))
    light_vec[:, LV_CONE_OFFSET] = 1.0  # no cone falloff but a spot light's
    light_rgb = np.zeros((len(scene.lights), 3))
    light_kind = np.zeros(len(scene.lights), np.int32)
    for k, light in enumerate(scene.lights):
        light_rgb[k] = light.intensity
        if isinstance(light, (PointLight, SpotLight)):
            light_vec[k, :3] = light.position - eye
            light_kind[k] = LIGHT_POINT
        elif isinstance(light, DirectionalLight):
            light_vec[k, :3] = -light.direction
            light_kind[k] = LIGHT_DIRECTIONAL
        if isinstance(light, SpotLight):
            light_vec[k, LV_DIRECTION:LV_DIRECTION + 3] = light.direction
            light_vec[k, LV_CONE_SCALE], light_vec[k, LV_CONE_OFFSET] = light.cone()
            light_kind[k] = LIGHT_SPOT
    return FlatScene(
        positions=geo.positions, normals=geo.normals, uvs=geo.uvs, faces=geo.faces,
        face_normals=geo.face_normals,
        face_material=_expand(geo, "face", mesh_material),
        vertex_material=_expand(geo, "vertex", mesh_material),
        materials=materials, material_texture=np.array(tex_ids, np.int32),
        textures=textures, texels=texels, levels=levels, tex_info=tex_info, tex_lod=tex_lod,
        map_tex=np.array(map_rows, np.int32).reshape(-1, MAP_TEXTURES),
        map_scale=np.array(map_scales, np.float32).reshape(-1, MAP_TEXTURES),
        **_environment(scene, map_scales),
        tangents=_scene_tangents(geo, needs_tangents),
        colors=geo.colors if geo.colors is not None else _NO_COLORS,
        uvs2=geo.uvs2 if geo.uvs2 is not None else _NO_UVS2,
        vertex_colors=geo.colors is not None,
        light_vec=light_vec.astype(np.float32), light_rgb=light_rgb.astype(np.float32),
        light_kind=light_kind, ambient=scene.ambient.astype(np.float32),
        background=scene.background.astype(np.float32))
