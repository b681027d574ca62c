"""Writing frames to files: always to a temporary file in the same folder, then renamed, so that
a failed or interrupted write never leaves a half-written output behind."""
from __future__ import annotations

import errno
import io
import os
import tempfile

import numpy as np

from .colorspace import linear_to_srgb

COLOR_EXTENSIONS = (".png", ".jpg", ".jpeg")


def atomic_write(path, write) -> None:
    """Call write(tmp_path) for a temporary file beside `path`, then rename it onto `path`."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"output folder does not exist: {folder}")
    stem, ext = os.path.splitext(os.path.basename(path))
    fd, tmp = tempfile.mkstemp(prefix=f".{stem}.", suffix=ext, dir=folder)
    os.close(fd)
    try:
        write(tmp)
        # mkstemp creates the file 0600; give the output the usual permissions (0666 & ~umask)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.filename in (None, tmp):
            # name the output, not the temporary file (a full disk: "out.png: File too large")
            if exc.errno is not None:
                raise OSError(exc.errno, exc.strerror or os.strerror(exc.errno), path) from None
            raise OSError(f"{path}: cannot write: {' '.join(str(exc).split())}") from None
        raise


ENCODE_ROWS = 64  # rows encoded at a time: the float64 temporaries stay a few MB at any size


def encode_8bit(color: np.ndarray, linear: bool = False) -> np.ndarray:
    """(H, W, 3) float linear -> (H, W, 3) uint8, sRGB-encoded unless `linear`."""
    color = np.asarray(color)
    out = np.empty(color.shape, np.uint8)
    for r in range(0, color.shape[0], ENCODE_ROWS):
        c = np.nan_to_num(np.asarray(color[r:r + ENCODE_ROWS], dtype=np.float64), nan=0.0,
                          posinf=1.0, neginf=0.0)
        c = np.clip(c, 0.0, 1.0) if linear else linear_to_srgb(c)
        out[r:r + ENCODE_ROWS] = np.round(c * 255.0)
    return out


PNG_COMPRESS_LEVEL = 1  # zlib level: half the time of Pillow's default 6, files ~25 % larger


def _save(tmp: str, pixels: np.ndarray, fmt: str) -> None:
    # Pillow itself: imageio's plugin lookup cost a warm command-line render about 40 ms
    from PIL import Image

    options = {"compress_level": PNG_COMPRESS_LEVEL} if fmt == "PNG" else {}
    # Encoded in memory, then written here: Pillow's JPEG encoder writes to the file descriptor
    # itself and does not report a failed write (a full disk left a truncated JPEG, exit 0).
    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format=fmt, **options)
    _write_all(tmp, buffer.getbuffer())


def _write_all(path: str, data) -> None:
    """Write `data` to `path`, raising OSError when the file does not end up holding all of it."""
    with open(path, "wb") as fh:
        fh.write(data)
    if os.path.getsize(path) != len(data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), path)


def write_bytes(path, data) -> None:
    """Write `data` (bytes) to `path` atomically: whole, or not at all (atomic_write)."""
    atomic_write(path, lambda tmp: _write_all(tmp, data))


def write_color_image(path, color: np.ndarray, linear: bool = False) -> None:
    """Write (H, W, 3) float32 linear colour to a PNG or JPEG, chosen by the extension."""
    ext = os.path.splitext(os.fspath(path))[1].lower()
    if ext not in COLOR_EXTENSIONS:
        raise ValueError(f"unsupported image format {ext or '(none)'!r}: use .png, .jpg or .jpeg")
    pixels = encode_8bit(color, linear)
    atomic_write(path, lambda tmp: _save(tmp, pixels, "PNG" if ext == ".png" else "JPEG"))


def encode_rgba_8bit(rgba: np.ndarray, linear: bool = False) -> np.ndarray:
    """(H, W, 4) float linear straight (not premultiplied) colour and alpha -> (H, W, 4) uint8:
    colour sRGB-encoded unless `linear`, alpha (coverage, linear by definition) as round(255 a)."""
    rgba = np.asarray(rgba)
    out = np.empty(rgba.shape, np.uint8)
    out[..., :3] = encode_8bit(rgba[..., :3], linear)
    a = np.nan_to_num(np.asarray(rgba[..., 3], np.float64), nan=0.0, posinf=1.0, neginf=0.0)
    out[..., 3] = np.round(np.clip(a, 0.0, 1.0) * 255.0)
    return out


def write_rgba_image(path, rgba: np.ndarray, linear: bool = False) -> None:
    """Write (H, W, 4) float linear straight colour and alpha (`Frame.rgba()`) to a PNG with an
    alpha channel; ValueError for another format (JPEG has no alpha)."""
    ext = os.path.splitext(os.fspath(path))[1].lower()
    if ext != ".png":
        raise ValueError(f"{ext or '(no extension)'} cannot hold alpha: write RGBA images as .png")
    pixels = encode_rgba_8bit(rgba, linear)
    atomic_write(path, lambda tmp: _save(tmp, pixels, "PNG"))


def write_depth_png(path, depth: np.ndarray) -> float:
    """Write (H, W) float depth as a 16-bit grey PNG, the drawn range [0, max] scaled to [0, 65535]
    (background stays 0). Returns the depth that 65535 stands for."""
    d = np.asarray(depth, dtype=np.float64)
    far = float(d.max()) if d.size and d.max() > 0 else 1.0
    pixels = np.round(np.clip(d / far, 0.0, 1.0) * 65535.0).astype(np.uint16)
    atomic_write(path, lambda tmp: _save(tmp, pixels, "PNG"))
    return far


def write_normal_png(path, normal: np.ndarray) -> None:
    """Write (H, W, 3) unit normals as an 8-bit PNG mapping [-1, 1] to [0, 255]; background black."""
    n = np.asarray(normal, dtype=np.float64)
    drawn = np.any(n != 0, axis=2, keepdims=True)
    pixels = np.where(drawn, np.round((np.clip(n, -1, 1) * 0.5 + 0.5) * 255.0), 0).astype(np.uint8)
    atomic_write(path, lambda tmp: _save(tmp, pixels, "PNG"))


def write_uint16_png(path, values: np.ndarray, what: str) -> None:
    """Write (H, W) integers in [0, 65535] as a 16-bit grey PNG, exactly (e.g. instance ids);
    ValueError naming `what` for values outside that range."""
    v = np.asarray(values)
    if v.size and (v.min() < 0 or v.max() > 65535):
        raise ValueError(f"{what} values {int(v.min())}..{int(v.max())} do not fit a 16-bit PNG")
    pixels = v.astype(np.uint16)
    atomic_write(path, lambda tmp: _save(tmp, pixels, "PNG"))


def remove_written(paths) -> None:
    """Delete the files an interrupted write left complete so far (a frame's AOV files, a
    turntable's frames), ignoring those already gone: outputs come whole or not at all."""
    for p in paths:
        try:
            os.unlink(p)
        except OSError:
            pass


def write_npy(path, array: np.ndarray) -> None:
    """Write an array as .npy."""
    def write(tmp):
        with open(tmp, "wb") as fh:
            np.save(fh, array)

    atomic_write(path, write)
