"""Loading scenes from files: Wavefront OBJ (with MTL), read by us; glTF 2.0 (.gltf + .bin) and
GLB, whose geometry trimesh decodes; and the geometry formats PLY, STL and OFF, through trimesh.

`load_scene(path)` reads the file once and hands its bytes to the reader of its format; every
mesh becomes ``scene.add(Mesh(...), pose=T)`` with its node's world transform T. Nothing is
merged, welded or reordered. `scene_from_trimesh` takes a trimesh object built in memory.

The modules, one job each:

- `scene_files`: `load_scene`, the file read once and sent to its format's reader.
- `obj`, with `obj_reader` (the OBJ grammar) and `mtl` (MTL libraries and the texture files they
  name): OBJ scenes.
- `gltf`: glTF and GLB documents, checked and flattened by `gltf_prepare`, their geometry
  decoded by trimesh; `gltf_buffers` (buffers, bufferViews and accessors, sparse ones included),
  `gltf_meshopt` (meshopt-compressed bufferViews), `gltf_materials` (materials, textures,
  samplers, material extensions), `gltf_attributes` (TANGENT, COLOR_0), `gltf_uv_sets` (texture
  coordinate sets and transforms) and `gltf_nodes` (cameras and lights) read the rest from the
  JSON.
- `geometry_files`: PLY, STL and OFF; `trimesh_scene`: trimesh geometry -> `Mesh`, and
  `scene_from_trimesh`.
- `materials` (the default material, the glTF PBR -> Blinn-Phong mapping, trimesh's material
  objects), `textures` (the textures of one load, shared between materials), `file_access`
  (which referenced files may be read), `errors` (exceptions, warnings, one-line messages).

Geometry
    Vertex normals are passed on only when the file has them; otherwise ``normals=None`` and the
    renderer computes them. UVs are passed on when present, with (0, 0) the bottom-left of the
    image (trimesh flips glTF's V on load). Vertex colours (glTF COLOR_0, PLY, OBJ ``v x y z r g
    b``, trimesh's face colours) are passed on in linear colour. An OBJ file gives one Mesh per
    ``usemtl`` material (`renderer.loading.obj`).

Materials
    OBJ's MTL values are mapped one to one (`renderer.loading.mtl`); glTF's metallic-roughness
    materials are approximated in Blinn-Phong (`renderer.loading.materials`,
    `renderer.loading.gltf_materials`). Faces without a material get ``DEFAULT_MATERIAL``'s
    values, or the `default_material` given to `load_scene`.

Referenced files (renderer/loading/file_access.py)
    Textures, material libraries and buffers are read only when they lie, after symlinks, in the
    scene file's folder (or below it), are regular files (no FIFO, device or folder) and are at
    most 1 GiB; ``allow_outside=True`` lifts the folder rule. A refused texture or library is a
    warning and is dropped; a refused buffer is an error. glTF documents are checked and
    flattened before trimesh reads them (renderer/loading/gltf_prepare.py): required extensions,
    the node tree (any depth, each node once), references and byte ranges, triangle fans, and the
    sparse, quantized (KHR_mesh_quantization) and meshopt-compressed geometry trimesh would
    misread, decoded. World coordinates beyond ±1e18 are refused (renderer/scene_range.py).

The loaded Scene has ambient 0 and a black background: files carry no ambient intensity; the
command line supplies a small one (DEFAULT_AMBIENT in renderer/cli.py), so that an MTL's
`Ka 1 1 1`, as Blender and photogrammetry tools write it, is a dim ambient term and not white.
Meshes without a material get DEFAULT_MATERIAL, whose ka = kd for the same reason.

Errors
    `SceneFileNotFoundError` (a FileNotFoundError) for a missing scene file or a missing glTF buffer;
    `SceneLoadError` (a ValueError) for an unsupported extension, an empty or malformed file, a
    file without triangles, face indices out of range, NaN or Inf coordinates and invalid material
    or camera values, and texture images that exist but cannot be used. Each message is one line
    and names the file; for OBJ files, also the line (`renderer.loading.obj_reader` lists what is
    accepted, what is skipped with a warning and what is an error).
"""
from .errors import SceneFileNotFoundError, SceneLoadError, SceneLoadWarning
from .materials import DEFAULT_MATERIAL, pbr_to_blinn_phong
from .scene_files import SUPPORTED_EXTENSIONS, load_scene
from .trimesh_scene import scene_from_trimesh

__all__ = ["DEFAULT_MATERIAL", "SUPPORTED_EXTENSIONS", "SceneFileNotFoundError", "SceneLoadError",
           "SceneLoadWarning", "load_scene", "pbr_to_blinn_phong", "scene_from_trimesh"]
