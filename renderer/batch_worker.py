"""The Dask worker plugin of `renderer batch`: it warms the kernels a batch needs on every
worker before the worker takes tasks, so that no task waits for the compiler (and a cold cache
is filled once, not by every worker at the same time).

For each distinct set of render options and AOVs in the manifest it renders one tiny frame of
the first scene that uses them: the frame goes through `render`, so it compiles (or loads from
the disk cache) exactly the kernel variant the tasks will look up, and it leaves that scene in
the worker's scene cache (renderer/batch_task.py). A scene that cannot be loaded is warmed with
the warm-up module's tiny quads (renderer/warmup.py), textured and untextured, instead. Workers
on one machine share the kernel cache, so they warm one after another, under a file lock in
the cache folder: the first compiles, the others load what it wrote.
"""
from __future__ import annotations

import asyncio
import os
import tempfile
import time

from distributed import WorkerPlugin

WARM_SIZE = 16  # pixels on a side: the variant does not depend on the size
MAX_WARM_SCENES = 8  # option sets warmed with their own scene; the rest compile on first use


def warm_jobs(jobs) -> list:
    """The first job (renderer.batch_manifest.Job) of each distinct set of render options and
    AOVs, in manifest order, at most MAX_WARM_SCENES of them."""
    seen, out = set(), []
    for job in jobs:
        key = (tuple(sorted(job.options.items(), key=str)), job.aovs)
        if key not in seen:
            seen.add(key)
            out.append(job)
    return out[:MAX_WARM_SCENES]


class WarmupPlugin(WorkerPlugin):
    """Warms the kernels of `jobs` (from `warm_jobs`) when a worker starts or joins."""

    name = "renderer-batch-warmup"

    def __init__(self, jobs):
        self.jobs = list(jobs)

    async def setup(self, worker):
        # In a thread: compiling takes seconds, and the worker's event loop must keep
        # answering the scheduler's heartbeats meanwhile.
        await asyncio.get_running_loop().run_in_executor(None, warm, self.jobs)


def warm(jobs) -> float:
    """Render one tiny frame per job of `jobs` (see the module docstring); returns the seconds
    spent. Never raises: warming is an optimisation, a task compiles what it misses."""
    start = time.perf_counter()
    try:
        from . import kernel_calls

        kernel_calls.QUIET = True  # no compile messages from inside workers
        with _machine_lock():
            for job in jobs:
                _warm_job(job)
    except Exception:
        pass
    return time.perf_counter() - start


def _warm_job(job) -> None:
    from .batch_cameras import cameras_for
    from .batch_task import RENDER_AOVS, _lit, _load, _options
    from .render import render

    aovs = tuple(RENDER_AOVS[a] for a in job.aovs)
    side = (WARM_SIZE, max(1, round(WARM_SIZE * job.height / job.width)))
    try:
        loaded = _load(job)
        camera = cameras_for(job.views, loaded.bounds, job.width, job.height)[0]
        # a camera from intrinsics renders at its own aspect ratio only: at the line's size
        size = side if camera.intrinsics is None else (job.width, job.height)
        render(_lit(loaded, job, camera), camera, *size, aovs=aovs, **_options(job))
        return
    except Exception:
        pass
    from .warmup import _scene

    for textured in (True, False):
        try:
            scene, camera = _scene(texture=textured)
            render(scene, camera, WARM_SIZE, WARM_SIZE, aovs=aovs, **_options(job))
        except Exception:
            pass


class _machine_lock:
    """An exclusive lock on a file in the kernel cache's folder (or the temporary folder), held
    by one worker of this machine at a time; a no-op where file locks do not exist."""

    def __enter__(self):
        self.fh = None
        try:
            import fcntl

            from .kernels.jit import cache_folder

            folder = cache_folder() or tempfile.gettempdir()
            os.makedirs(folder, exist_ok=True)
            self.fh = open(os.path.join(folder, "renderer-batch-warmup.lock"), "a")
            fcntl.flock(self.fh, fcntl.LOCK_EX)
        except Exception:
            if self.fh is not None:
                self.fh.close()
            self.fh = None
        return self

    def __exit__(self, *exc):
        if self.fh is not None:
            self.fh.close()  # closing releases the lock
        return False
