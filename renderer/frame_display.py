"""Showing frames: the PNG a notebook displays for a Frame, and a matplotlib grid of its buffers.

`Frame._repr_png_` and `Frame.show` delegate here. Matplotlib is imported inside `show` only, so
that `import renderer` and rendering never need it (the `notebook` extra installs it).
"""
from __future__ import annotations

import io

import numpy as np

from .image_output import PNG_COMPRESS_LEVEL, encode_8bit, encode_rgba_8bit

INSTALL_HINT = "pip install 'renderer[notebook]' (in a clone: pip install -e '.[notebook]')"
PANEL_INCHES = 3.0  # the height of one image in the grid
# A categorical palette: matplotlib's tab20 with its dark shades first and its light ones after,
# so that consecutive ids (neighbouring triangles, usually) get different hues rather than two
# shades of one. Background is black, which tab20 does not contain.
_TAB20_ORDER = list(range(0, 20, 2)) + list(range(1, 20, 2))
ID_BACKGROUND = (0.0, 0.0, 0.0)


def display_pixels(frame) -> np.ndarray:
    """The 8-bit image `Frame.save` writes for `frame`: (H, W, 3) uint8 sRGB-encoded colour, or
    (H, W, 4) uint8 when the frame has an `alpha` that is not None (straight colour from
    `frame.rgba()`, sRGB-encoded, and alpha as round(255 a), which PNG stores linear)."""
    if frame.alpha is None:
        return encode_8bit(frame.color)
    return encode_rgba_8bit(frame.rgba())


def png_bytes(frame) -> bytes:
    """The PNG file (bytes) of `display_pixels(frame)`: RGB, or RGBA when the frame has alpha."""
    from PIL import Image  # imported when a frame is first displayed, not by `import renderer`

    buffer = io.BytesIO()
    Image.fromarray(display_pixels(frame)).save(buffer, format="PNG", compress_level=PNG_COMPRESS_LEVEL)
    return buffer.getvalue()


def normal_pixels(normal: np.ndarray) -> np.ndarray:
    """(H, W, 3) world-space normals -> (H, W, 3) float64 display colours n * 0.5 + 0.5 in
    [0, 1], black where the normal is 0 (background), as `OUT.normal.png` maps them."""
    n = np.asarray(normal, dtype=np.float64)
    drawn = np.any(n != 0, axis=2, keepdims=True)
    return np.where(drawn, np.clip(n, -1.0, 1.0) * 0.5 + 0.5, 0.0)


def id_pixels(ids: np.ndarray, background: int) -> np.ndarray:
    """(H, W) integer ids -> (H, W, 3) float64 colours: id modulo 20 picks a colour of a
    categorical palette (tab20, reordered), pixels equal to `background` are black."""
    from matplotlib import colormaps

    palette = np.asarray(colormaps["tab20"].colors, dtype=np.float64)[_TAB20_ORDER]
    ids = np.asarray(ids, dtype=np.int64)
    out = palette[ids % len(palette)]
    out[ids == background] = ID_BACKGROUND
    return out


def _import_matplotlib():
    try:
        import matplotlib.pyplot as plt
    except ModuleNotFoundError as exc:
        if (exc.name or "").split(".")[0] != "matplotlib":
            raise  # a broken installation: its own message says more than ours would
        raise ImportError(f"Frame.show needs matplotlib: {INSTALL_HINT}") from None
    return plt


def _panels(frame, aovs: bool) -> list[tuple[str, np.ndarray, str]]:
    """(title, image, kind) for each buffer the frame has, colour first; kind is "image",
    "depth" or "ids"."""
    panels = [("colour", display_pixels(frame), "image")]
    if not aovs:
        return panels
    alpha = getattr(frame, "alpha", None)
    if alpha is not None:
        panels.append(("alpha", np.asarray(alpha, dtype=np.float64), "alpha"))
    if frame.depth is not None:
        panels.append(("depth", np.asarray(frame.depth), "depth"))
    if frame.normal is not None:
        panels.append(("normal", normal_pixels(frame.normal), "image"))
    # background ids: -1 for triangles and instances, 0 for labels (renderer/frame.py)
    for title, ids, background in (("triangle_id", frame.triangle_id, -1),
                                   ("instance_id", frame.instance_id, -1),
                                   ("label", frame.label, 0)):
        if ids is not None:
            panels.append((title, id_pixels(ids, background), "ids"))
    return panels


def show(frame, aovs: bool = True):
    """A matplotlib Figure showing `frame`: its colour (as `frame.save` writes it) and, when
    `aovs`, every other buffer it has: alpha (grey), depth (eye depth in a colour map, with a
    colour bar; background, depth 0, masked out), normal (n * 0.5 + 0.5, background black),
    and triangle_id, instance_id and label (categorical colours, background black).

    Returns the `matplotlib.figure.Figure`, one Axes per buffer plus the depth colour bar's.
    A notebook displays it when it is a cell's value; elsewhere save it (`.savefig(path)`).
    It works under any backend, Agg (headless) included. ImportError naming the `notebook`
    extra when matplotlib is not installed.
    """
    plt = _import_matplotlib()
    panels = _panels(frame, aovs)
    ncols = len(panels) if len(panels) <= 4 else 3
    nrows = -(-len(panels) // ncols)
    aspect = frame.width / frame.height
    figure = plt.figure(figsize=(ncols * PANEL_INCHES * min(max(aspect, 0.5), 2.0) + 0.8,
                                 nrows * PANEL_INCHES + 0.4), layout="constrained")
    # Made through pyplot, which selects the backend (and with it a notebook's display of
    # figures), then let go at once: pyplot keeps no reference (no leak when frames are shown in
    # a loop) and the notebook draws it once, as the cell's value, not a second time at the
    # cell's end.
    plt.close(figure)
    for index, (title, image, kind) in enumerate(panels):
        ax = figure.add_subplot(nrows, ncols, index + 1)
        ax.set_title(title)
        ax.set_axis_off()
        if kind == "depth":
            drawn = image > 0
            lo, hi = (float(image[drawn].min()), float(image[drawn].max())) if drawn.any() else (0.0, 1.0)
            im = ax.imshow(np.ma.masked_where(~drawn, image), cmap="viridis", vmin=lo,
                           vmax=hi if hi > lo else lo + 1.0)
            figure.colorbar(im, ax=ax, shrink=0.8, label="eye depth")
        elif kind == "alpha":
            ax.imshow(image, cmap="gray", vmin=0.0, vmax=1.0)
        else:
            # ids are labels, not quantities: resampling must never blend two of them
            ax.imshow(image, interpolation="nearest" if kind == "ids" else None)
    return figure
