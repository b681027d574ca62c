"""The bytes behind a glTF document: buffers (external files, data URIs, the GLB BIN chunk), the
bufferViews that slice them (decoded when compressed with EXT_meshopt_compression or
KHR_meshopt_compression, `renderer.loading.gltf_meshopt`) and the accessors that view those, sparse
ones included, read by us where trimesh does not pass the data on (TANGENT, the exact COLOR_0,
embedded images) or does not read it right (sparse, quantized and compressed geometry, which
`renderer.loading.gltf_prepare.for_trimesh` hands trimesh decoded).
"""
from __future__ import annotations

import base64
import os
import struct

import numpy as np

from .file_access import MAX_REFERENCED_BYTES, read_referenced, reference_path
from .gltf_meshopt import compression, decode_view, decoder_available, missing_decoder

# componentType -> (numpy dtype, divisor of a normalized integer: the glTF 2.0 rules
# max(c / (2^(b-1) - 1), -1) for signed and c / (2^b - 1) for unsigned types)
GLTF_COMPONENTS = {5120: ("<i1", 127.0), 5121: ("<u1", 255.0), 5122: ("<i2", 32767.0),
                   5123: ("<u2", 65535.0), 5125: ("<u4", None), 5126: ("<f4", None)}
GLTF_TYPE_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}


def is_index(value, items) -> bool:
    """Whether `value` is an int (not a bool) indexing the list `items`."""
    return isinstance(value, int) and not isinstance(value, bool) and 0 <= value < len(items)


def glb_binary_chunk(data: bytes) -> bytes | None:
    """The BIN chunk of a GLB file, or None."""
    try:
        json_len = struct.unpack_from("<I", data, 12)[0]
        offset = 20 + json_len + (-json_len % 4)
        length, kind = struct.unpack_from("<II", data, offset)
        if kind != 0x004E4942:
            return None
        return data[offset + 8:offset + 8 + length]
    except struct.error:
        return None


def data_uri_bytes(uri: str) -> bytes:
    """The bytes of a base64 data URI ("data:...;base64,..."). Raises ValueError (or IndexError
    without a comma)."""
    return base64.b64decode(uri.split(",", 1)[1])


def buffer_size(header: dict, index: int, data: bytes, is_glb: bool, folder: str) -> int:
    """The length in bytes of buffer `index`: its file's size (checked by `load_gltf`), its data
    URI decoded, or the GLB BIN chunk's; 0 when it has no data."""
    buf = header["buffers"][index]
    uri = buf.get("uri")
    if isinstance(uri, str) and not uri.startswith("data:"):
        return os.path.getsize(reference_path(folder, uri))
    if isinstance(uri, str):
        try:
            return len(data_uri_bytes(uri))
        except (ValueError, IndexError):
            raise ValueError(f"buffer {index} has a data URI that is not base64") from None
    if is_glb and index == 0:
        chunk = glb_binary_chunk(data)
        return 0 if chunk is None else len(chunk)
    return 0


class GltfBuffers:
    """The bytes of a glTF file's buffers, read once each: external files, data URIs, GLB BIN;
    the bufferViews over them (`view`, meshopt-compressed ones decoded once each) and the
    accessors over those (`accessor`, sparse ones included; `attribute`, vertex data as trimesh
    is given it).

    `read_file` is also trimesh's way to the buffer files (`renderer.loading.file_access.
    scene_resolver`), so that a file trimesh reads is not read again for what it does not pass
    on, nor the reverse."""

    def __init__(self, header: dict, data: bytes, is_glb: bool, folder: str):
        self.header, self.data, self.is_glb, self.folder = header, data, is_glb, folder
        self._cache: dict = {}  # buffer index -> bytes
        self._files: dict = {}  # absolute path -> bytes
        self._views: dict = {}  # bufferView index -> its decoded bytes (meshopt)
        self._meshopt: bool | None = None  # whether the meshopt package decodes (asked when needed)

    def read_file(self, path: str, root: str, allow_outside: bool) -> bytes:
        """The bytes of the referenced file `path`, read under `read_referenced`'s rules the first
        time it is asked for. Only buffer files are asked for, each checked against the scene's
        folder rule before any is read (`renderer.loading.gltf.load_gltf`), so the bytes may be
        shared whatever `root` and `allow_outside` a later reader passes."""
        key = os.path.abspath(path)
        if key not in self._files:
            self._files[key] = read_referenced(path, root, allow_outside)
        return self._files[key]

    def buffer(self, index) -> bytes:
        buffers = self.header.get("buffers", [])
        if not is_index(index, buffers) or not isinstance(buffers[index], dict):
            raise ValueError(f"buffer {index!r} does not exist")
        if index not in self._cache:
            uri = buffers[index].get("uri")
            if isinstance(uri, str) and uri.startswith("data:"):
                raw = data_uri_bytes(uri)
            elif isinstance(uri, str):  # the scene's folder rule was applied before
                raw = self.read_file(reference_path(self.folder, uri), self.folder, allow_outside=True)
            elif self.is_glb and index == 0:  # the GLB BIN chunk is buffer 0 without a uri
                raw = glb_binary_chunk(self.data)
                if raw is None:
                    raise ValueError("the GLB file has no BIN chunk")
            else:
                raise ValueError(f"buffer {index} has no data")
            self._cache[index] = raw
        return self._cache[index]


    def has_data(self, index) -> bool:
        """Whether buffer `index` holds bytes of its own: a uri, or (GLB) the BIN chunk as buffer
        0. A meshopt fallback buffer without a uri holds none."""
        buffers = self.header.get("buffers", [])
        if not is_index(index, buffers) or not isinstance(buffers[index], dict):
            return False
        if isinstance(buffers[index].get("uri"), str):
            return True
        return self.is_glb and index == 0 and glb_binary_chunk(self.data) is not None

    def _decoder(self) -> bool:
        if self._meshopt is None:  # imported only for a file that has compressed views
            self._meshopt = decoder_available()
        return self._meshopt

    def decodes(self, index) -> bool:
        """Whether `view` decodes bufferView `index`: compressed with a meshopt extension, with the
        `meshopt` package installed. False for views read as stored (uncompressed ones, and the
        fallback data of compressed ones without the package)."""
        views = self.header.get("bufferViews", [])
        return is_index(index, views) and compression(views[index]) is not None and self._decoder()

    def view(self, index) -> memoryview:
        """The byteLength bytes of bufferView `index`: a slice of its buffer, or its decoded data
        when it is compressed with EXT_meshopt_compression or KHR_meshopt_compression and the
        `meshopt` package is installed (decoded once; `renderer.loading.gltf_meshopt`). Raises
        ValueError, in a few words, for a view that cannot be read."""
        views = self.header.get("bufferViews", [])
        if not is_index(index, views) or not isinstance(views[index], dict):
            raise ValueError(f"bufferView {index!r} does not exist")
        view = views[index]
        found = compression(view)
        if found is not None and self._decoder():
            if index not in self._views:
                self._views[index] = decode_view(index, view, found[0], found[1], self.buffer)
            return memoryview(self._views[index])
        if found is not None and not self.has_data(view.get("buffer")):
            raise ValueError(missing_decoder(found[0]))
        start, length = view.get("byteOffset", 0), view.get("byteLength")
        if not all(isinstance(x, int) and not isinstance(x, bool) and x >= 0 for x in (start, length)):
            raise ValueError(f"bufferView {index} has an invalid byteOffset or byteLength")
        raw = self.buffer(view.get("buffer"))
        if start + length > len(raw):
            raise ValueError(f"bufferView {index} runs past the end of its buffer")
        return memoryview(raw)[start:start + length]

    def _elements(self, view_index, offset, count: int, width: int, dtype: str, strided: bool,
                  what: str) -> np.ndarray:
        """`count` elements of `width` components of `dtype` from byte `offset` of bufferView
        `view_index`, `strided` by its byteStride or else tightly packed (a sparse accessor's
        indices and values), copied: a (count, width) array of `dtype`."""
        views = self.header.get("bufferViews", [])
        if not is_index(view_index, views) or not isinstance(views[view_index], dict):
            raise ValueError(f"{what} has no bufferView {view_index!r} (the file has {len(views)})")
        if isinstance(offset, bool) or not isinstance(offset, int) or offset < 0:
            raise ValueError(f"{what} has an invalid byteOffset {offset!r}")
        item = np.dtype(dtype).itemsize
        element = item * width
        stride = views[view_index].get("byteStride", element) if strided else element
        if isinstance(stride, bool) or not isinstance(stride, int) or stride < element:
            raise ValueError(f"bufferView {view_index} has byteStride {stride!r} "
                             f"(an element is {element} bytes)")
        data = self.view(view_index)
        if count and offset + stride * (count - 1) + element > len(data):
            raise ValueError(f"{what} runs past the end of bufferView {view_index}")
        if count == 0:
            return np.zeros((0, width), dtype=dtype)
        # a strided view over the bytes (numpy copes with unaligned data), copied
        return np.ndarray((count, width), dtype=dtype, buffer=data, offset=offset,
                          strides=(stride, item)).copy()

    def _apply_sparse(self, index: int, sparse, values: np.ndarray) -> None:
        """Write accessor `index`'s sparse substitutions (its ``sparse`` object) into `values`,
        (count, width) of the accessor's component type."""
        where = f"accessor {index}: sparse"
        if not isinstance(sparse, dict):
            raise ValueError(f"{where} is not an object")
        n = sparse.get("count")
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= len(values):
            raise ValueError(f"{where} count {n!r} is not 1 to the accessor's count {len(values)}")
        indices, substitutes = sparse.get("indices"), sparse.get("values")
        if not isinstance(indices, dict) or not isinstance(substitutes, dict):
            raise ValueError(f"{where} needs 'indices' and 'values' objects")
        kind = indices.get("componentType")
        if isinstance(kind, bool) or kind not in (5121, 5123, 5125):
            raise ValueError(f"{where} indices have componentType {kind!r} (allowed: 5121, 5123, 5125)")
        at = self._elements(indices.get("bufferView"), indices.get("byteOffset", 0), n, 1,
                            GLTF_COMPONENTS[kind][0], False, f"{where} indices")[:, 0].astype(np.int64)
        if at.max() >= len(values):
            raise ValueError(f"{where} index {int(at.max())} is past the accessor's {len(values)} elements")
        if n > 1 and np.any(np.diff(at) <= 0):
            raise ValueError(f"{where} indices do not strictly increase")
        values[at] = self._elements(substitutes.get("bufferView"), substitutes.get("byteOffset", 0), n,
                                    values.shape[1], values.dtype.str, False, f"{where} values")

    def accessor(self, index, width: int, normalize: bool | None,
                 kinds=tuple(GLTF_COMPONENTS)) -> np.ndarray:
        """Accessor `index` as a (count, width) float64 array: its bufferView's elements (read
        through `view`, so compressed views are decoded), or zeros for a sparse accessor without
        one, with the sparse substitutions written over them (glTF 2.0, 3.6.2.3), all checked
        against their bufferViews and buffers.

        Integer components: with `normalize` True they must be ``normalized`` and are mapped to
        [-1, 1] / [0, 1]; with False they are taken as they are (as trimesh takes them); with None
        they are mapped when the accessor is normalized and taken as they are otherwise (glTF's
        rule, by which KHR_mesh_quantization's positions and texture coordinates read). `kinds`
        are the componentTypes allowed. Raises ValueError, in a few words, for what cannot be
        read."""
        accessors = self.header.get("accessors", [])
        if not is_index(index, accessors) or not isinstance(accessors[index], dict):
            raise ValueError(f"accessor {index!r} does not exist")
        acc = accessors[index]
        if GLTF_TYPE_WIDTH.get(acc.get("type")) != width:
            raise ValueError(f"accessor {index} is {acc.get('type')!r}, not a {width}-component type")
        kind = acc.get("componentType")
        if isinstance(kind, bool) or kind not in GLTF_COMPONENTS or kind not in kinds:
            raise ValueError(f"accessor {index} has componentType {kind!r} "
                             f"(allowed: {', '.join(map(str, kinds))})")
        dtype, divisor = GLTF_COMPONENTS[kind]
        if normalize is True and divisor is not None and acc.get("normalized") is not True:
            raise ValueError(f"accessor {index} holds integers that are not normalized")
        count = acc.get("count")
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            raise ValueError(f"accessor {index} has an invalid count {count!r}")
        sparse = acc.get("sparse")
        view_index = acc.get("bufferView")
        if view_index is None and sparse is not None:
            # glTF: the elements start as zeros; nothing in the file bounds their number
            if count * np.dtype(dtype).itemsize * width > MAX_REFERENCED_BYTES:
                raise ValueError(f"accessor {index}: {count} sparse elements without a bufferView, "
                                 f"more than the {MAX_REFERENCED_BYTES / 2 ** 30:g} GiB a buffer may hold")
            values = np.zeros((count, width), dtype=dtype)
        elif view_index is None:
            raise ValueError(f"accessor {index} has no bufferView (data from an extension?)")
        else:
            values = self._elements(view_index, acc.get("byteOffset", 0), count, width, dtype, True,
                                    f"accessor {index}")
        if sparse is not None:
            self._apply_sparse(index, sparse, values)
        values = values.astype(np.float64)
        if divisor is not None and (normalize is True or (normalize is None and acc.get("normalized") is True)):
            values = np.maximum(values / divisor, -1.0)
        return values

    def attribute(self, index, name: str) -> np.ndarray:
        """Vertex attribute `name` (POSITION, NORMAL or TEXCOORD_n) of accessor `index` as trimesh
        is given it and as the loaded vertices are compared with: (count, width) float64 holding
        float32 values, in any component type KHR_mesh_quantization allows (normalized integers
        mapped, others taken as they are: the node transform or a texture transform dequantizes
        them); integer normals are made unit length, as the extension asks of a renderer."""
        width = 2 if name.startswith("TEXCOORD_") else 3
        values = self.accessor(index, width, normalize=None, kinds=(5126, 5120, 5121, 5122, 5123))
        accessors = self.header["accessors"]
        if name == "NORMAL" and accessors[index].get("componentType") != 5126:
            length = np.linalg.norm(values, axis=1, keepdims=True)
            values = np.divide(values, length, out=np.zeros_like(values), where=length > 0)
        return values.astype(np.float32).astype(np.float64)
