"""Writing a turntable's frames: an animated GIF (imageio's Pillow plugin), an MP4 (imageio's
FFMPEG plugin, through the optional imageio-ffmpeg: `pip install 'renderer[video]'`) or a folder
of numbered PNGs (0000.png, 0001.png, ...).

Every file is written under a temporary name beside it and renamed when complete
(renderer/image_output.py), so a failure or Ctrl-C never leaves a half-written GIF, MP4 or PNG;
a folder's frames written before a failure are removed again, so an output is all there or not
there at all.

Alpha: GIF has 1-bit transparency, so a pixel is transparent where its coverage alpha is below
0.5 and opaque, in its straight (un-premultiplied) colour, elsewhere. PNG frames keep the whole
alpha. MP4 (H.264) has no alpha channel.
"""
from __future__ import annotations

import os
import re
import warnings

import numpy as np

from .image_output import atomic_write, encode_8bit, remove_written, write_bytes, write_color_image

__all__ = ["save_turntable", "output_kind", "check_output", "require_video", "MissingExtra",
           "GIF", "MP4", "FOLDER", "MAX_GIF_FPS", "ALPHA_THRESHOLD"]

GIF, MP4, FOLDER = "gif", "mp4", "folder"
# GIF delays are whole hundredths of a second, and browsers play a delay under 2/100 s as
# 1/10 s: above 50 frames a second a GIF would play slower, not faster.
MAX_GIF_FPS = 50.0
ALPHA_THRESHOLD = 0.5  # GIF: coverage at or above this is opaque, below it transparent
PALETTE_SAMPLES = 1 << 20  # pixels the GIF's shared palette is chosen from, at most
VIDEO_INSTALL = "pip install 'renderer[video]'"


class MissingExtra(ImportError):
    """An optional dependency needed for this output is not installed (the message says what
    to install)."""


def output_kind(path) -> str:
    """What `path` asks for: FOLDER when it ends in a path separator or names an existing
    folder, else GIF or MP4 by its extension (any case); ValueError for anything else."""
    path = os.fspath(path)
    if path.endswith(("/", os.sep)) or os.path.isdir(path):
        return FOLDER
    ext = os.path.splitext(path)[1].lower()
    if ext == ".gif":
        return GIF
    if ext == ".mp4":
        return MP4
    raise ValueError(f"unsupported turntable output format {ext or '(no extension)'!r} for {path}: "
                     "use .gif, .mp4 or a folder of PNGs (a path ending in /)")


def require_video():
    """The imageio_ffmpeg module, or MissingExtra naming the extra to install."""
    try:
        import imageio_ffmpeg
    except ImportError:
        raise MissingExtra(f"writing .mp4 needs imageio-ffmpeg, which is not installed: "
                           f"{VIDEO_INSTALL}") from None
    try:
        imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError as exc:  # installed without a binary for this platform, and none on PATH
        raise MissingExtra(f"writing .mp4 needs an ffmpeg program: {' '.join(str(exc).split())}") from None
    return imageio_ffmpeg


def check_output(path, width: int | None = None, height: int | None = None, fps: float = 30.0,
                 alpha: bool = False) -> str:
    """Check, before anything is rendered, that a turntable of width x height frames (None: not
    known yet) at `fps` frames a second, with `alpha` or not, can be written to `path`.
    Returns its kind (GIF, MP4 or FOLDER); ValueError for a bad path or combination,
    MissingExtra when MP4 support is not installed."""
    kind = output_kind(path)
    fps = float(fps)
    if not (fps > 0 and np.isfinite(fps)):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path.rstrip("/" + os.sep) or path))
    if not os.path.isdir(folder):
        raise ValueError(f"output folder does not exist: {folder}")
    if not os.access(folder, os.W_OK):
        raise ValueError(f"output folder is not writable: {folder}")
    if kind == GIF and fps > MAX_GIF_FPS:
        raise ValueError(f"a GIF plays at most {MAX_GIF_FPS:g} frames a second (its delays are "
                         f"whole hundredths of a second, and browsers slow shorter ones down), "
                         f"got {fps:g}: use a lower fps or .mp4")
    if kind == MP4:
        if alpha:
            raise ValueError("MP4 (H.264) has no alpha channel: write --rgba turntables to .gif "
                             "or to a folder of PNGs")
        if width is not None and height is not None and (width % 2 or height % 2):
            raise ValueError(f"H.264 MP4 needs an even width and height, got {width}x{height}")
        require_video()
    return kind


def _has_alpha(frame) -> bool:
    return getattr(frame, "alpha", None) is not None


def _pixels(frame, alpha: bool, linear: bool):
    """(H, W, 3) uint8 colour, sRGB-encoded unless `linear`, and (H, W) float32 alpha or None."""
    if not alpha:
        return encode_8bit(frame.color, linear), None
    if not _has_alpha(frame):
        raise ValueError("alpha was asked for, but the frames carry none: render them with rgba=True")
    rgba = np.asarray(frame.rgba())
    return encode_8bit(rgba[..., :3], linear), np.asarray(rgba[..., 3], dtype=np.float32)


def _gif_delay_ms(fps: float) -> int:
    # The nearest whole hundredth of a second (Pillow would truncate the milliseconds).
    return int(max(2, round(100.0 / fps))) * 10


def _shared_palette(rgb_frames, masks):
    """One palette for every frame (a P-mode PIL image holding at most 256 colours, 255 when a
    transparent entry is needed), chosen by median cut from an even sample of the pixels that
    will be drawn opaque: per-frame palettes make a slowly turning surface flicker."""
    from PIL import Image

    if masks is None:
        pixels = np.concatenate([f.reshape(-1, 3) for f in rgb_frames])
    else:
        pixels = np.concatenate([f[m] for f, m in zip(rgb_frames, masks)])
    if len(pixels) == 0:
        pixels = np.zeros((1, 3), np.uint8)
    step = max(1, len(pixels) // PALETTE_SAMPLES)
    sample = np.ascontiguousarray(pixels[::step][None])
    colors = 256 if masks is None else 255
    return Image.fromarray(sample).quantize(colors, method=Image.Quantize.MEDIANCUT,
                                            dither=Image.Dither.NONE)


def write_gif(path, frames, fps: float = 30.0, alpha: bool | None = None, linear: bool = False) -> int:
    """Write `frames` (an iterable of Frames, all of one size) to the GIF `path`, looping forever,
    each frame shown for 100 / fps hundredths of a second rounded to a whole one (30 fps plays
    at 1/30 s rounded to 3/100 s). One 256-colour palette serves every frame, without dithering
    (dither patterns would crawl as the scene turns). alpha: None for the frames' own (their
    `alpha` buffer, if rendered), True to require it, False to ignore it; with alpha a pixel is
    transparent where alpha < ALPHA_THRESHOLD (0.5). Returns the number of frames given (Pillow
    stores two identical consecutive frames as one, with their delays added). The frames are
    kept as 8-bit pixels until the file is encoded, since the palette is chosen from all of them."""
    import imageio.v3 as iio

    check_output(path, fps=fps)
    rgb_frames, masks = [], []
    for frame in frames:
        if alpha is None:
            alpha = _has_alpha(frame)
        rgb, a = _pixels(frame, alpha, linear)
        if rgb_frames and rgb.shape != rgb_frames[0].shape:
            raise ValueError(f"frame {len(rgb_frames)} is {rgb.shape[1]}x{rgb.shape[0]}, frame 0 "
                             f"{rgb_frames[0].shape[1]}x{rgb_frames[0].shape[0]}: a GIF has one size")
        rgb_frames.append(rgb)
        masks.append(None if a is None else a >= ALPHA_THRESHOLD)
    if not rgb_frames:
        raise ValueError("no frames to write")
    masks = None if masks[0] is None else masks
    palette_image = _shared_palette(rgb_frames, masks)
    from PIL import Image

    palette = palette_image.getpalette()  # RGB triples, as many as colours were chosen
    transparent = len(palette) // 3
    indices = []
    for k, rgb in enumerate(rgb_frames):
        index = np.asarray(Image.fromarray(rgb).quantize(palette=palette_image, dither=Image.Dither.NONE))
        if masks is not None:
            index = np.where(masks[k], index, transparent).astype(np.uint8)
        indices.append(index)
    options = dict(loop=0, duration=_gif_delay_ms(float(fps)), optimize=False)
    if masks is not None:
        palette = palette + [0, 0, 0]
        # disposal 2 clears each frame to transparent before the next: otherwise the previous
        # frame shows through the new one's transparent pixels
        options.update(transparency=transparent, disposal=2)
    data = iio.imwrite("<bytes>", np.stack(indices), plugin="pillow", extension=".gif", mode="P",
                       is_batch=True, palette=bytes(palette), **options)
    write_bytes(path, data)
    return len(indices)


def write_mp4(path, frames, fps: float = 30.0, linear: bool = False) -> int:
    """Write `frames` (an iterable of Frames of one even width and height) to the H.264 MP4
    `path` at `fps` frames a second (yuv420p, which every player reads, hence the even size),
    streaming them to ffmpeg one at a time. Needs imageio-ffmpeg (MissingExtra otherwise).
    Returns the number of frames written."""
    check_output(path, fps=fps)
    require_video()
    import imageio.v2 as iio2

    def write(tmp):
        writer = None
        count = 0
        try:
            for frame in frames:
                rgb = encode_8bit(frame.color, linear)
                h, w = rgb.shape[:2]
                if writer is None:
                    if w % 2 or h % 2:
                        raise ValueError(f"H.264 MP4 needs an even width and height, got {w}x{h}")
                    # macro_block_size=1: imageio would otherwise resize frames to multiples of 16
                    writer = iio2.get_writer(tmp, format="FFMPEG", mode="I", fps=float(fps),
                                             codec="libx264", pixelformat="yuv420p",
                                             macro_block_size=1, ffmpeg_log_level="error")
                    size = (w, h)
                elif (w, h) != size:
                    raise ValueError(f"frame {count} is {w}x{h}, frame 0 {size[0]}x{size[1]}: "
                                     "a video has one size")
                writer.append_data(rgb)
                count += 1
            if writer is None:
                raise ValueError("no frames to write")
        except BaseException:
            if writer is not None:
                try:  # the file is deleted anyway; the first error is the one to report
                    writer.close()
                except Exception:
                    pass
            raise
        writer.close()
        return count

    written = []
    atomic_write(path, lambda tmp: written.append(write(tmp)))
    return written[0]


_FRAME_NAME = re.compile(r"^(\d{4,})\.png$")


def write_folder(path, frames, alpha: bool | None = None, linear: bool = False) -> int:
    """Write `frames` (an iterable of Frames) as path/0000.png, path/0001.png, ... (8-bit sRGB,
    or linear values clipped to [0, 1] with `linear`), each one atomically; RGBA PNGs with
    straight alpha when the frames carry alpha (alpha=None) or alpha=True. The folder is made
    if missing (its parent must exist). On a failure the frames written so far are removed, and
    the folder if it was made here. Warns when the folder holds numbered frames beyond the
    last one written (from an earlier, longer turntable). Returns the number of frames."""
    path = os.fspath(path)
    made = not os.path.isdir(path)
    if made:
        os.mkdir(path)
    written = []
    try:
        for k, frame in enumerate(frames):
            if alpha is None:
                alpha = _has_alpha(frame)
            out = os.path.join(path, f"{k:04d}.png")
            if alpha:
                from .image_output import write_rgba_image

                if not _has_alpha(frame):
                    raise ValueError("alpha was asked for, but the frames carry none: render "
                                     "them with rgba=True")
                write_rgba_image(out, frame.rgba(), linear=linear)
            else:
                write_color_image(out, frame.color, linear=linear)
            written.append(out)
        if not written:
            raise ValueError("no frames to write")
    except BaseException:
        remove_written(written)
        if made:
            try:
                os.rmdir(path)
            except OSError:
                pass
        raise
    stale = sorted(name for name in os.listdir(path)
                   if (m := _FRAME_NAME.match(name)) and int(m.group(1)) >= len(written))
    if stale:
        warnings.warn(f"{path} also holds {len(stale)} numbered frame(s) from before, beyond this "
                      f"turntable's {len(written)} ({stale[0]} ...)", UserWarning, stacklevel=2)
    return len(written)


def save_turntable(frames, path, fps: float = 30.0, alpha: bool | None = None,
                   linear: bool = False) -> int:
    """Write a turntable's `frames` (an iterable of Frames, e.g. `rd.turntable(...)` or
    `iter_turntable(...)`, consumed once) to `path`: an animated GIF (.gif) that loops forever,
    an H.264 MP4 (.mp4; needs `pip install 'renderer[video]'`), or, for a path ending in / or
    naming an existing folder, numbered PNGs 0000.png, 0001.png, ... in it. fps: frames a
    second (GIF: at most 50, rounded to whole hundredths of a second a frame; a folder has no
    rate). alpha: None uses the frames' coverage alpha when they carry it (rendered with
    rgba=True): transparent GIF pixels where alpha < 0.5, RGBA PNGs; an MP4 then holds the
    colour over the background. True requires alpha (ValueError for .mp4), False ignores it.
    linear: write linear values clipped to [0, 1] instead of sRGB. Returns the number of
    frames. Nothing is left behind when writing fails (see the module's docstring)."""
    kind = check_output(path, fps=fps, alpha=bool(alpha))
    if kind == GIF:
        return write_gif(path, frames, fps, alpha, linear)
    if kind == MP4:
        return write_mp4(path, frames, fps, linear)
    return write_folder(path, frames, alpha, linear)
