"""glTF 2.0 scenes (.gltf + .bin, and GLB): the document parsed once, checked and flattened
(`renderer.loading.gltf_prepare`), its geometry decoded by trimesh, everything else read from the
JSON: materials, textures and images (`gltf_materials`), TANGENT and COLOR_0 (`gltf_attributes`),
cameras and lights (`gltf_nodes`).

trimesh is given a copy of the document holding one mesh per primitive, each tagged with the
(mesh, primitive) indices it comes from (`gltf_prepare.for_trimesh`), and reads it with
``trimesh.load(..., force="scene", process=False, maintain_order=True)``; its geometry is tied
back to the file's primitives by that tag, never by trimesh's names. Every triangle primitive of
every mesh node of the default scene then becomes ``scene.add(Mesh(...), pose=T)`` with the
node's world transform T (one Mesh per primitive, shared by the nodes that place it, named as
trimesh names the file's primitives: the mesh's name, or "GLTF", made unique in file order), with
the material the primitive's ``material`` index names. Nothing is merged, welded or reordered.
UVs are trimesh's TEXCOORD_0, V flipped. Vertex normals are passed on only when the file has them;
otherwise ``normals=None`` and the renderer computes them.

Sparse accessors (glTF 2.0, 3.6.2.3), the integer attributes of KHR_mesh_quantization and buffer
views compressed with EXT_meshopt_compression or KHR_meshopt_compression are decoded by the
loader (`gltf_buffers`, `gltf_meshopt`), and trimesh is given the decoded POSITION, NORMAL,
TEXCOORD_0 and indices (it ignores ``sparse`` and would take quantized values without
normalizing them): normalized integers are mapped as glTF says, the others taken as stored, for
the node transform (positions) or KHR_texture_transform (UVs) to dequantize; quantized normals
are made unit length.

Referenced files (`renderer.loading.file_access`) are checked before trimesh is given the
document: a buffer that may not be read is an error, an image a warning (the texture is dropped).
"""
from __future__ import annotations

import io
import json
import os
import struct
import warnings

from ..scene import Material, Scene
from .errors import SceneFileNotFoundError, SceneLoadError, one_line
from .file_access import RefusedFileError, check_referenced, reference_path, scene_resolver
from .gltf_attributes import attach_gltf_colors, attach_gltf_tangents
from .gltf_uv_sets import apply_texture_coordinates
from .gltf_buffers import GltfBuffers, buffer_size, glb_binary_chunk, is_index
from .gltf_materials import GltfMaterials, external
from .gltf_nodes import cameras_and_lights, world_transforms
from .textures import TextureCache
from .trimesh_scene import TrimeshConverter


def parse_glb(path: str, data: bytes) -> dict:
    """The JSON document of the GLB file `data` (checked as `parse_json` does)."""
    if len(data) < 20 or data[:4] != b"glTF":
        raise SceneLoadError(f"{path}: not a GLB file (bad header)")
    version, length = struct.unpack_from("<II", data, 4)
    if version != 2:
        raise SceneLoadError(f"{path}: glTF version {version} is not supported (only 2.0)")
    if length > len(data):
        raise SceneLoadError(f"{path}: truncated GLB file ({len(data)} of {length} bytes)")
    chunk_len, chunk_type = struct.unpack_from("<II", data, 12)
    if chunk_type != 0x4E4F534A:
        raise SceneLoadError(f"{path}: malformed GLB: the first chunk is not JSON")
    if 20 + chunk_len > len(data):
        raise SceneLoadError(f"{path}: truncated GLB file (JSON chunk)")
    return parse_json(path, data[20:20 + chunk_len])


def parse_json(path: str, raw: bytes) -> dict:
    """The glTF document `raw` (JSON bytes): an object with a 2.x ``asset.version`` whose
    top-level arrays are lists. Raises SceneLoadError in words."""
    try:
        header = json.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError:
        raise SceneLoadError(f"{path}: malformed glTF: JSON is not UTF-8 text") from None
    except json.JSONDecodeError as exc:
        raise SceneLoadError(f"{path}: malformed glTF JSON: {exc.msg} at line {exc.lineno} "
                             f"column {exc.colno}") from None
    except ValueError:  # Python's cap on the digits of an integer literal
        raise SceneLoadError(f"{path}: malformed glTF JSON: a number with thousands of "
                             "digits") from None
    except RecursionError:
        raise SceneLoadError(f"{path}: malformed glTF JSON: nested too deeply") from None
    if not isinstance(header, dict):
        raise SceneLoadError(f"{path}: malformed glTF: the JSON is not an object")
    asset = header.get("asset")
    if not isinstance(asset, dict) or "version" not in asset:
        raise SceneLoadError(f"{path}: malformed glTF: no 'asset' with a 'version'")
    if not str(asset["version"]).startswith("2"):
        raise SceneLoadError(f"{path}: glTF version {asset['version']} is not supported (only 2.0)")
    for key in ("nodes", "meshes", "accessors", "bufferViews", "buffers", "materials", "cameras",
                "scenes", "images", "textures", "samplers"):
        if key in header and not isinstance(header[key], list):
            raise SceneLoadError(f"{path}: malformed glTF: {key!r} is not a list")
    return header


def load_gltf(path: str, data: bytes, default: Material | None, want_lights: bool,
              glb_name: bool, allow_outside: bool = False) -> Scene:
    """The scene of the glTF or GLB file at `path` whose bytes are `data` (`glb_name`: the file is
    named .glb). `default` replaces `DEFAULT_MATERIAL` for primitives without a material;
    `want_lights=False` skips KHR_lights_punctual."""
    import trimesh

    # the content decides (a .gltf may hold GLB bytes and the reverse), else the extension
    is_glb = data[:4] == b"glTF" or (glb_name and data.lstrip()[:1] != b"{")
    header = parse_glb(path, data) if is_glb else parse_json(path, data)
    if not header.get("meshes"):
        raise SceneLoadError(f"{path}: no triangles found (the file has no meshes)")
    folder = os.path.dirname(os.path.abspath(path))
    from . import gltf_prepare

    # Referenced files, checked before trimesh is given them (renderer/loading/file_access.py): a
    # buffer that may not be read is an error, an image a warning (the texture is dropped).
    for i, buf in enumerate(header.get("buffers", [])):
        uri = buf.get("uri") if isinstance(buf, dict) else None
        if external(uri):
            try:
                check_referenced(reference_path(folder, uri), folder, allow_outside)
            except FileNotFoundError:
                raise SceneFileNotFoundError(f"{path}: buffer file not found: {uri}") from None
            except RefusedFileError as exc:
                raise SceneLoadError(f"{path}: buffer {i} ({uri!r}) not read: {exc}") from None
    missing_images = set()
    refused_images: dict = {}  # image index -> why it is not read
    for i, img in enumerate(header.get("images", [])):
        uri = img.get("uri") if isinstance(img, dict) else None
        if external(uri):
            try:
                check_referenced(reference_path(folder, uri), folder, allow_outside)
            except FileNotFoundError:
                missing_images.add(i)
            except RefusedFileError as exc:
                refused_images[i] = str(exc)

    # Checked and flattened before trimesh sees it (renderer/loading/gltf_prepare.py): required
    # extensions, node trees of any depth, triangle fans.
    transforms = world_transforms(path, header)
    buffers = GltfBuffers(header, data, is_glb, folder)  # each buffer read once, for all that follows
    try:
        gltf_prepare.check_extensions(header, buffers.has_data)
        gltf_prepare.check_structure(header, lambda i: buffer_size(header, i, data, is_glb, folder))
        tri_header = gltf_prepare.for_trimesh(header, lambda i: buffers.accessor(i, 1, normalize=False),
                                              buffers)
    except RefusedFileError as exc:
        raise SceneLoadError(f"{path}: {exc}") from None
    except (ValueError, TypeError, OSError) as exc:
        raise SceneLoadError(f"{path}: {one_line(exc)}") from None
    tri_data = gltf_prepare.encode(tri_header, is_glb, glb_binary_chunk(data) if is_glb else None)
    del tri_header
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tscene = trimesh.load(io.BytesIO(tri_data), file_type="glb" if is_glb else "gltf",
                                  resolver=scene_resolver(path, allow_outside, buffers.read_file),
                                  force="scene", process=False, maintain_order=True)
    except (SceneLoadError, SceneFileNotFoundError):
        raise
    except RefusedFileError as exc:
        raise SceneLoadError(f"{path}: {exc}") from None
    except FileNotFoundError as exc:
        raise SceneFileNotFoundError(f"{path}: referenced file not found: {one_line(exc)}") from None
    except Exception as exc:
        raise SceneLoadError(f"{path}: malformed glTF: {gltf_prepare.trimesh_failure(exc)}") from None
    del tri_data

    textures = TextureCache()
    materials = GltfMaterials(path, header, buffers, folder, missing_images, refused_images, textures)
    converter = TrimeshConverter(path, default, trimesh_colors=False, textures=textures)
    scene, primitives = _place_primitives(path, header, transforms, _primitive_geometry(path, tscene),
                                          converter, materials)
    # once every mesh is built, all tangents, then all colours: the order of their warnings
    attach_gltf_tangents(path, scene, primitives, buffers)
    attach_gltf_colors(path, scene, primitives, buffers)
    apply_texture_coordinates(path, scene, primitives, materials.coordinates, buffers)
    cameras, lights = cameras_and_lights(path, header, want_lights, transforms)
    scene.cameras.extend(cameras)
    scene.lights.extend(lights)
    return scene


def _primitive_geometry(path: str, tscene) -> dict:
    """(mesh index, primitive index) -> (trimesh's name, trimesh geometry) of every primitive
    trimesh decoded, from the tag `for_trimesh` gave each (trimesh decodes no geometry for
    LINE_LOOP and LINE_STRIP primitives)."""
    from .gltf_prepare import PRIMITIVE_KEY

    out: dict = {}
    for gname, geom in tscene.geometry.items():
        metadata = getattr(geom, "metadata", None)
        tag = metadata.get(PRIMITIVE_KEY) if isinstance(metadata, dict) else None
        key = tuple(tag) if isinstance(tag, (list, tuple)) and len(tag) == 2 else None
        if key is None or key in out:  # not what for_trimesh wrote: a trimesh we do not know
            raise SceneLoadError(f"{path}: trimesh gave geometry {gname!r} that is not one of the "
                                 "file's primitives")
        out[key] = (gname, geom)
    return out


def _place_primitives(path: str, header: dict, transforms: list, geometry: dict,
                      converter: TrimeshConverter, materials: GltfMaterials):
    """The Scene of every triangle primitive of every mesh node of `transforms` (node index, world
    matrix), one Mesh per primitive (shared by the nodes that place it) named as trimesh names its
    geometry, with the material of the primitive's ``material`` index; and id(Mesh) -> its glTF
    primitive (dict)."""
    import trimesh

    nodes, meshes = header.get("nodes", []), header["meshes"]
    scene = Scene()
    built: dict = {}  # (mesh index, primitive index) -> Mesh
    primitives: dict = {}
    skipped = 0
    placed = [(i, world) for i, world in transforms if "mesh" in nodes[i]]
    # Last node first, each mesh's primitives in file order: the order in which trimesh's reader
    # placed the flattened nodes when it placed them (it walks them as a stack), kept so that
    # scene.meshes, and the instance and triangle ids that follow it, stay what they were.
    for i, world in reversed(placed):
        m = nodes[i]["mesh"]
        for j, primitive in enumerate(meshes[m]["primitives"]):
            if (m, j) not in geometry:
                continue
            gname, geom = geometry[(m, j)]
            if not isinstance(geom, trimesh.Trimesh):  # POINTS, LINES
                skipped += 1
                continue
            if len(geom.faces) == 0:
                continue
            mesh = built.get((m, j))
            if mesh is None:
                if "material" in primitive:
                    material = materials.material(primitive["material"])
                else:
                    material = converter.default_material()
                mesh = converter.mesh(geom, gname, material,
                                      file_normals=_has_normals(header, primitive, len(geom.vertices)))
                built[(m, j)] = mesh
                primitives[id(mesh)] = primitive
            converter.place(scene, mesh, world, i)
    converter.finish(scene, skipped)
    return scene, primitives


def _has_normals(header: dict, primitive: dict, vertex_count: int) -> bool:
    """Whether trimesh holds the primitive's own NORMAL values: its attributes name a VEC3
    accessor with one normal per vertex (trimesh keeps a NORMAL of another shape nowhere, and
    would compute normals of its own)."""
    index = primitive["attributes"].get("NORMAL")
    accessors = header.get("accessors", [])
    if not is_index(index, accessors):
        return False
    return accessors[index].get("type") == "VEC3" and accessors[index].get("count") == vertex_count
