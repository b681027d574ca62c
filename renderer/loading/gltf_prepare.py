"""A glTF document checked and rewritten before trimesh reads it.

trimesh reads glTF geometry well, but a hostile or unusual file can make it fail in ways that
tell the user nothing, take minutes, or load something other than what the file says. This
module stands in front of it:

- `check_extensions`: ``extensionsRequired`` naming an extension the renderer does not
  implement is refused, as the glTF specification asks; a Draco-compressed file
  (KHR_draco_mesh_compression) needs the DracoPy package (``pip install DracoPy``), through which
  trimesh decodes it, and a meshopt-compressed one (EXT_meshopt_compression,
  KHR_meshopt_compression) the meshopt package (``pip install meshopt``), through which the
  loader decodes it, unless it may be read from its uncompressed fallback
  (`renderer.loading.gltf_meshopt`). KHR_mesh_quantization is always supported.
  ``KHR_lights_punctual`` must have the shape the extension defines.
- `node_transforms`: the world matrix of every node of the default scene, walked iteratively
  (a chain of 100,000 nested nodes is fine), each node at most once (glTF's nodes form trees;
  this also stops cycles and diamond-shaped hierarchies that would expand exponentially), every
  matrix finite.
- `for_trimesh`: the copy of the document trimesh decodes the geometry of, and nothing else:
  one mesh per primitive, tagged with the primitive it is (`PRIMITIVE_KEY`), each placed once by
  a node of its own without a transform, so that trimesh's transform graph (whose path search is
  quadratic in the depth of the hierarchy) has nothing to search: the loader places the
  primitives itself with `node_transforms`' matrices. Materials are blank and there are no
  textures, images or samplers: the loader reads them from the JSON, so trimesh opens no image.
  TRIANGLE_FAN primitives (mode 6), which trimesh skips, become TRIANGLES with their indices in
  a new data-URI buffer; so do, decoded, the geometry accessors trimesh would misread (sparse
  ones, KHR_mesh_quantization's integer POSITION, NORMAL and TEXCOORD_0, meshopt-compressed
  ones).
- `encode`: that document as the bytes trimesh is given (.gltf JSON, or GLB with the original
  BIN chunk).

Problems raise ValueError with a message in words that does not name the file (the loader
prefixes it).
"""
from __future__ import annotations

import base64
import json
import struct

import numpy as np

from .gltf_meshopt import check_meshopt, compression

#: Extensions a file may list in ``extensionsRequired``: those the renderer implements (the
#: Draco one when DracoPy is installed, and the meshopt ones when the meshopt package is, see
#: `check_extensions`).
SUPPORTED_REQUIRED_EXTENSIONS = frozenset({"KHR_lights_punctual", "KHR_texture_transform",
                                           "KHR_mesh_quantization"})
DRACO = "KHR_draco_mesh_compression"

#: The key of a geometry's trimesh metadata that names the glTF primitive it was decoded from,
#: [mesh index, primitive index]: `for_trimesh` puts it in the ``extras`` of the one-primitive
#: mesh it makes of each primitive, and trimesh copies a mesh's extras into the metadata of its
#: primitives' geometry.
PRIMITIVE_KEY = "renderer_gltf_primitive"

_TRIANGLES, _TRIANGLE_FAN = 4, 6
_IDENTITY = np.eye(4)
_IDENTITY.setflags(write=False)


def _draco_available() -> bool:
    try:
        import DracoPy  # noqa: F401  (trimesh decodes Draco primitives through it)
    except ImportError:
        return False
    return True


def _names(value, where: str) -> list:
    if value is None:
        return []
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ValueError(f"malformed glTF: {where} must be a list of extension names")
    return value


def check_extensions(header: dict, buffer_has_data=None) -> None:
    """Refuse what the renderer cannot honour: a required extension it does not implement, Draco
    data without DracoPy, meshopt-compressed buffer views without the meshopt package (unless
    their uncompressed fallback may be read: `renderer.loading.gltf_meshopt.check_meshopt`, with
    `buffer_has_data(i)` saying whether buffer i holds bytes; by default, whether it has a uri),
    a KHR_lights_punctual block of the wrong shape."""
    required = _names(header.get("extensionsRequired"), "'extensionsRequired'")
    _names(header.get("extensionsUsed"), "'extensionsUsed'")
    draco_prims = [p for m in header.get("meshes", []) if isinstance(m, dict)
                   for p in (m.get("primitives") if isinstance(m.get("primitives"), list) else [])
                   if isinstance(p, dict) and isinstance(p.get("extensions"), dict)
                   and DRACO in p["extensions"]]
    if (DRACO in required or draco_prims) and not _draco_available():
        raise ValueError(f"the meshes are compressed with {DRACO}, which needs the DracoPy "
                         "package: pip install DracoPy")
    if buffer_has_data is None:
        def buffer_has_data(i):
            buffers = header.get("buffers")
            return isinstance(buffers, list) and _index(i, buffers) and isinstance(buffers[i], dict) \
                and isinstance(buffers[i].get("uri"), str)
    supported = SUPPORTED_REQUIRED_EXTENSIONS | check_meshopt(header, buffer_has_data) \
        | ({DRACO} if draco_prims or DRACO in required else set())
    unsupported = [name for name in dict.fromkeys(required) if name not in supported]
    if unsupported:
        s = "s" if len(unsupported) > 1 else ""
        raise ValueError(f"the file requires the glTF extension{s} {', '.join(unsupported)}, "
                         "which this renderer does not support")
    extensions = header.get("extensions")
    if extensions is not None and not isinstance(extensions, dict):
        raise ValueError("malformed glTF: 'extensions' is not an object")
    lights = (extensions or {}).get("KHR_lights_punctual")
    if lights is not None:
        if not isinstance(lights, dict) or not isinstance(lights.get("lights", []), list):
            raise ValueError("malformed glTF: KHR_lights_punctual must be an object with a "
                             f"'lights' list, got {type(lights).__name__ if not isinstance(lights, dict) else 'an object without one'}")
        for k, light in enumerate(lights.get("lights", [])):
            if not isinstance(light, dict):
                raise ValueError(f"malformed glTF: KHR_lights_punctual light {k} is not an object")


def node_matrix(node: dict) -> np.ndarray | None:
    """A glTF node's local 4x4 matrix (column-major `matrix`, or T * R * S); None when the node
    has neither (the identity, skipped by the walk)."""
    if not any(key in node for key in ("matrix", "translation", "rotation", "scale")):
        return None
    if "matrix" in node:
        m = np.asarray(node["matrix"], dtype=np.float64)
        if m.shape != (16,):
            raise ValueError("'matrix' must hold 16 numbers")
        return m.reshape(4, 4).T
    t = np.asarray(node.get("translation", (0.0, 0.0, 0.0)), dtype=np.float64)
    q = np.asarray(node.get("rotation", (0.0, 0.0, 0.0, 1.0)), dtype=np.float64)
    s = np.asarray(node.get("scale", (1.0, 1.0, 1.0)), dtype=np.float64)
    if t.shape != (3,) or q.shape != (4,) or s.shape != (3,):
        raise ValueError("translation, rotation and scale must hold 3, 4 and 3 numbers")
    norm = np.linalg.norm(q)
    if not np.isfinite(norm) or norm == 0:
        raise ValueError("rotation must be a non-zero finite quaternion")
    x, y, z, w = q / norm
    rot = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    out = np.eye(4)
    out[:3, :3] = rot * s[None, :]
    out[:3, 3] = t
    return out


def _roots(header: dict, nodes: list) -> list:
    scenes = header.get("scenes")
    if scenes:
        index = header.get("scene", 0)
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(scenes):
            raise ValueError(f"malformed glTF: default scene {index!r} does not exist")
        roots = scenes[index].get("nodes", []) if isinstance(scenes[index], dict) else []
    else:
        children = set()
        for n in nodes:
            kids = n.get("children", []) if isinstance(n, dict) else []
            if isinstance(kids, list):
                children.update(c for c in kids if isinstance(c, int))
        roots = [i for i in range(len(nodes)) if i not in children]
    if not isinstance(roots, list):
        raise ValueError("malformed glTF: scene nodes is not a list")
    return roots


def node_transforms(header: dict) -> list[tuple[int, np.ndarray]]:
    """(node index, world matrix) for every node of the default scene, depth first in file
    order. Raises ValueError for a node that does not exist, a cycle, a node reached twice, an
    invalid or non-finite matrix."""
    nodes = header.get("nodes", [])
    out = []
    seen = set()
    on_path = set()
    # (node, parent's world matrix), or (node, None) to leave the node once its children are done
    stack = [(r, _IDENTITY) for r in reversed(_roots(header, nodes))]
    with np.errstate(all="ignore"):  # an overflow is reported below, in words
        while stack:
            i, parent = stack.pop()
            if parent is None:
                on_path.discard(i)
                continue
            if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < len(nodes) \
                    or not isinstance(nodes[i], dict):
                raise ValueError(f"malformed glTF: node {i!r} does not exist")
            if i in on_path:
                raise ValueError(f"malformed glTF: the node hierarchy has a cycle at node {i}")
            if i in seen:
                raise ValueError(f"malformed glTF: node {i} has more than one parent "
                                 "(glTF nodes form trees)")
            try:
                local = node_matrix(nodes[i])
            except (ValueError, TypeError) as exc:
                raise ValueError(f"node {i}: {' '.join(str(exc).split()) or type(exc).__name__}") from None
            world = parent if local is None else parent @ local
            if local is not None and not np.all(np.isfinite(world)):
                raise ValueError(f"node {i}: its transform is not finite (the matrices overflow "
                                 "or hold NaN or Inf)")
            out.append((i, world))
            seen.add(i)
            on_path.add(i)
            stack.append((i, None))
            children = nodes[i].get("children", [])
            if not isinstance(children, list):
                raise ValueError(f"malformed glTF: node {i}: 'children' is not a list")
            stack.extend((c, world) for c in reversed(children))
    return out


def _fan_indices(primitive: dict, header: dict, read_indices) -> np.ndarray:
    """The TRIANGLES indices of a TRIANGLE_FAN primitive: (v0, v_k, v_k+1) for each k, the
    winding of glTF's (v_k, v_k+1, v0)."""
    if "indices" in primitive:
        idx = np.asarray(read_indices(primitive["indices"]), dtype=np.float64).reshape(-1)
        if idx.size and (not np.all(np.isfinite(idx)) or idx.min() < 0 or idx.max() >= 2 ** 32):
            raise ValueError("triangle fan indices out of range")
        idx = idx.astype(np.int64)
    else:
        attributes = primitive.get("attributes")
        position = attributes.get("POSITION") if isinstance(attributes, dict) else None
        accessors = header.get("accessors", [])
        count = accessors[position].get("count") if isinstance(position, int) and \
            0 <= position < len(accessors) and isinstance(accessors[position], dict) else None
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            raise ValueError("triangle fan without a POSITION accessor count")
        idx = np.arange(count, dtype=np.int64)
    if len(idx) < 3:
        return np.zeros(0, dtype=np.uint32)
    k = np.arange(1, len(idx) - 1)
    return np.stack([np.full(len(k), idx[0]), idx[k], idx[k + 1]], axis=1).astype("<u4").reshape(-1)


#: What trimesh reads of a primitive as float vertex data (it takes other component types as they
#: are stored, without normalizing them) and therefore gets decoded when it is not plain.
_TRIMESH_FLOATS = ("POSITION", "NORMAL", "TEXCOORD_0")
_EMPTY_URI = "data:application/octet-stream;base64,"


def for_trimesh(header: dict, read_indices, source=None) -> dict:
    """A shallow copy of `header` (checked by `check_structure`) for trimesh to decode the
    geometry of:

    - one mesh per primitive, in file order, with the name of the glTF mesh it belongs to, so that
      trimesh names its geometry as it names the file's primitives (the mesh's name, made unique
      in file order: "tri", "tri_1" ...), and ``extras`` holding `PRIMITIVE_KEY`;
    - one node per such mesh, without a transform, all roots of the one scene;
    - blank materials (the primitives keep their material index, which makes trimesh keep their
      TEXCOORD_0), no textures, images, samplers or cameras;
    - triangle fans as triangles;
    - the geometry trimesh would misread given as plain arrays: trimesh ignores ``sparse``, takes
      integer POSITION, NORMAL and TEXCOORD_0 (KHR_mesh_quantization) without normalizing them,
      and cannot read meshopt-compressed views. Such a POSITION, NORMAL or TEXCOORD_0 becomes a
      float accessor holding `source.attribute`'s values, such indices a uint32 accessor; every
      other accessor that is sparse or on a decoded view becomes an empty placeholder (trimesh
      reads every accessor, and the loader reads those from the file itself), decoded views
      become empty, and buffers without data (meshopt fallback placeholders) empty data URIs.

    `read_indices(accessor index)` returns an index accessor's values; `source` is the file's
    `renderer.loading.gltf_buffers.GltfBuffers`, needed when anything is decoded (a ValueError
    otherwise)."""
    out = dict(header)
    buffers = list(header.get("buffers", []))
    views = list(header.get("bufferViews", []))
    accessors = list(header.get("accessors", []))
    originals = header.get("accessors", [])
    decoded = {v for v in range(len(views)) if source is not None and source.decodes(v)}
    data_buffer = len(buffers)  # the buffer every new accessor's bytes go in, a data URI
    blob = bytearray()
    made: dict = {}  # (accessor index, what it is read as) -> the plain accessor's index

    def plain(a) -> bool:  # trimesh reads accessor `a` as the file stores it
        acc = originals[a] if _index(a, originals) else None
        return not isinstance(acc, dict) or ("sparse" not in acc and acc.get("bufferView") not in decoded)

    def add(values: np.ndarray, component: int, kind: str) -> int:
        views.append({"buffer": data_buffer, "byteOffset": len(blob), "byteLength": values.nbytes})
        blob.extend(values.tobytes())
        blob.extend(b"\0" * (-len(blob) % 4))
        accessors.append({"bufferView": len(views) - 1, "componentType": component,
                          "count": int(len(values)), "type": kind})
        return len(accessors) - 1

    def decoded_accessor(a, role: str) -> int:
        if (a, role) not in made:
            if source is None:
                raise ValueError(f"accessor {a} ({role}) is sparse, quantized or compressed and "
                                 "no buffers were given to decode it")
            if role == "indices":
                values = np.asarray(read_indices(a), dtype=np.float64).reshape(-1)
                if values.size and (not np.all(np.isfinite(values)) or values.min() < 0 or values.max() >= 2 ** 32):
                    raise ValueError(f"accessor {a}: indices out of range")
                made[(a, role)] = add(values.astype("<u4"), 5125, "SCALAR")
            else:
                values = source.attribute(a, role)
                made[(a, role)] = add(values.astype("<f4"), 5126, "VEC2" if values.shape[1] == 2 else "VEC3")
        return made[(a, role)]

    meshes = []
    for i, m in enumerate(header.get("meshes", [])):
        for j, p in enumerate(m["primitives"]):
            if p.get("mode") == _TRIANGLE_FAN:
                tri = _fan_indices(p, header, read_indices)
                p = dict(p, mode=_TRIANGLES, indices=add(tri, 5125, "SCALAR"))
            draco = isinstance(p.get("extensions"), dict) and DRACO in p["extensions"]
            if not draco:  # (trimesh's Draco decoder fills the accessors of those itself)
                attributes = {}
                for name, a in p["attributes"].items():
                    if name in _TRIMESH_FLOATS and (not plain(a) or originals[a].get("componentType") != 5126):
                        attributes[name] = decoded_accessor(a, name)
                    elif plain(a):
                        attributes[name] = a
                    # else: read from the file by the loader (TANGENT, COLOR_0 ...), not by trimesh
                p = dict(p, attributes=attributes)
                if "indices" in p and p["indices"] < len(originals) and not plain(p["indices"]):
                    p["indices"] = decoded_accessor(p["indices"], "indices")
            entry = {"primitives": [p], "extras": {PRIMITIVE_KEY: [i, j]}}
            if "name" in m:  # absent, trimesh names it "GLTF", as it would the file's mesh
                entry["name"] = m["name"]
            meshes.append(entry)
    out["meshes"] = meshes
    out["nodes"] = [{"mesh": k} for k in range(len(meshes))]
    out["scenes"] = [{"nodes": list(range(len(meshes)))}]
    out["scene"] = 0
    if "materials" in header:
        out["materials"] = [{} for _ in header["materials"]]
    for key in ("textures", "images", "samplers", "cameras"):
        out.pop(key, None)
    placeholders = [a for a in range(len(originals)) if not plain(a)]
    if not (decoded or placeholders or len(accessors) > len(originals)):
        return out
    for a in placeholders:
        accessors[a] = {"componentType": 5126, "type": "SCALAR", "count": 0}
    for v in decoded:
        views[v] = {"buffer": data_buffer, "byteOffset": 0, "byteLength": 0}
    if source is not None:
        used = {view.get("buffer") for view in views}
        for b in range(len(buffers)):
            if b not in used and not source.has_data(b):
                buffers[b] = {"byteLength": 0, "uri": _EMPTY_URI}
    buffers.append({"byteLength": len(blob), "uri": _EMPTY_URI + base64.b64encode(bytes(blob)).decode("ascii")})
    out.update(buffers=buffers, bufferViews=views, accessors=accessors)
    return out


def encode(header: dict, is_glb: bool, bin_chunk: bytes | None) -> bytes:
    """`header` as the bytes of a .gltf (JSON) or, with `is_glb`, a GLB holding `bin_chunk`
    (the original file's BIN chunk, or None)."""
    js = json.dumps(header, separators=(",", ":")).encode("utf-8")
    if not is_glb:
        return js
    js += b" " * (-len(js) % 4)
    parts = [struct.pack("<I4s", len(js), b"JSON"), js]
    if bin_chunk is not None:
        pad = b"\0" * (-len(bin_chunk) % 4)
        parts += [struct.pack("<I4s", len(bin_chunk) + len(pad), b"BIN\0"), bin_chunk, pad]
    body = b"".join(parts)
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


_COMPONENT_BYTES = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
_TYPE_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _index(value, items) -> bool:
    return _is_int(value) and 0 <= value < len(items)


def check_structure(header: dict, buffer_size) -> None:
    """The references and byte ranges trimesh follows without checking them, checked first, so
    that a bad file gets a sentence (accessor 3 has type 'VEC7' ...) rather than trimesh's
    KeyError or AssertionError. `buffer_size(i)` is the length in bytes of buffer i."""
    buffers = header.get("buffers", [])
    views = header.get("bufferViews", [])
    accessors = header.get("accessors", [])
    sizes: dict = {}
    for i, view in enumerate(views):
        if not isinstance(view, dict):
            raise ValueError(f"malformed glTF: bufferView {i} is not an object")
        b = view.get("buffer")
        if not _index(b, buffers) or not isinstance(buffers[b], dict):
            raise ValueError(f"malformed glTF: bufferView {i} refers to buffer {b!r}, which does not exist")
        start, length = view.get("byteOffset", 0), view.get("byteLength")
        if not (_is_int(start) and start >= 0 and _is_int(length) and length >= 0):
            raise ValueError(f"malformed glTF: bufferView {i} has an invalid byteOffset or byteLength")
        stride = view.get("byteStride")
        if stride is not None and not (_is_int(stride) and 4 <= stride <= 252):
            raise ValueError(f"malformed glTF: bufferView {i} has byteStride {stride!r} "
                             "(glTF allows 4 to 252)")
        if b not in sizes:
            sizes[b] = buffer_size(b)
        size = sizes[b]
        if compression(view) is not None and size == 0 and "uri" not in buffers[b]:
            # a meshopt placeholder buffer: no bytes, but a byteLength that must hold the views
            # decoded into it (the compressed bytes are checked where they are decoded)
            declared = buffers[b].get("byteLength")
            size = declared if _is_int(declared) and declared >= 0 else 0
        if start + length > size:
            raise ValueError(f"malformed glTF: bufferView {i} runs past the end of buffer {b} "
                             f"(bytes {start}..{start + length} of {size})")
    for i, acc in enumerate(accessors):
        if not isinstance(acc, dict):
            raise ValueError(f"malformed glTF: accessor {i} is not an object")
        kind, width = acc.get("type"), _TYPE_WIDTH.get(acc.get("type")) if isinstance(acc.get("type"), str) else None
        if width is None:
            raise ValueError(f"malformed glTF: accessor {i} has type {kind!r}, which is not a glTF "
                             f"accessor type ({', '.join(_TYPE_WIDTH)})")
        component = acc.get("componentType")
        if not _is_int(component) or component not in _COMPONENT_BYTES:
            raise ValueError(f"malformed glTF: accessor {i} has componentType {component!r}, which "
                             f"is not a glTF component type ({', '.join(map(str, _COMPONENT_BYTES))})")
        count, offset = acc.get("count"), acc.get("byteOffset", 0)
        if not (_is_int(count) and count >= 0 and _is_int(offset) and offset >= 0):
            raise ValueError(f"malformed glTF: accessor {i} has an invalid count or byteOffset")
        v = acc.get("bufferView")
        if v is None:
            continue  # zeros, sparse or extension data (Draco)
        if not _index(v, views):
            raise ValueError(f"malformed glTF: accessor {i} refers to bufferView {v!r}, which does not exist")
        element = _COMPONENT_BYTES[component] * width
        stride = views[v].get("byteStride") or element
        end = offset + (stride * (count - 1) + element if count else 0)
        if end > views[v]["byteLength"]:
            raise ValueError(f"malformed glTF: accessor {i} ({count} x {kind}) runs past the end of "
                             f"bufferView {v} ({end} of {views[v]['byteLength']} bytes)")
    materials = header.get("materials", [])
    for m, mesh in enumerate(header.get("meshes", [])):
        prims = mesh.get("primitives") if isinstance(mesh, dict) else None
        if not isinstance(prims, list):
            raise ValueError(f"malformed glTF: mesh {m} has no 'primitives' list")
        for p, prim in enumerate(prims):
            where = f"malformed glTF: mesh {m} primitive {p}"
            if not isinstance(prim, dict) or not isinstance(prim.get("attributes"), dict):
                raise ValueError(f"{where} has no 'attributes' object")
            for name, a in prim["attributes"].items():
                if not _index(a, accessors):
                    raise ValueError(f"{where}: attribute {name} refers to accessor {a!r}, which does not exist")
            if "POSITION" not in prim["attributes"]:
                raise ValueError(f"{where} has no POSITION attribute")
            if "indices" in prim and not _index(prim["indices"], accessors):
                raise ValueError(f"{where}: indices refer to accessor {prim['indices']!r}, which does not exist")
            if "material" in prim and not _index(prim["material"], materials):
                raise ValueError(f"{where} refers to material {prim['material']!r}, which does not exist")
            mode = prim.get("mode", _TRIANGLES)
            if not _is_int(mode) or not 0 <= mode <= 6:
                raise ValueError(f"{where} has mode {mode!r} (glTF modes are 0 to 6)")
    for i, image in enumerate(header.get("images", [])):
        if not isinstance(image, dict):
            raise ValueError(f"malformed glTF: image {i} is not an object")
        if "bufferView" in image and not _index(image["bufferView"], views):
            raise ValueError(f"malformed glTF: image {i} refers to bufferView {image['bufferView']!r}, "
                             "which does not exist")
        if "uri" in image and not isinstance(image["uri"], str):
            raise ValueError(f"malformed glTF: image {i} has a uri that is not a string")
    meshes = header.get("meshes", [])
    for i, node in enumerate(header.get("nodes", [])):
        if isinstance(node, dict) and "mesh" in node and not _index(node["mesh"], meshes):
            raise ValueError(f"malformed glTF: node {i} refers to mesh {node['mesh']!r}, which does not exist")
    for i, mat in enumerate(materials):  # the loader reads them (renderer.loading.gltf_materials)
        if not isinstance(mat, dict):
            raise ValueError(f"malformed glTF: material {i} is not an object")
        for key in ("pbrMetallicRoughness", "extensions"):  # null, [] or "" count as absent
            if mat.get(key) and not isinstance(mat[key], dict):
                raise ValueError(f"malformed glTF: material {i}: {key!r} is not an object")


def trimesh_failure(exc: BaseException) -> str:
    """What a trimesh exception on a file that passed `check_structure` means, in words."""
    text = " ".join(str(exc).split())
    if isinstance(exc, KeyError):
        return f"a reference to {exc.args[0]!r} that the file does not define" if exc.args else "a missing reference"
    if isinstance(exc, IndexError):
        return f"an index out of range ({text})" if text else "an index out of range"
    if isinstance(exc, AssertionError):
        return f"inconsistent data ({text})" if text else "inconsistent buffer, bufferView or accessor data"
    if isinstance(exc, MemoryError):
        return "too large to load (out of memory)"
    return f"{text} ({type(exc).__name__})" if text else type(exc).__name__
