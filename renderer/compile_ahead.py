"""Compiling a frame's tile kernel in a second process while this one compiles the rest.

On a cold cache most of a first frame's wait is compiling: the per-triangle kernels (vertex,
clip, setup, bin) and the tile kernel of its variant (raster and shade, the larger half). The
two are independent, and compiling runs on one core, so a child process compiles the tile
kernel into the on-disk cache on another core. Meanwhile the frame first compiles the kernels
the tile kernel calls that can be compiled alone: the texture sampler, which the child's gather
reaches right after its raster (renderer/kernels/gather.py, sampler_callees), and the
light-sum and combine kernels it calls last (renderer/kernels/tiles.py, shading_callees); the
child, reaching them, waits for them if need be and loads them (one process compiles a kernel
at a time: renderer/kernels/jit.py). Then the frame compiles and runs its per-triangle stages,
and loads the tile kernel from the cache. (With the callees compiled after the per-triangle
kernels, the child compiled the sampler itself while this process sat idle for a third of the
cold frame.)

Only when it can pay and cannot go wrong: the JIT is on, the kernel cache has a writable
folder, the process has two cores or more, the kernel is not compiled or cached yet, the frame
has per-triangle kernels of its own to compile meanwhile (a process's first frame on a cold
cache), and no other child is running (there are no more cores to give it). Whatever happens to the child (it fails, is killed,
compiles another signature, outlives WAIT_LIMIT), the frame compiles what it still lacks
itself, as without it. RENDERER_COMPILE_AHEAD=0 turns it off.

Child: python -m renderer.compile_ahead, reading (features, signature, cache folder) pickled
on stdin.
"""
from __future__ import annotations

import os
import pickle
import subprocess
import sys
from pathlib import Path

WAIT_LIMIT = 300.0  # seconds a frame waits for the child before compiling in-process
_child = None  # the latest child, reaped by finish (or by the next start, after an error)


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def has_own_work(vertex_kernel, vertex_args) -> bool:
    """Whether the frame has kernels of its own to compile while a child compiles its tile
    kernel: the per-triangle ones, which every variant shares, so the vertex kernel (called
    with `vertex_args`) stands for them. Without such work, waiting for a child would only add
    its start-up. Once a process has loaded the vertex kernel, always False (cheap per frame)."""
    from .kernels.jit import is_ready

    if getattr(vertex_kernel, "overloads", None):
        return False
    return not is_ready(vertex_kernel, vertex_args)


def start(kernel, features, sig):
    """A child compiling `kernel` (tile_kernel(features)) for `sig` (a tuple of Numba types,
    None: unknown), or None when compiling ahead does not apply (the module docstring says when)."""
    from .kernels.jit import SourceKeyedCache, cache_folder, is_cached

    if os.environ.get("RENDERER_COMPILE_AHEAD", "1") == "0" or _cores() < 2:
        return None
    if not Path(sys.executable).name.lower().startswith("python"):
        return None  # an embedding program: `-m` might not mean what it does to Python
    cache = getattr(kernel, "_cache", None)
    if sig is None or not isinstance(cache, SourceKeyedCache) or sig in kernel.overloads:
        return None
    if is_cached(kernel, sig):
        return None
    try:
        payload = pickle.dumps((features, sig, cache_folder()))
    except Exception:
        return None
    global _child
    if _child is not None:
        if _child.poll() is None:
            return None  # one at a time
        _child = None
    # The child imports this very package, whatever put it on this process's path.
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([root] + [p for p in [env.get("PYTHONPATH")] if p])
    try:
        child = subprocess.Popen([sys.executable, "-m", "renderer.compile_ahead"], env=env,
                                 stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    except Exception:
        return None
    try:
        child.stdin.write(payload)
        child.stdin.close()
    except Exception:  # the child ended before reading its task (a broken pipe): reap it
        child.kill()
        child.wait()
        return None
    _child = child
    return child


def finish(child) -> None:
    """Wait for `child` (from start, or None) to end, at most WAIT_LIMIT seconds."""
    if child is None:
        return
    try:
        child.wait(timeout=WAIT_LIMIT)
    except subprocess.TimeoutExpired:
        child.kill()
        child.wait()


def _main() -> int:
    features, sig, folder = pickle.loads(sys.stdin.buffer.read())
    from .kernels.jit import cache_folder
    from .kernels.variants import tile_kernel

    if cache_folder() != folder:  # not the parent's cache: compiling here would not help it
        return 2
    tile_kernel(features).compile(sig)
    return 0


if __name__ == "__main__":
    sys.exit(_main())
