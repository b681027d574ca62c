"""The worker threads that run the tile kernel side by side.

The tile kernel releases the GIL (renderer/kernels/tiles.py), so plain Python threads run it
on every core. The pool belongs to the renderer: it grows to the most workers a frame has
asked for (at most Numba's thread count) and `shutdown` ends it.
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

_pool: ThreadPoolExecutor | None = None
_pool_size = 0


def run_workers(kernel, n_workers: int, *args) -> None:
    """kernel(worker, counter, *args) for worker = 0 .. n_workers - 1 at once, the first on
    this thread; counter is the (1,) int64 work counter they share. Re-raises the first
    worker's error."""
    global _pool, _pool_size
    counter = np.zeros(1, np.int64)
    if n_workers <= 1:
        kernel(0, counter, *args)
        return
    if _pool is None or _pool_size < n_workers - 1:
        if _pool is not None:
            _pool.shutdown(wait=True)
        _pool = ThreadPoolExecutor(max_workers=n_workers - 1, thread_name_prefix="renderer-tiles")
        _pool_size = n_workers - 1
    futures = [_pool.submit(kernel, worker, counter, *args) for worker in range(1, n_workers)]
    try:
        kernel(0, counter, *args)
    finally:
        for future in futures:
            future.result()


def shutdown() -> None:
    """End the worker threads (a later frame starts new ones)."""
    global _pool, _pool_size
    if _pool is not None:
        _pool.shutdown(wait=True)
    _pool = None
    _pool_size = 0
