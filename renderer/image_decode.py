"""Image decoding for textures and environment maps: files (PNG, JPEG and the rest of imageio's
formats, 16-bit PNG, Radiance .hdr, OpenEXR) and arrays, to linear float32.

A leaf module: it imports no other module of the package except renderer.colorspace, so that
renderer.texture and renderer.environment both build on it. Sizes are read from a file's
header and checked (check_size) before anything is decoded.

- Radiance .hdr (RGBE) is decoded here in numpy: flat or run-length-encoded scanlines, the
  standard orientation '-Y H +X W' (top row first), value = mantissa * 2^(exponent - 136)
  with no half-code offset, exactly as OpenCV's reader decoded them before.
- OpenEXR is read with the OpenEXR package (the format's own bindings), imported only when
  such a file is read. Channels are mapped as OpenCV mapped them: R, G, B (a missing one is
  0) and A; else luminance Y (or depth Z), with chroma RY, BY turned into RGB; else the
  numbered channels "2", "1", "0", "3" ... "N-1" of a multispectral image (N > 4).
  Subsampled channels are repeated up to full size. Half floats widen exactly; UINT channels
  become float32.
"""
from __future__ import annotations

import array
import contextlib
import io
import os
import struct

import numpy as np

from .colorspace import srgb_to_linear

MAX_SIDE = 16384
MAX_DECODED_BYTES = 1 << 30
EXR_PACKAGE = "OpenEXR>=3.4.14"

_RADIANCE_MAGIC = b"#?"
_EXR_MAGIC = b"\x76\x2f\x31\x01"
_HDR_EXTENSIONS = {".hdr": "Radiance HDR", ".pic": "Radiance HDR", ".rgbe": "Radiance HDR",
                   ".exr": "OpenEXR"}
# OpenEXR's default chromaticities (Rec. 709 primaries, D65), as the float32 the header holds.
_REC709 = tuple(float(np.float32(v)) for v in (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290))


def check_size(width: int, height: int, channels: int, what: str):
    """The limits on a decoded image: no empty image, at most MAX_SIDE texels on a side, and at
    most 1 GiB of float32 texels (RGB, plus alpha when `channels` is 2 or 4). Raises ValueError
    starting with `what`."""
    if width == 0 or height == 0:
        raise ValueError(f"{what}: empty image ({width}x{height})")
    if max(width, height) > MAX_SIDE:
        raise ValueError(f"{what}: {width}x{height} exceeds {MAX_SIDE} texels on a side")
    floats = 4 if channels in (2, 4) else 3
    if width * height * floats * 4 > MAX_DECODED_BYTES:
        raise ValueError(f"{what}: {width}x{height} exceeds 1 GiB of decoded float texels")


# --- files ---------------------------------------------------------------------------------

def read_image(path: str, missing: str = "texture file") -> np.ndarray:
    """An image file as decoded, rows top first: (H, W[, C]) uint8 or uint16 for 8- and 16-bit
    images, float32 for Radiance HDR and OpenEXR (and float TIFF etc.). A file that does not
    exist raises FileNotFoundError("{missing} not found: path"); a file that cannot be decoded,
    ValueError("cannot read image path: reason")."""
    import imageio.v3 as iio
    from PIL import Image

    if not os.path.isfile(path):
        raise FileNotFoundError(f"{missing} not found: {path}")
    if os.path.getsize(path) == 0:
        raise ValueError(f"cannot read image {path}: empty file (0 bytes)")
    kind = hdr_kind(path)
    if kind is not None:  # Radiance HDR and OpenEXR: float, linear
        return read_hdr(path, kind)
    try:
        # The header first, so that an absurd size fails before gigabytes are decoded.
        header = _png_header(path)
        if header is not None:
            width, height, depth, colour = header
            check_size(width, height, 4 if colour in (4, 6) else 3, path)
            if depth == 16 and colour in (2, 6):
                return _read_png16(path)
        # Pillow's own decompression-bomb limit (179 Mpixels) would pre-empt the limits above
        # with a message about an attack; those limits are checked here instead.
        bomb_limit = Image.MAX_IMAGE_PIXELS
        Image.MAX_IMAGE_PIXELS = None
        try:
            props = iio.improps(path)
            shape = tuple(props.shape)
            if len(shape) >= 2 and not props.is_batch:
                check_size(shape[1], shape[0], shape[2] if len(shape) > 2 else 1, path)
            return iio.imread(path)
        finally:
            Image.MAX_IMAGE_PIXELS = bomb_limit
    except ValueError as exc:
        if str(exc).startswith(path) or str(exc).startswith(f"cannot read image {path}"):
            raise
        raise ValueError(f"cannot read image {path}: {_reason(exc)}") from None
    except Exception as exc:  # imageio and Pillow raise many types for corrupt data
        raise ValueError(f"cannot read image {path}: {_reason(exc)}") from None


def _png_header(path: str):
    """(width, height, bit depth, colour type) from a PNG's IHDR, or None if not a PNG."""
    with open(path, "rb") as f:
        head = f.read(33)
    if len(head) < 33 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    width, height = struct.unpack(">II", head[16:24])
    return width, height, head[24], head[25]


def _read_png16(path: str) -> np.ndarray:
    """A 16-bit colour PNG as (H, W, C) uint16: Pillow, imageio's PNG reader, keeps only the
    high byte of 16-bit RGB, so these go through pypng."""
    import png

    width, height, rows, info = png.Reader(filename=path).asDirect()
    planes = info["planes"]
    data = np.vstack([np.asarray(row, np.uint16) for row in rows])
    return data.reshape(height, width, planes)


def _reason(exc: Exception) -> str:
    """One line for a decoder's error (imageio's 'no backend' text is several lines of advice)."""
    if isinstance(exc, OSError) and exc.strerror and not isinstance(exc, FileNotFoundError):
        return exc.strerror[:1].lower() + exc.strerror[1:]  # "permission denied", not "[Errno 13] ..."
    text = str(exc)
    if "Could not find a backend" in text:
        return "not a readable image (unknown or unsupported format)"
    return text.strip().splitlines()[0] if text.strip() else type(exc).__name__


# --- arrays --------------------------------------------------------------------------------

def to_linear(img: np.ndarray, colorspace: str, what: str):
    """(H, W[, C]) integer or float image -> ((H, W, 3) float32 linear, (H, W) float32 alpha or
    None), rows as given. C = 1 or 2 is grey (plus alpha), 3 or 4 RGB (plus alpha), more: the
    first three are RGB. 8- and 16-bit values are sRGB-decoded when `colorspace` is "srgb";
    float values are linear already (non-finite ones become 0). Alpha is linear coverage, never
    sRGB-decoded."""
    arr = np.asarray(img)
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if arr.ndim != 3 or arr.shape[2] == 0:
        raise ValueError(f"{what}: not a 2-D image (shape {arr.shape})")
    check_size(arr.shape[1], arr.shape[0], arr.shape[2], what)
    channels = arr.shape[2]
    rgb = np.repeat(arr[:, :, :1], 3, axis=2) if channels in (1, 2) else arr[:, :, :3]
    alpha = arr[:, :, channels - 1] if channels in (2, 4) else None
    if np.issubdtype(rgb.dtype, np.integer):
        if rgb.dtype.itemsize > 2:
            raise ValueError(f"{what}: {rgb.dtype} images are not supported (8 or 16 bits, or float)")
        # One table entry per code value: decoding a 1024² image then costs a gather, not a pow.
        top = np.iinfo(rgb.dtype).max
        codes = np.arange(top + 1, dtype=np.float64) / top
        table = (srgb_to_linear(codes) if colorspace == "srgb" else codes).astype(np.float32)
        index = np.clip(rgb, 0, top) if rgb.dtype.kind == "i" else rgb
        linear_alpha = None
        if alpha is not None:
            linear_alpha = (np.clip(alpha, 0, top) / np.float32(top)).astype(np.float32)
        return table[index], linear_alpha
    if not np.issubdtype(rgb.dtype, np.floating):
        raise ValueError(f"{what}: {rgb.dtype} images are not supported (8 or 16 bits, or float)")
    data = rgb.astype(np.float32)
    data = np.where(np.isfinite(data), data, np.float32(0.0))
    if alpha is not None:
        alpha = np.nan_to_num(alpha.astype(np.float32), nan=0.0, posinf=1.0, neginf=0.0)
    return data, alpha


# --- high dynamic range --------------------------------------------------------------------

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


def read_hdr(path: str, kind: str) -> np.ndarray:
    """A Radiance HDR or OpenEXR file (`kind` as hdr_kind gives it) as (H, W, C) float32, RGB(A)
    order, top row first; C is 3 or 4, or 1 or 2 for a grey EXR (Y, Y + A), or N for a
    multispectral EXR. Raises ValueError("cannot read image path: ...") for a corrupt file."""
    if kind == "Radiance HDR":
        return read_radiance(path)
    return read_openexr(path)


def read_radiance(path: str) -> np.ndarray:
    """A Radiance RGBE picture as (H, W, 3) float32 RGB, top row first."""
    with open(path, "rb") as f:
        head = f.read(1 << 16)
        width, height, start = _radiance_header(head, path)  # checks the size first
        data = head + f.read()
    rgbe = _rgbe_pixels(data, start, width, height, path)
    # 2^(e - 136) is a power of two and the mantissa has 8 bits, so the product is exact in
    # float32 (down to e = 1), as in every RGBE reader that skips the half-code offset.
    scales = np.ldexp(np.float32(1.0), np.arange(256) - 136).astype(np.float32)
    scales[0] = 0.0
    return rgbe[:, :, :3] * scales[rgbe[:, :, 3]][:, :, None]


def _radiance_header(head: bytes, path: str) -> tuple[int, int, int]:
    """(width, height, offset of the pixels) from a Radiance header: '#?PROGRAM', variable
    lines, an empty line, then the resolution line, e.g. '-Y 512 +X 1024' (height, then
    width). Raises ValueError for a corrupt header, another pixel format or orientation, or a
    size over check_size's limits."""
    if not head.startswith(_RADIANCE_MAGIC):
        raise ValueError(f"cannot read image {path}: not a Radiance HDR file (no '#?' signature)")
    lines = head.split(b"\n")
    try:
        blank = lines.index(b"", 1)
        resolution = lines[blank + 1].split()
    except (ValueError, IndexError):
        raise ValueError(f"cannot read image {path}: corrupt Radiance HDR header") from None
    if blank + 2 >= len(lines):  # the resolution line has no end in the bytes read
        raise ValueError(f"cannot read image {path}: corrupt Radiance HDR header")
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
    width, height = (second, first) if axes[0] == b"Y" else (first, second)
    check_size(width, height, 3, path)
    if resolution[0] != b"-Y" or resolution[2] != b"+X":
        # OpenCV read none of the seven others either; an error beats a mirrored sky.
        order = b" ".join(resolution).decode("latin-1")
        raise ValueError(f"cannot read image {path}: Radiance orientation {order!r} is not "
                         "supported (only '-Y height +X width', top row first)")
    start = sum(len(line) + 1 for line in lines[:blank + 2])
    return width, height, start


def _rgbe_pixels(data: bytes, start: int, width: int, height: int, path: str) -> np.ndarray:
    """(height, width, 4) uint8 RGBE from the pixel bytes at data[start:]. Each scanline is
    either run-length encoded (a 2, 2, width header, then each of R, G, B, E as runs: a count
    above 128 repeats the next byte count - 128 times, else that many bytes follow as they are)
    or flat; as in Radiance's and OpenCV's readers, the first scanline without that header
    starts flat pixels for the rest of the picture. Widths below 8 or above 32767 are flat."""
    def corrupt(why):
        return ValueError(f"cannot read image {path}: corrupt Radiance HDR pixels ({why})")

    line = 4 * width
    runs = array.array("q")  # stream position of every run's count byte
    first_run = [0]          # index in runs of each encoded scanline's first run, then the end
    heads = []               # stream position of each encoded scanline's 4-byte header
    pos = start
    note = runs.append
    try:
        # Only this walk along the count bytes is serial: the bytes are copied by numpy below.
        while 8 <= width <= 0x7FFF and len(heads) < height:
            if data[pos] != 2 or data[pos + 1] != 2 or data[pos + 2] & 0x80:
                break
            if (data[pos + 2] << 8 | data[pos + 3]) != width:
                raise corrupt(f"scanline {len(heads)} is {data[pos + 2] << 8 | data[pos + 3]} "
                              f"wide, not {width}")
            heads.append(pos)
            pos += 4
            filled = 0
            while filled < line:
                note(pos)
                count = data[pos]
                if count > 128:
                    filled += count - 128
                    pos += 2
                else:
                    filled += count
                    pos += 1 + count
            if filled != line:
                raise corrupt(f"a run overflows scanline {len(heads) - 1}")
            first_run.append(len(runs))
    except IndexError:
        raise corrupt(f"truncated at scanline {len(heads)}") from None
    if pos > len(data):
        raise corrupt(f"truncated at scanline {len(heads) - 1}")
    stream = np.frombuffer(data, np.uint8)
    out = np.empty((height, width, 4), np.uint8)
    if runs:
        at = np.frombuffer(runs, np.int64)
        counts = stream[at].astype(np.int64)
        repeat = counts > 128
        counts[repeat] -= 128
        offsets = np.cumsum(counts) - counts
        if not counts.all() or np.any(offsets % width + counts > width):
            raise corrupt("a run of length 0, or one that crosses a channel")
        ends = heads[1:] + [pos]
        step = max(1, (1 << 22) // line)  # scanlines per block, to bound the temporaries
        for y0 in range(0, len(heads), step):
            y1 = min(y0 + step, len(heads))
            lo, hi = heads[y0], ends[y1 - 1]
            times = np.ones(hi - lo, np.uint8)  # payload bytes count once, a repeat's value n times
            block = slice(first_run[y0], first_run[y1])
            times[at[block][repeat[block]] + 1 - lo] = counts[block][repeat[block]]
            times[at[block] - lo] = 0
            for h in heads[y0:y1]:
                times[h - lo:h - lo + 4] = 0
            pixels = np.repeat(stream[lo:hi], times)
            out[y0:y1] = pixels.reshape(y1 - y0, 4, width).transpose(0, 2, 1)
    rows = len(heads)
    if rows < height:
        flat = stream[pos:pos + line * (height - rows)]
        if flat.size < line * (height - rows):
            raise corrupt(f"truncated at scanline {rows + flat.size // line}")
        out[rows:] = flat.reshape(height - rows, width, 4)
    return out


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


def _import_openexr():
    try:
        import OpenEXR
    except ImportError as exc:
        raise ImportError(f"reading OpenEXR images needs the OpenEXR package: pip install "
                          f"'{EXR_PACKAGE}' ({exc})") from None
    return OpenEXR


def read_openexr(path: str) -> np.ndarray:
    """An OpenEXR file's first part as (H, W, C) float32, top row first: RGB or RGBA; Y or Y + A
    as C = 1 or 2; luminance-chroma (Y, RY, BY) as RGB(A); N numbered channels as C = N."""
    width, height = _exr_size(path)
    check_size(width, height, 3, path)
    OpenEXR = _import_openexr()
    said = io.StringIO()
    try:
        with contextlib.redirect_stdout(said):  # the bindings print a warning, then raise
            exr = OpenEXR.File(path, separate_channels=True)
    except Exception as exc:
        why = " ".join((said.getvalue() or str(exc)).split())
        why = why.removeprefix("Warning: ")
        raise ValueError(f"cannot read image {path}: corrupt or unsupported OpenEXR data "
                         f"({why})") from None
    with exr:
        if not exr.parts:  # a truncated file can open with none (the library says why on stderr)
            raise ValueError(f"cannot read image {path}: corrupt or truncated OpenEXR data")
        part = exr.parts[0]
        header = part.header
        channels = part.channels
        try:
            return _exr_pixels(channels, header, height, width, path)
        except ValueError:
            raise
        except Exception as exc:  # deep data and other layouts the bindings hand back oddly
            raise ValueError(f"cannot read image {path}: unsupported OpenEXR data "
                             f"({type(exc).__name__}: {exc})") from None


def _exr_pixels(channels: dict, header: dict, height: int, width: int, path: str) -> np.ndarray:
    """The OpenCV mapping of an EXR's channels (module docstring) -> (H, W, C) float32."""
    def plane(name):
        ch = channels.get(name)
        if ch is None:
            return None
        px = np.asarray(ch.pixels)
        if px.ndim != 2:
            raise ValueError(f"cannot read image {path}: OpenEXR channel {name!r} is not a "
                             "flat image (deep data is not supported)")
        px = np.repeat(np.repeat(px, ch.ySampling, axis=0), ch.xSampling, axis=1)
        if px.shape != (height, width):
            raise ValueError(f"cannot read image {path}: OpenEXR channel {name!r} is "
                             f"{px.shape[1]}x{px.shape[0]}, not {width}x{height}")
        return px.astype(np.float32)

    zero = np.zeros((height, width), np.float32)
    alpha = plane("A")
    extra = [] if alpha is None else [alpha]
    if any(c in channels for c in "RGB"):
        rgb = [plane(c) for c in "RGB"]
        return np.stack([zero if p is None else p for p in rgb] + extra, axis=2)
    if "0" in channels:
        n = len(channels)
        if n <= 4 or any(str(i) not in channels for i in range(n)):
            raise ValueError(f"cannot read image {path}: OpenEXR channels {sorted(channels)} "
                             "are neither RGB, luminance nor 0 ... N-1 with N > 4")
        # Bands 2, 1, 0 lead, as they did when OpenCV's BGR order was swapped for every image.
        return np.stack([plane(str(i)) for i in [2, 1, 0] + list(range(3, n))], axis=2)
    luma = plane("Y") if "Y" in channels else plane("Z")
    if luma is None:
        raise ValueError(f"cannot read image {path}: OpenEXR file has no R, G, B, Y or Z "
                         f"channel (channels: {', '.join(sorted(channels)) or 'none'})")
    if "RY" not in channels and "BY" not in channels:
        return luma if alpha is None else np.stack([luma, alpha], axis=2)
    # Chroma to RGB in float64 as OpenCV did: R = (RY + 1) Y, B = (BY + 1) Y, and G from Y with
    # the primaries' y chromaticities as the weights.
    ry, by = plane("RY"), plane("BY")
    y = luma.astype(np.float64)
    r = ((zero if ry is None else ry).astype(np.float64) + 1.0) * y
    b = ((zero if by is None else by).astype(np.float64) + 1.0) * y
    chroma = header.get("chromaticities") or _REC709
    g = (y - b * chroma[5] - r * chroma[1]) / chroma[3]
    return np.stack([r.astype(np.float32), g.astype(np.float32), b.astype(np.float32)] + extra,
                    axis=2)
