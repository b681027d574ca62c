"""High-dynamic-range images: Radiance .hdr and OpenEXR, decoded by OpenCV (imageio's own
plugins for them need binaries that are not on PyPI). The size is read from the header and
checked before anything is decoded; OpenCV's BGR order becomes RGB.

Used by textures (renderer/texture.py) and environment maps (renderer/environment.py).
"""
from __future__ import annotations

import os

import numpy as np

HDR_PACKAGE = "opencv-python-headless>=4.8,<5"

_RADIANCE_MAGIC = b"#?"
_EXR_MAGIC = b"\x76\x2f\x31\x01"
_HDR_EXTENSIONS = {".hdr": "Radiance HDR", ".pic": "Radiance HDR", ".rgbe": "Radiance HDR",
                   ".exr": "OpenEXR"}


def hdr_kind(path: str) -> str | None:
    """'Radiance HDR' or 'OpenEXR' by the file's signature (or, for a file whose signature is
    neither, by its extension, so that a corrupt .hdr is reported as such), else None."""
    with open(path, "rb") as f:
        head = f.read(4)
    if head.startswith(_RADIANCE_MAGIC):
        return "Radiance HDR"
    if head == _EXR_MAGIC:
        return "OpenEXR"
    return _HDR_EXTENSIONS.get(os.path.splitext(path)[1].lower())


def _radiance_size(path: str) -> tuple[int, int]:
    """(width, height) from a Radiance header: '#?PROGRAM', variable lines, an empty line, then
    the resolution line, e.g. '-Y 512 +X 1024' (height, then width)."""
    with open(path, "rb") as f:
        head = f.read(1 << 16)
    if not head.startswith(_RADIANCE_MAGIC):
        raise ValueError(f"cannot read image {path}: not a Radiance HDR file (no '#?' signature)")
    lines = head.split(b"\n")
    try:
        blank = lines.index(b"", 1)
        resolution = lines[blank + 1].split()
    except (ValueError, IndexError):
        raise ValueError(f"cannot read image {path}: corrupt Radiance HDR header") from None
    for line in lines[1:blank]:
        if line.startswith(b"FORMAT=") and line.strip() != b"FORMAT=32-bit_rle_rgbe":
            fmt = line.strip()[7:].decode("latin-1")
            raise ValueError(f"cannot read image {path}: Radiance pixel format {fmt!r} is not "
                             "supported (32-bit_rle_rgbe only)")
    axes = [r[1:2] for r in resolution[0::2]]
    if (len(resolution) != 4 or sorted(axes) != [b"X", b"Y"]
            or any(r[:1] not in (b"-", b"+") for r in resolution[0::2])
            or not all(r.isdigit() for r in resolution[1::2])):
        raise ValueError(f"cannot read image {path}: corrupt Radiance HDR resolution line")
    first, second = int(resolution[1]), int(resolution[3])
    return (second, first) if axes[0] == b"Y" else (first, second)


def _exr_size(path: str) -> tuple[int, int]:
    """(width, height) from an OpenEXR header's dataWindow (box2i: xmin, ymin, xmax, ymax)."""
    with open(path, "rb") as f:
        head = f.read(1 << 20)
    corrupt = ValueError(f"cannot read image {path}: corrupt OpenEXR header")
    if head[:4] != _EXR_MAGIC or len(head) < 8:
        raise corrupt
    pos = 8
    while True:
        end = head.find(b"\0", pos)
        if end < 0:
            raise corrupt
        name = head[pos:end]
        if not name:
            raise corrupt  # end of header without a dataWindow
        type_end = head.find(b"\0", end + 1)
        if type_end < 0 or type_end + 5 > len(head):
            raise corrupt
        kind = head[end + 1:type_end]
        size = int.from_bytes(head[type_end + 1:type_end + 5], "little", signed=True)
        value = head[type_end + 5:type_end + 5 + size]
        if size < 0 or len(value) < size:
            raise corrupt
        if name == b"dataWindow" and kind == b"box2i" and size == 16:
            x0, y0, x1, y1 = np.frombuffer(value, "<i4").tolist()
            if x1 < x0 or y1 < y0:
                raise corrupt
            return x1 - x0 + 1, y1 - y0 + 1
        pos = type_end + 5 + size


def _import_cv2():
    os.environ.setdefault("OPENCV_IO_ENABLE_OPENEXR", "1")
    try:
        import cv2
    except ImportError as exc:
        raise ImportError("reading Radiance .hdr and OpenEXR environment maps needs OpenCV: "
                          f"pip install '{HDR_PACKAGE}' ({exc})") from None
    return cv2


def _cv2_reads_exr(cv2) -> bool:
    for line in cv2.getBuildInformation().splitlines():
        if line.strip().startswith("OpenEXR:"):
            return line.split(":", 1)[1].strip() not in ("NO", "")
    return False


def read_hdr(path: str, kind: str) -> np.ndarray:
    """A Radiance HDR or OpenEXR file as (H, W, C) float32, RGB(A) order, top row first."""
    from .texture import _check_size  # (texture.py imports this module lazily too)

    width, height = _radiance_size(path) if kind == "Radiance HDR" else _exr_size(path)
    _check_size(width, height, 3, path)
    cv2 = _import_cv2()
    log = getattr(getattr(cv2, "utils", None), "logging", None)
    old_level = log.getLogLevel() if log is not None else None
    if log is not None:
        log.setLogLevel(log.LOG_LEVEL_SILENT)  # its failure is reported by the ValueError
    try:
        img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    except cv2.error as exc:
        raise ValueError(f"cannot read image {path}: {str(exc).strip().splitlines()[-1]}") from None
    finally:
        if log is not None:
            log.setLogLevel(old_level)
    if img is None:
        if kind == "OpenEXR" and not _cv2_reads_exr(cv2):
            raise ValueError(f"cannot read image {path}: this OpenCV ({cv2.__version__}) is built "
                             f"without OpenEXR; install '{HDR_PACKAGE}'")
        raise ValueError(f"cannot read image {path}: corrupt or unsupported {kind} data")
    if img.ndim == 3 and img.shape[2] >= 3:  # OpenCV's BGR(A) -> RGB(A)
        order = [2, 1, 0] + list(range(3, img.shape[2]))
        img = img[:, :, order]
    return img
