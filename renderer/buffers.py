"""Reusable per-thread buffers for the render driver.

Fresh multi-megabyte arrays cost a page fault per page on first touch, which at 1080p costs more
than rasterising the frame. Scratch arrays (which never leave `render`) are reused as they are;
output arrays are reused only when nothing outside this module still refers to them, i.e. the
caller has dropped the Frame that held them.
"""
from __future__ import annotations

import sys
import threading

import numpy as np

_local = threading.local()


def _pool(kind: str) -> dict:
    pool = getattr(_local, kind, None)
    if pool is None:
        pool = {}
        setattr(_local, kind, pool)
    return pool


def scratch(name: str, shape, dtype) -> np.ndarray:
    """An uninitialised array of `shape` and `dtype`, backed by a buffer reused across renders
    on this thread. Valid until the next call with the same name."""
    shape = tuple(int(s) for s in shape)
    dtype = np.dtype(dtype)
    size = int(np.prod(shape)) if shape else 1
    pool = _pool("scratch")
    buf = pool.get(name)
    if buf is None or buf.dtype != dtype or buf.size < size:
        # Grow by a margin so that a scene whose triangle count varies a little does not reallocate.
        buf = np.empty(max(size + size // 8, 1), dtype)
        pool[name] = buf
    return buf[:size].reshape(shape)


def output(name: str, shape, dtype) -> np.ndarray:
    """An uninitialised array that is handed to the caller (in a Frame). The previous one of this
    name is recycled when only the pool still refers to it."""
    shape = tuple(int(s) for s in shape)
    dtype = np.dtype(dtype)
    pool = _pool("output")
    arr = pool.get(name)
    # Two references: the pool's and getrefcount's own argument. Views keep their base alive
    # and so count too.
    if arr is not None and arr.shape == shape and arr.dtype == dtype and sys.getrefcount(arr) <= 2:
        return arr
    arr = np.empty(shape, dtype)
    pool[name] = arr
    return arr
