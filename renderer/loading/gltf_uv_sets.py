"""The texture coordinates a glTF material reads: its textures' texCoord sets and their
KHR_texture_transform, applied to each primitive's UVs at load time.

Each textureInfo of a material (baseColorTexture, normalTexture, occlusionTexture,
emissiveTexture) names a TEXCOORD_n set (``texCoord``, default 0) and may carry
KHR_texture_transform (``offset``, ``rotation``, ``scale``, and a ``texCoord`` that overrides
the info's), the affine map T R S of glTF's UV space (v down):

    T = [[1, 0, ox], [0, 1, oy]],  R = [[cos r, sin r], [-sin r, cos r]],  S = diag(sx, sy)

The renderer's meshes carry one UV set, in trimesh's convention (v up, v_ours = 1 - v_glTF), so
the map becomes F (T R S) F with F: (u, v) -> (u, 1 - v), and is applied to the primitive's UVs.
Interpolating affinely mapped UVs equals mapping the interpolated UVs, so the image is exact,
derivatives and mip levels included, and tangents made from the mapped UVs follow a rotation.
A material's base colour, normal and alpha maps share the set and map of its base colour texture
(else of its normal map, else of its first textured slot); its occlusion and emission maps may
read another (set, map), given to the mesh as its second UV set (Mesh.uvs2: baked occlusion on
TEXCOORD_1 is common). A slot that fits neither is dropped with a warning naming it, rather
than drawn in the wrong place. A set other than TEXCOORD_0 is read from the file's own accessor
(float, or any byte or short type KHR_mesh_quantization allows: normalized ones mapped to [0, 1]
or [-1, 1], others taken as they are, for the texture transform to dequantize), where the loaded
vertices are the file's in file order.
"""
from __future__ import annotations

import math

import numpy as np

from ..scene import Scene
from .errors import one_line, warn
from .gltf_attributes import same_vertices
from .gltf_buffers import GltfBuffers

# A material's texture slots, as Material fields, with where glTF keeps their textureInfo.
SLOTS = (("diffuse_texture", ("pbrMetallicRoughness", "baseColorTexture")),
         ("normal_texture", ("normalTexture",)),
         ("occlusion_texture", ("occlusionTexture",)),
         ("emission_texture", ("emissiveTexture",)))
_FLIP = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, 1.0]])  # v -> 1 - v, its own inverse


def _number_pair(value, default, what: str) -> tuple:
    if value is None:
        return default
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (ValueError, TypeError):
        arr = np.zeros(0)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"KHR_texture_transform {what} must be 2 finite numbers, got {value!r}")
    return float(arr[0]), float(arr[1])


def texture_coordinates(info: dict) -> tuple[int, np.ndarray]:
    """(TEXCOORD set, (3, 3) float64 affine map of UVs in the renderer's convention) of a glTF
    textureInfo. Raises ValueError for values glTF does not allow."""
    tex_coord = info.get("texCoord", 0)
    ext = info.get("extensions")
    transform = ext.get("KHR_texture_transform") if isinstance(ext, dict) else None
    matrix = np.eye(3)
    if isinstance(transform, dict):
        ox, oy = _number_pair(transform.get("offset"), (0.0, 0.0), "offset")
        sx, sy = _number_pair(transform.get("scale"), (1.0, 1.0), "scale")
        rotation = transform.get("rotation", 0.0)
        if isinstance(rotation, bool) or not isinstance(rotation, (int, float)) or not math.isfinite(rotation):
            raise ValueError(f"KHR_texture_transform rotation must be a finite number, got {rotation!r}")
        c, s = math.cos(rotation), math.sin(rotation)
        gltf = (np.array([[1.0, 0.0, ox], [0.0, 1.0, oy], [0.0, 0.0, 1.0]])
                @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
                @ np.diag([sx, sy, 1.0]))
        matrix = _FLIP @ gltf @ _FLIP
        tex_coord = transform.get("texCoord", tex_coord)
    if isinstance(tex_coord, bool) or not isinstance(tex_coord, int) or tex_coord < 0:
        raise ValueError(f"texCoord must be an integer >= 0, got {tex_coord!r}")
    return tex_coord, matrix


def _slot_info(mat_json: dict, keys: tuple):
    node = mat_json
    for key in keys:
        node = node.get(key) if isinstance(node, dict) else None
    return node if isinstance(node, dict) else None


# Slots that may read a second UV set (Mesh.uvs2), with the Material field that says so.
SECOND_SET_SLOTS = {"occlusion_texture": "occlusion_uv_set", "emission_texture": "emission_uv_set"}


def _same(a, b) -> bool:
    return a[0] == b[0] and np.allclose(a[1], b[1], rtol=0, atol=1e-12)


def material_coordinates(path: str, name: str, mat_json: dict, material):
    """((set, map) of the mesh's UVs, (set, map) of its second UVs or None), or None when the
    material has no texture. The base colour, normal and alpha maps read the first: the base
    colour's coordinates, else the normal map's, else the first textured slot's. Occlusion and
    emission maps on other coordinates read the second set (their Material *_uv_set becomes 1);
    a slot that fits neither is dropped from `material` with a warning."""
    primary = secondary = None
    for field, keys in SLOTS:
        info = _slot_info(mat_json, keys)
        if info is None or getattr(material, field) is None:
            continue
        try:
            coordinates = texture_coordinates(info)
        except ValueError as exc:
            warn(f"{path}: material {name!r}: {keys[-1]}: {one_line(exc)}; the texture is not drawn")
            setattr(material, field, None)
            continue
        if primary is None:
            primary = coordinates
        elif _same(coordinates, primary):
            pass
        elif field in SECOND_SET_SLOTS and (secondary is None or _same(coordinates, secondary)):
            secondary = coordinates
            setattr(material, SECOND_SET_SLOTS[field], 1)
        else:
            warn(f"{path}: material {name!r}: {keys[-1]} reads TEXCOORD_{coordinates[0]} or a texture "
                 f"transform other than the material's other textures; it is not drawn (the base "
                 f"colour and normal maps share one UV set, occlusion and emission may read a second)")
            setattr(material, field, None)
    return None if primary is None else (primary, secondary)


def _texcoord(buffers: GltfBuffers, primitive: dict, mesh, n: int) -> np.ndarray:
    """TEXCOORD_n of the primitive, (count, 2) float64 in the renderer's convention (v up)."""
    attributes = primitive.get("attributes")
    key = f"TEXCOORD_{n}"
    if not isinstance(attributes, dict) or key not in attributes:
        raise ValueError(f"the primitive has no {key}")
    if not same_vertices(buffers, attributes, mesh):
        raise ValueError("the loaded vertices are not the file's POSITION values in file order")
    uv = buffers.attribute(attributes[key], key)
    if len(uv) != len(mesh.vertices) or not np.all(np.isfinite(uv)):
        raise ValueError(f"{len(uv)} texture coordinates for {len(mesh.vertices)} vertices, or NaN / Inf")
    return np.column_stack([uv[:, 0], 1.0 - uv[:, 1]])


def apply_texture_coordinates(path: str, scene: Scene, primitives: dict, materials: dict,
                              buffers: GltfBuffers) -> None:
    """Give every mesh of `scene` the UVs its material's textures read (Mesh.uvs, and uvs2 for
    occlusion and emission maps on other coordinates). `primitives` maps id(mesh) to its glTF
    primitive, `materials` id(Material) to what material_coordinates gives."""
    seen = set()
    for mesh, _ in scene.meshes:
        if id(mesh) in seen:
            continue
        seen.add(id(mesh))
        coordinates = materials.get(id(mesh.material))
        if coordinates is None:
            continue
        (n, matrix), secondary = coordinates
        if secondary is not None:
            mesh.uvs2 = _second_set(path, buffers, primitives[id(mesh)], mesh, *secondary)
        uvs = mesh.uvs
        if n != 0:
            try:
                uvs = _texcoord(buffers, primitives[id(mesh)], mesh, n)
            except (ValueError, TypeError, OSError) as exc:
                warn(f"{path}: mesh {mesh.name!r}: TEXCOORD_{n} ignored ({one_line(exc)}); "
                     "its textures read TEXCOORD_0")
                uvs = mesh.uvs
        if uvs is None:
            continue
        if not np.array_equal(matrix, np.eye(3)):
            uvs = np.asarray(uvs, np.float64) @ matrix[:2, :2].T + matrix[:2, 2]
        if uvs is not mesh.uvs:
            uvs = np.ascontiguousarray(uvs, np.float64)
            uvs.setflags(write=False)  # frozen, like the mesh's other arrays
            mesh.uvs = uvs
            # the file's tangents follow TEXCOORD_0 as it is: made again from these UVs instead
            mesh.tangents = None


def _second_set(path: str, buffers: GltfBuffers, primitive: dict, mesh, n: int, matrix: np.ndarray):
    """(count, 2) float64 frozen UVs of set n under `matrix` for Mesh.uvs2, or None (with a
    warning: the maps that read them are then not drawn) when the set cannot be read."""
    try:
        uvs = _texcoord(buffers, primitive, mesh, n) if n != 0 else mesh.uvs
        if uvs is None:
            raise ValueError("the primitive has no TEXCOORD_0")
    except (ValueError, TypeError, OSError) as exc:
        warn(f"{path}: mesh {mesh.name!r}: TEXCOORD_{n} for its occlusion or emission map ignored "
             f"({one_line(exc)}); those maps are not drawn")
        return None
    uvs = np.asarray(uvs, np.float64) @ matrix[:2, :2].T + matrix[:2, 2]
    uvs = np.ascontiguousarray(uvs)
    uvs.setflags(write=False)  # frozen, like the mesh's other arrays
    return uvs
