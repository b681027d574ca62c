"""The tile kernel's per-worker buffers (kernels.layout.WorkerScratch), allocated by the driver.

They were allocated inside the tile kernel once; compiling NumPy's allocation routines for it
took a second or two of a cold start. Here they are NumPy arrays, reused across frames on a
thread (renderer/buffers.py) and cleared where the kernel expects it.
"""
from __future__ import annotations

import numpy as np

from .buffers import scratch
from .kernels.layout import WorkerScratch
from .kernels.shade import N_FIELDS
from .kernels.tiles import SHADE_CHUNK, SPAN_TILES


def worker_scratch(n_workers: int, n_samples: int, tile_size: int, depth_dtype, blend: bool,
                   reuse: bool = True) -> WorkerScratch:
    """The buffers of n_workers workers, one row each: a span's z-buffer (n_samples * plane,
    depth_dtype: float32, or float64 for the reference) cleared to 0 and visibility buffer
    (int32) cleared to -1, where plane = SPAN_TILES * tile_size² is one sample's span; the
    shading scratch of one chunk (F (N_FIELDS, SHADE_CHUNK) float64, xs, mats, tris and
    scratch_i (SHADE_CHUNK,) int64); MSAA's passes (pass_sid (n_samples, SHADE_CHUNK) int32
    cleared to -1, pass_w, pass_dx, pass_dy float64, bg_w (SHADE_CHUNK,), pass_zbuf, found
    (4, n_samples) int64); hierarchical z's hiz_far (n_samples,) float64 and hiz_spanned int64;
    and with `blend` the span's opaque depth (n_samples * plane) and, under MSAA, every
    sample's colour (n_samples * plane, 3) float64 and coverage, and the chunk's sample bits
    (1-element stand-ins otherwise)."""
    plane = SPAN_TILES * tile_size * tile_size
    per_sample = blend and n_samples > 1

    def rows(name, shape, dtype, fill=None):
        shape = (n_workers,) + tuple(shape)
        out = scratch(f"tile {name}", shape, dtype) if reuse else np.empty(shape, dtype)
        if fill is not None:
            out.fill(fill)
        return out

    return WorkerScratch(
        zbuf=rows("zbuf", (n_samples * plane,), depth_dtype, 0),
        sid=rows("sid", (n_samples * plane,), np.int32, -1),
        F=rows("F", (N_FIELDS, SHADE_CHUNK), np.float64),
        xs=rows("xs", (SHADE_CHUNK,), np.int64), mats=rows("mats", (SHADE_CHUNK,), np.int64),
        tris=rows("tris", (SHADE_CHUNK,), np.int64), scratch_i=rows("scratch_i", (SHADE_CHUNK,), np.int64),
        pass_sid=rows("pass_sid", (n_samples, SHADE_CHUNK), np.int32, -1),
        pass_w=rows("pass_w", (n_samples, SHADE_CHUNK), np.float64, 0),
        pass_dx=rows("pass_dx", (n_samples, SHADE_CHUNK), np.float64, 0),
        pass_dy=rows("pass_dy", (n_samples, SHADE_CHUNK), np.float64, 0),
        bg_w=rows("bg_w", (SHADE_CHUNK,), np.float64, 0),
        pass_zbuf=rows("pass_zbuf", (SHADE_CHUNK,), depth_dtype, 0),  # what the gather clears
        found=rows("found", (4, n_samples), np.int64, 0),
        hiz_far=rows("hiz_far", (n_samples,), np.float64, 0),
        hiz_spanned=rows("hiz_spanned", (n_samples,), np.int64, 0),
        opaque_z=rows("opaque_z", (n_samples * plane if blend else 1,), depth_dtype, 0),
        sample_color=rows("sample_color", (n_samples * plane if per_sample else 1, 3), np.float64, 0),
        sample_alpha=rows("sample_alpha", (n_samples * plane if per_sample else 1,), np.float64, 0),
        bits=rows("bits", (SHADE_CHUNK,), np.int64, 0))
