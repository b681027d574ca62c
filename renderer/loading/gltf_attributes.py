"""The vertex attributes of glTF primitives that trimesh does not pass on exactly: TANGENT, which it
drops, and COLOR_0, which it rounds to 8 bits. Both are read from the file's own accessors
(`renderer.loading.gltf_buffers`) and are used only where the loaded mesh's vertices are exactly
the primitive's POSITION values in file order.

glTF tangents
    TANGENT (float VEC4, or normalized signed byte / short as KHR_mesh_quantization allows; any
    byteStride; buffers from external files, data URIs or the GLB BIN chunk) becomes
    ``mesh.tangents``, (n, 4) float32 in the vertex order of ``mesh.vertices``: xyz as stored,
    w snapped to +1 / -1 (w < 0 -> -1), bitangent = cross(normal, xyz) * w. UVs are flipped by
    trimesh but tangents need no change: glTF's bitangent already points up the image, along
    trimesh's v. Meshes without TANGENT have ``mesh.tangents = None`` (the renderer generates
    them, `renderer.tangents`). The tangents are attached only when the mesh's vertices are
    exactly the primitive's POSITION values in file order (trimesh, with process=False and
    maintain_order=True, keeps them); otherwise, and for a primitive without NORMAL (glTF says
    its tangents must then be ignored), a TANGENT accessor that cannot be read (no bufferView,
    out of its buffer, malformed sparse data, wrong type or count, NaN or Inf), they are dropped
    with a `SceneLoadWarning`. Sparse accessors and meshopt-compressed views are read as glTF and
    the extensions say (`renderer.loading.gltf_buffers`), here and for COLOR_0.

glTF vertex colours
    COLOR_0 (float, or normalized unsigned byte / short decoded as glTF says: c / 255, c / 65535;
    VEC3 with alpha 1, or VEC4) becomes ``mesh.colors`` in linear RGBA, clamped to [0, 1].
"""
from __future__ import annotations

import numpy as np

from ..scene import Mesh, Scene
from .errors import one_line, warn
from .gltf_buffers import GltfBuffers, is_index


def same_vertices(buffers: GltfBuffers, attributes: dict, mesh: Mesh) -> bool:
    """Whether `mesh.vertices` are the primitive's POSITION values in file order, decoded as
    trimesh was given them (`GltfBuffers.attribute`: sparse, quantized and compressed positions
    too), so that the file's other per-vertex values line up with them. Raises ValueError when
    POSITION cannot be read."""
    positions = buffers.attribute(attributes.get("POSITION"), "POSITION")
    return positions.shape == mesh.vertices.shape and np.array_equal(positions, mesh.vertices)


def gltf_tangents(path: str, mesh: Mesh, primitive: dict, buffers: GltfBuffers) -> np.ndarray | None:
    """The primitive's TANGENT as (n, 4) float32 aligned with mesh.vertices, or None (with a
    SceneLoadWarning saying why) when it cannot be used; None without a warning when it has none."""
    attributes = primitive.get("attributes")
    if not isinstance(attributes, dict) or "TANGENT" not in attributes:
        return None
    where = f"{path}: mesh {mesh.name!r}: TANGENT ignored"
    if "NORMAL" not in attributes or mesh.normals is None:
        warn(f"{where}: the primitive has no NORMAL (glTF: tangents are then ignored)")
        return None
    try:
        # the tangents are per file vertex: usable only if trimesh kept the file's vertices in order
        if not same_vertices(buffers, attributes, mesh):
            warn(f"{where}: the loaded vertices are not the file's POSITION values in file order")
            return None
        # float, or normalized signed byte / short (KHR_mesh_quantization)
        tangents = buffers.accessor(attributes["TANGENT"], 4, normalize=True, kinds=(5126, 5120, 5122))
    except (ValueError, TypeError, OSError) as exc:  # OSError: a buffer file that cannot be read
        warn(f"{where}: {one_line(exc)}")
        return None
    if len(tangents) != len(mesh.vertices):
        warn(f"{where}: {len(tangents)} tangents for {len(mesh.vertices)} vertices")
        return None
    if not np.all(np.isfinite(tangents)):
        warn(f"{where}: NaN or Inf values")
        return None
    tangents = tangents.astype(np.float32)
    # glTF's w is +1 or -1; a file's near-misses (0.999 ...) keep their sign
    tangents[:, 3] = np.where(tangents[:, 3] < 0, -1.0, 1.0)
    tangents.setflags(write=False)  # frozen, like the mesh's other arrays
    return tangents


def _unique_meshes(scene: Scene):
    seen = set()
    for mesh, _ in scene.meshes:
        if id(mesh) not in seen:  # one Mesh per primitive, placed by several nodes
            seen.add(id(mesh))
            yield mesh


def attach_gltf_tangents(path: str, scene: Scene, primitives: dict, buffers: GltfBuffers) -> None:
    """Set ``mesh.tangents`` on every mesh of `scene` from its glTF primitive's TANGENT, or None.
    `primitives` maps id(mesh) to the primitive (dict) the mesh was made from."""
    for mesh in _unique_meshes(scene):
        mesh.tangents = gltf_tangents(path, mesh, primitives[id(mesh)], buffers)


def gltf_colors(path: str, mesh: Mesh, primitive: dict, buffers: GltfBuffers) -> np.ndarray | None:
    """The primitive's COLOR_0 as (n, 4) float64 linear RGBA aligned with mesh.vertices (VEC3:
    alpha 1; normalized unsigned bytes and shorts decoded as glTF says, c / 255 and c / 65535), or
    None (with a SceneLoadWarning saying why) when it cannot be used; None without a warning when
    it has none."""
    attributes = primitive.get("attributes")
    if not isinstance(attributes, dict) or "COLOR_0" not in attributes:
        return None
    where = f"{path}: mesh {mesh.name!r}: COLOR_0 ignored"
    try:
        index = attributes["COLOR_0"]
        accessors = buffers.header.get("accessors", [])
        kind = accessors[index].get("type") if is_index(index, accessors) and \
            isinstance(accessors[index], dict) else None
        width = {"VEC3": 3, "VEC4": 4}.get(kind)
        if width is None:
            raise ValueError(f"accessor {index!r} is {kind!r}, not VEC3 or VEC4")
        if not same_vertices(buffers, attributes, mesh):
            raise ValueError("the loaded vertices are not the file's POSITION values in file order")
        colors = buffers.accessor(index, width, normalize=True, kinds=(5126, 5121, 5123))
    except (ValueError, TypeError, OSError) as exc:  # OSError: a buffer file that cannot be read
        warn(f"{where}: {one_line(exc)}")
        return None
    if len(colors) != len(mesh.vertices) or not np.all(np.isfinite(colors)):
        warn(f"{where}: {len(colors)} colours for {len(mesh.vertices)} vertices, or NaN / Inf values")
        return None
    out = np.ones((len(colors), 4))
    out[:, :width] = np.clip(colors, 0.0, 1.0)  # glTF: colour components lie in [0, 1]
    return out


def attach_gltf_colors(path: str, scene: Scene, primitives: dict, buffers: GltfBuffers) -> None:
    """Set ``mesh.colors`` on every mesh of `scene` from its glTF primitive's COLOR_0, or None.
    `primitives` maps id(mesh) to the primitive (dict) the mesh was made from."""
    from ..scene import vertex_colors

    for mesh in _unique_meshes(scene):
        colors = gltf_colors(path, mesh, primitives[id(mesh)], buffers)
        if colors is not None:
            colors = vertex_colors(colors, len(mesh.vertices))
            colors.setflags(write=False)  # frozen, like the mesh's other arrays
        mesh.colors = colors
