"""Buffer views compressed with EXT_meshopt_compression or KHR_meshopt_compression, decoded
through the `meshopt` package (``pip install meshopt``, the renderer's ``meshopt`` extra), a
binding of meshoptimizer's own decoder.

A compressed bufferView keeps the layout its accessors read (its buffer, byteOffset, byteLength,
byteStride) and says in its extension object where the compressed bytes are (``buffer``,
``byteOffset``, ``byteLength``) and how they decode: ``count`` elements of ``byteStride`` bytes,
``mode`` ATTRIBUTES (vertex data, with a ``filter``: NONE, OCTAHEDRAL, QUATERNION, EXPONENTIAL,
and KHR's COLOR), TRIANGLES or INDICES (index data). The view's own buffer holds the same data
uncompressed, or is a placeholder without data (no uri; often marked ``"fallback": true``).

With the package installed, every compressed view is decoded (`decode_view`) and both names may
be in ``extensionsRequired``. Without it, a file whose compressed views all have their
uncompressed data in their own buffers, and which does not require the extension, is read from
that data, as the extension allows a loader that does not decode; any other is refused with one
line that names the extension and the package (`check_meshopt`).
"""
from __future__ import annotations

from .file_access import MAX_REFERENCED_BYTES

#: The two names of the one bitstream: the vendor extension and Khronos' ratified form of it
#: (which adds the COLOR filter and version 1 of the attribute codec, both read by the decoder).
MESHOPT_EXTENSIONS = ("EXT_meshopt_compression", "KHR_meshopt_compression")
INSTALL = "pip install meshopt"

_MODES = ("ATTRIBUTES", "TRIANGLES", "INDICES")
_FILTERS = {"EXT_meshopt_compression": ("NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL"),
            "KHR_meshopt_compression": ("NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL", "COLOR")}


def decoder_available() -> bool:
    """Whether the `meshopt` package (with its glTF decoder) can be imported."""
    try:
        import meshopt
    except ImportError:
        return False
    return callable(getattr(meshopt, "decode_gltf_buffer", None))


def compression(view) -> tuple[str, dict] | None:
    """(extension name, extension object) of a bufferView compressed with either extension, or
    None. Raises ValueError for an extension value that is not an object."""
    extensions = view.get("extensions") if isinstance(view, dict) else None
    if not isinstance(extensions, dict):
        return None
    for name in MESHOPT_EXTENSIONS:
        if name in extensions:
            if not isinstance(extensions[name], dict):
                raise ValueError(f"malformed glTF: a bufferView's {name} is not an object")
            return name, extensions[name]
    return None


def missing_decoder(name: str) -> str:
    """The one-line reason a file compressed with extension `name` is refused without the package."""
    return f"the file's buffers are compressed with {name}, which needs the meshopt package: {INSTALL}"


def check_meshopt(header: dict, has_data) -> frozenset:
    """The meshopt extensions the file may require: both names when the package is installed.
    Without it, raises ValueError (`missing_decoder`) for a file that requires one, or that has a
    compressed view whose own buffer holds no data (`has_data(buffer index)` is False); returns
    the empty set otherwise. Raises ValueError for compressed views of the wrong shape."""
    required = header.get("extensionsRequired") or []
    views = header.get("bufferViews")
    compressed = []
    for view in views if isinstance(views, list) else []:
        found = compression(view)
        if found is not None:
            compressed.append((found[0], view))
    if decoder_available():
        return frozenset(MESHOPT_EXTENSIONS)
    for name in MESHOPT_EXTENSIONS:
        if name in required:
            raise ValueError(missing_decoder(name))
    for name, view in compressed:
        buffer = view.get("buffer")
        if isinstance(buffer, bool) or not isinstance(buffer, int) or not has_data(buffer):
            raise ValueError(missing_decoder(name))
    return frozenset()


def _count(value, what: str, index: int, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ValueError(f"bufferView {index}: {name} {what} must be an integer >= 0, got {value!r}")
    return value


def decode_view(index: int, view: dict, name: str, ext: dict, read_buffer) -> bytes:
    """The decoded bytes of bufferView `index` (`view`, compressed with extension `name` whose
    object is `ext`): byteStride * count bytes, which the extension requires to be the view's
    byteLength. `read_buffer(i)` gives the bytes of buffer i. Raises ValueError, naming the view,
    for a value the extension does not allow, compressed bytes outside their buffer, data the
    decoder rejects, and a decoded view larger than `MAX_REFERENCED_BYTES`."""
    import meshopt

    where = f"bufferView {index} ({name})"
    mode, filter_ = ext.get("mode"), ext.get("filter", "NONE")
    if mode not in _MODES:
        raise ValueError(f"{where}: mode {mode!r} is not one of {', '.join(_MODES)}")
    if filter_ not in _FILTERS[name]:
        raise ValueError(f"{where}: filter {filter_!r} is not one of {', '.join(_FILTERS[name])}")
    count = _count(ext.get("count"), "count", index, name)
    stride = _count(ext.get("byteStride"), "byteStride", index, name)
    start = _count(ext.get("byteOffset", 0), "byteOffset", index, name)
    length = _count(ext.get("byteLength"), "byteLength", index, name)
    if stride * count != view.get("byteLength"):
        raise ValueError(f"{where}: {count} elements of {stride} bytes, but the view's byteLength "
                         f"is {view.get('byteLength')!r}")
    if stride * count > MAX_REFERENCED_BYTES:
        raise ValueError(f"{where}: decodes to {stride * count / 2 ** 30:.1f} GiB, more than the "
                         f"{MAX_REFERENCED_BYTES / 2 ** 30:g} GiB a buffer may hold")
    if mode == "ATTRIBUTES":
        shapes = {"NONE": (), "OCTAHEDRAL": (4, 8), "QUATERNION": (8,), "EXPONENTIAL": (), "COLOR": (4, 8)}
        if stride % 4 or not 4 <= stride <= 256 or (shapes[filter_] and stride not in shapes[filter_]):
            raise ValueError(f"{where}: byteStride {stride} is not allowed for mode ATTRIBUTES "
                             f"with filter {filter_}")
    else:
        if stride not in (2, 4):
            raise ValueError(f"{where}: byteStride {stride} is not allowed for mode {mode} (2 or 4)")
        if filter_ != "NONE":
            raise ValueError(f"{where}: mode {mode} takes no filter, got {filter_!r}")
        if mode == "TRIANGLES" and count % 3:
            raise ValueError(f"{where}: mode TRIANGLES with {count} indices (not a multiple of 3)")
    source = read_buffer(ext.get("buffer"))
    if start + length > len(source):
        raise ValueError(f"{where}: its compressed bytes {start}..{start + length} run past the end "
                         f"of buffer {ext.get('buffer')} ({len(source)} bytes)")
    if count == 0:
        return b""
    try:
        decoded = meshopt.decode_gltf_buffer(memoryview(source)[start:start + length], count, stride,
                                             mode, None if filter_ == "NONE" else filter_)
    except ValueError as exc:
        raise ValueError(f"{where}: the compressed data cannot be decoded "
                         f"({' '.join(str(exc).split()) or 'malformed'})") from None
    return decoded.tobytes()
