"""The bytes behind a glTF document: buffers (external files, data URIs, the GLB BIN chunk) and the
accessors that view them, read by us where trimesh does not pass the data on (TANGENT, the exact
COLOR_0, embedded images).
"""
from __future__ import annotations

import base64
import os
import struct

import numpy as np

from .file_access import read_referenced, reference_path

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
    """The bytes of a glTF file's buffers, read once each: external files, data URIs, GLB BIN.

    `read_file` is also trimesh's way to the buffer files (`renderer.loading.file_access.
    scene_resolver`), so that a file trimesh reads is not read again for what it does not pass
    on, nor the reverse."""

    def __init__(self, header: dict, data: bytes, is_glb: bool, folder: str):
        self.header, self.data, self.is_glb, self.folder = header, data, is_glb, folder
        self._cache: dict = {}  # buffer index -> bytes
        self._files: dict = {}  # absolute path -> bytes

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

    def accessor(self, index, width: int, normalize: bool, kinds=tuple(GLTF_COMPONENTS)) -> np.ndarray:
        """Accessor `index` as a (count, width) float64 array, checked against its bufferView and
        buffer. With `normalize`, integer components must be ``normalized`` and are mapped to
        [-1, 1] / [0, 1]; without it they are taken as they are (as trimesh takes them).
        `kinds` are the componentTypes allowed. Raises ValueError, in a few words, for what
        cannot be read."""
        accessors = self.header.get("accessors", [])
        if not is_index(index, accessors) or not isinstance(accessors[index], dict):
            raise ValueError(f"accessor {index!r} does not exist")
        acc = accessors[index]
        if "sparse" in acc:
            raise ValueError(f"accessor {index} is sparse (not supported)")
        if GLTF_TYPE_WIDTH.get(acc.get("type")) != width:
            raise ValueError(f"accessor {index} is {acc.get('type')!r}, not a {width}-component type")
        kind = acc.get("componentType")
        if isinstance(kind, bool) or kind not in GLTF_COMPONENTS or kind not in kinds:
            raise ValueError(f"accessor {index} has componentType {kind!r} "
                             f"(allowed: {', '.join(map(str, kinds))})")
        dtype, divisor = GLTF_COMPONENTS[kind]
        if normalize and divisor is not None and acc.get("normalized") is not True:
            raise ValueError(f"accessor {index} holds integers that are not normalized")
        count = acc.get("count")
        views = self.header.get("bufferViews", [])
        view_index = acc.get("bufferView")
        if not is_index(view_index, views) or not isinstance(views[view_index], dict):
            raise ValueError(f"accessor {index} has no bufferView (data from an extension?)")
        view = views[view_index]
        numbers = (count, acc.get("byteOffset", 0), view.get("byteOffset", 0), view.get("byteLength"))
        if not all(isinstance(x, int) and not isinstance(x, bool) and x >= 0 for x in numbers):
            raise ValueError(f"accessor {index} or bufferView {view_index} has an invalid count, "
                             "byteOffset or byteLength")
        item = np.dtype(dtype).itemsize
        element = item * width
        stride = view.get("byteStride", element)  # absent: tightly packed
        if isinstance(stride, bool) or not isinstance(stride, int) or stride < element:
            raise ValueError(f"bufferView {view_index} has byteStride {stride!r} "
                             f"(an element is {element} bytes)")
        raw = self.buffer(view.get("buffer"))
        view_start, view_length = view.get("byteOffset", 0), view["byteLength"]
        if view_start + view_length > len(raw):
            raise ValueError(f"bufferView {view_index} runs past the end of its buffer")
        start = view_start + acc.get("byteOffset", 0)
        if count and start + stride * (count - 1) + element > view_start + view_length:
            raise ValueError(f"accessor {index} runs past the end of bufferView {view_index}")
        if count == 0:
            return np.zeros((0, width))
        # a strided view over the bytes (numpy copes with unaligned data), copied to float64
        values = np.ndarray((count, width), dtype=dtype, buffer=raw, offset=start,
                            strides=(stride, item)).astype(np.float64)
        if divisor is not None and normalize:
            values = np.maximum(values / divisor, -1.0)
        return values
