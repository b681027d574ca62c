"""glTF 2.0 scenes (.gltf + .bin, and GLB): the document parsed once, checked and flattened
(`renderer.loading.gltf_prepare`), its geometry decoded by trimesh, everything else read from the
JSON: materials (`gltf_materials`), TANGENT and COLOR_0 (`gltf_attributes`), cameras and lights
(`gltf_nodes`).

`load_gltf` reads the file with ``trimesh.load(..., force="scene", process=False,
maintain_order=True)`` and turns every mesh of the default scene into
``scene.add(Mesh(...), pose=T)`` with its node's world transform T. Nothing is merged, welded
or reordered. Vertex normals are passed on only when the file has them; otherwise
``normals=None`` and the renderer computes them.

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
from .gltf_buffers import GltfBuffers, buffer_size, glb_binary_chunk
from .gltf_materials import GltfMaterials, external, gltf_primitive_materials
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
    try:
        gltf_prepare.check_extensions(header)
        file_buffers = GltfBuffers(header, data, is_glb, folder)
        gltf_prepare.check_structure(header, lambda i: buffer_size(header, i, data, is_glb, folder))
        tri_header = gltf_prepare.for_trimesh(
            header, transforms, lambda i: file_buffers.accessor(i, 1, normalize=False))
    except RefusedFileError as exc:
        raise SceneLoadError(f"{path}: {exc}") from None
    except (ValueError, TypeError, OSError) as exc:
        raise SceneLoadError(f"{path}: {one_line(exc)}") from None
    tri_data = gltf_prepare.encode(tri_header, is_glb, glb_binary_chunk(data) if is_glb else None)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tscene = trimesh.load(io.BytesIO(tri_data), file_type="glb" if is_glb else "gltf",
                                  resolver=scene_resolver(path, allow_outside),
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
    materials = GltfMaterials(path, header, data, is_glb, folder, missing_images, refused_images,
                              textures, gltf_primitive_materials(tri_header))
    converter = TrimeshConverter(path, default, materials.material, trimesh_colors=False,
                                 textures=textures)
    scene = converter.build(tscene, tscene.graph.nodes_geometry)
    buffers = GltfBuffers(tri_header, data, is_glb, folder)  # each buffer read once for both
    attach_gltf_tangents(path, tri_header, buffers, scene)
    attach_gltf_colors(path, tri_header, buffers, scene)
    cameras, lights = cameras_and_lights(path, header, want_lights, transforms)
    scene.cameras.extend(cameras)
    scene.lights.extend(lights)
    return scene
