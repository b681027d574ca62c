"""Compiling a frame's tile kernel in a second process while this one compiles the rest.

On a cold cache most of a first frame's wait is compiling: the per-triangle kernels (vertex,
clip, setup, bin) and the tile kernel of its variant, which calls the raster, the gather (which
calls the texture sampler), the light sums and the combine, each a kernel of its own. Compiling
runs on one core, so a child process takes one share of these into the on-disk cache on
another core while the frame compiles the other share (frame_share and child_share below), and
then its per-triangle kernels; the child compiles the tile kernel last, loading what the frame
compiled (a process reaching a kernel that another is compiling waits for it and loads it:
renderer/kernels/jit.py), and the frame loads the tile kernel from the cache.

Only when it can pay and cannot go wrong: the JIT is on, the kernel cache has a writable
folder, the process has two cores or more, the tile kernel or a kernel of the child's share
is not compiled or cached yet (variants share tile kernels, not gathers), the frame
has per-triangle kernels of its own to compile meanwhile (a process's first frame on a cold
cache), and no other child is running (there are no more cores to give it). Whatever happens to the child (it fails, is killed,
compiles another signature, outlives WAIT_LIMIT), the frame compiles what it still lacks
itself, as without it. RENDERER_COMPILE_AHEAD=0 turns it off.

Child: python -m renderer.compile_ahead, reading (features, signature, cache folder, its share
as [(label, argument types)]) pickled on stdin.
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


def frame_share(features, tile_args):
    """[(kernel, label, argument types)] that the frame compiles while the child compiles
    child_share and then the tile kernel: the raster and the combine. `tile_args`: the tile
    kernel's arguments after (worker, counter), or stand-ins of the same types.

    The tile kernel's callees form two chains that meet in the tile kernel: the gather after
    its sampler, and the raster. On the README's Spot command (textured Phong), the raster
    (3.8 s) and the combine (0.4 s) go to the frame, whose per-triangle kernels then take 6 s;
    the gather with its sampler (5.9 s) and the light sums (1.9 s) to the child, ahead of the
    tile kernel's own 2.6 s: the two finish within a second of each other. When the child
    compiled the raster and then the gather inside the tile kernel (10.5 s in all) while the
    frame compiled the sampler and the light sums, the frame waited for it; the cold run went
    from 12.4-13.2 s to 11.4-12.9 s (medians of five, alternating, 12.6 and 11.5 s). The tile
    kernel's entry (renderer/kernels/jit.py, 1.0 s) went to the child too: 11.38 s against
    11.82 s in the frame (medians of four, alternating)."""
    from .kernels.tiles import raster_callees, shading_callees

    return raster_callees(features, tile_args) + [
        call for call in shading_callees(features, tile_args) if call[1] == "combine"]


def child_share(features, tile_args):
    """[(kernel, label, argument types)] that the child compiles before the tile kernel: the
    gather (its texture sampler within it), the light sums and the entry through which Python
    runs the tile kernel (frame_share says why)."""
    from .kernels.gather import gather_callees
    from .kernels.tiles import shading_callees, tile_entry

    return gather_callees(features, tile_args) + [
        call for call in shading_callees(features, tile_args) if call[1] != "combine"] + [
        tile_entry(tile_args)]


def help_child(child, features, tile_args):
    """[(kernel, label, argument types)] of child_share(features, tile_args), from its last,
    that the frame compiles once its own kernels are done, while `child` still runs. The child
    compiles its share from the first; when the two reach one kernel, the later waits for the
    other and loads it (renderer/kernels/jit.py), so helping never compiles anything twice.
    It pays where the frame has little of its own: a first use of quality="reference" on a
    cache that holds the float32 kernels compiled only the float64 raster and vertex kernels
    here (4 s) and then waited 7 s for the child."""
    for call in reversed(child_share(features, tile_args)):
        if child.poll() is not None:  # ended: the frame compiles the rest as without it
            return
        yield call


def _share_kernel(features, label: str):
    """The kernel of child_share(features, ...) labelled `label`, found again in the child,
    which receives the labels and types only (pickled arrays would lose their read-only flag,
    and with it the types, and could be large)."""
    from .kernels.gather import gather_features, make_gather_row
    from .kernels.shade import light_sums_span
    from .kernels.tiles import run_render_tiles

    return {"gather": lambda: make_gather_row(gather_features(features)),
            "light sums": lambda: light_sums_span,
            "raster and shade (entry)": lambda: run_render_tiles}[label]()


def start(kernel, features, sig, tile_args=None):
    """A child compiling child_share(features, tile_args) and then `kernel`
    (tile_kernel(features)) for `sig` (a tuple of Numba types, None: unknown), or None when
    compiling ahead does not apply (the module docstring says when). tile_args: the tile
    kernel's arguments after (worker, counter), or stand-ins of the same types; None: the
    child compiles the tile kernel alone."""
    from .kernels.jit import SourceKeyedCache, cache_folder, is_cached

    if os.environ.get("RENDERER_COMPILE_AHEAD", "1") == "0" or _cores() < 2:
        return None
    if not Path(sys.executable).name.lower().startswith("python"):
        return None  # an embedding program: `-m` might not mean what it does to Python
    cache = getattr(kernel, "_cache", None)
    if sig is None or not isinstance(cache, SourceKeyedCache):
        return None
    try:
        calls = [(kernel, None, sig)] + (child_share(features, tile_args)
                                         if tile_args is not None else [])
        # Variants share tile kernels, so a new gather may need compiling under a ready one.
        if all(callee_sig in callee.overloads or is_cached(callee, callee_sig)
               for callee, _, callee_sig in calls):
            return None
        share = [(label, callee_sig) for _, label, callee_sig in calls[1:]]
        payload = pickle.dumps((features, sig, cache_folder(), share))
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
    features, sig, folder, share = pickle.loads(sys.stdin.buffer.read())
    from .kernels.jit import cache_folder
    from .kernels.variants import tile_kernel

    if cache_folder() != folder:  # not the parent's cache: compiling here would not help it
        return 2
    for label, callee_sig in share:
        _share_kernel(features, label).compile(callee_sig)
    tile_kernel(features).compile(sig)
    return 0


if __name__ == "__main__":
    sys.exit(_main())
