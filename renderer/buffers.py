"""Reusable per-thread buffers for the render driver.

Fresh multi-megabyte arrays cost a page fault per page on first touch, which at 1080p costs more
than rasterising the frame. Scratch arrays (which never leave `render`) are reused as they are;
output arrays are reused only when nothing outside this module still refers to them, i.e. the
caller has dropped the Frame that held them.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import sys
import threading

import numpy as np

_local = threading.local()
OUTPUT_SETS = 3  # output buffers kept per name


TRIM_BYTES = 1 << 20  # a new buffer at least this big first returns the heap's free pages


def _load_malloc_trim():
    """glibc's malloc_trim, or None (another C library, or none found)."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").malloc_trim
    except (OSError, AttributeError):
        return None


_malloc_trim = _load_malloc_trim()


def _release_free_heap(nbytes: int):
    """Before allocating a big buffer, hand the malloc heap's free pages back to the OS.

    Freed memory in the middle of glibc's heap stays resident: after building a scene (trimesh
    frees a few hundred MB of temporaries in pieces) 15-25 MB of it lingers, and a frame's
    buffers then raise the process's peak on top of it. Buffers are allocated on a scene's
    first frame and when it grows, not per frame, so the trim (a few ms) is rare."""
    if _malloc_trim is not None and nbytes >= TRIM_BYTES:
        _malloc_trim(0)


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
        # The first buffer fits exactly (a still scene pays nothing extra); a buffer that has to
        # grow gets a margin, so a scene whose triangle count varies does not reallocate often.
        margin = size // 8 if buf is not None and buf.dtype == dtype else 0
        pool.pop(name, None)  # the old buffer goes first, so its pages can be returned too
        del buf
        _release_free_heap((size + margin) * dtype.itemsize)
        buf = np.empty(max(size + margin, 1), dtype)
        pool[name] = buf
    return buf[:size].reshape(shape)


def output(name: str, shape, dtype) -> np.ndarray:
    """An uninitialised array that is handed to the caller (in a Frame). Arrays of this name from
    earlier renders are recycled when only the pool still refers to them; the pool keeps a few,
    so that a caller holding the previous frame while rendering the next still gets reuse."""
    shape = tuple(int(s) for s in shape)
    dtype = np.dtype(dtype)
    pool = _pool("output")
    kept = pool.setdefault(name, [])
    for i in range(len(kept)):
        # References: the pool's list and getrefcount's own argument. Views keep their base
        # alive and so count too.
        if kept[i].shape == shape and kept[i].dtype == dtype and sys.getrefcount(kept[i]) <= 2:
            return kept[i]
    _release_free_heap(int(np.prod(shape)) * dtype.itemsize)
    arr = np.empty(shape, dtype)
    kept.append(arr)
    del kept[:-OUTPUT_SETS]
    return arr
