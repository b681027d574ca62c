"""Calling kernels from the driver: each is compiled, or loaded from the on-disk cache, before its
first call in a process, timed apart from the stage it runs, with a notice on stderr while it
compiles (which happens once per feature signature and installation).
"""
from __future__ import annotations

import os
import sys
import time
from collections import OrderedDict

import numpy as np

from .kernels.jit import entry_call, entry_signature, is_cached
from .tile_threads import run_workers

QUIET = os.environ.get("RENDERER_QUIET", "") not in ("", "0")
# (kernel, argument fingerprint) -> what calls it (jit.entry_call), for the kernels known ready
# in this process: the most recently used MAX_READY (a frame calls about ten, one of them its
# tile kernel variant, which an entry here keeps alive).
_ready: OrderedDict = OrderedDict()
MAX_READY = 128


def fingerprint_of(value):
    """What decides an argument's Numba type, cheaply: typing every argument of every call
    with Numba's typeof cost a frame over half a millisecond. Arrays: dtype, rank, layout,
    writeability and alignment; tuples: their type and items; anything else: its type."""
    if isinstance(value, np.ndarray):
        flags = value.flags
        return (value.dtype.str, value.ndim, flags.c_contiguous, flags.f_contiguous,
                flags.writeable, flags.aligned)
    if isinstance(value, tuple):
        return (type(value),) + tuple(fingerprint_of(item) for item in value)
    return type(value)


def worker_signature(kernel, args):
    """The types a worker kernel (as CompileLog.run calls it) is compiled for with `args`, or
    None (the JIT is disabled, or an argument has no Numba type)."""
    if not hasattr(kernel, "typeof_pyval"):
        return None
    try:
        return tuple(kernel.typeof_pyval(a) for a in (0, np.zeros(1, np.int64)) + tuple(args))
    except Exception:
        return None


class CompileLog:
    """Per-frame record of the time spent compiling and loading kernels, and the notice shown
    while they compile."""

    def __init__(self, variant: str, n_kernels: int):
        self.variant = variant
        self.n_kernels = n_kernels  # kernels this frame calls, for the progress bar
        self.done = 0
        self.compile_s = 0.0
        self.load_s = 0.0
        self._bar = None

    def call(self, kernel, label: str, *args):
        """kernel(*args), compiling or loading it first when this process has not yet."""
        return self.prepare(kernel, label, args)(*args)

    def run(self, kernel, label: str, n_workers: int, *args):
        """A worker kernel (first arguments: worker, counter) run by n_workers threads at once,
        compiled or loaded first as `call` does."""
        run_workers(self.prepare(kernel, label, (0, np.zeros(1, np.int64)) + args), n_workers,
                    *args)

    def wait(self, finish, child, label: str) -> None:
        """finish(child): wait for a child process compiling `label` (renderer/compile_ahead.py,
        None: there is none), timed as compiling."""
        if child is None:
            return
        start = time.perf_counter()
        self._notice(label)
        finish(child)
        seconds = time.perf_counter() - start
        self.compile_s += seconds
        self._finished(label, seconds)

    def prepare(self, kernel, label: str, args):
        """Compile or load `kernel` for the types of `args` unless this process holds it, and
        its entry kernel if it has one (renderer/kernels/jit.py); returns what calls it."""
        self.done += 1
        if not hasattr(kernel, "typeof_pyval"):  # the JIT is disabled
            return entry_call(kernel, None)
        seen = (id(kernel), tuple(fingerprint_of(a) for a in args))
        runner = _ready.get(seen)
        if runner is not None:
            _ready.move_to_end(seen)
            return runner
        try:
            sig = tuple(kernel.typeof_pyval(a) for a in args)
        except Exception:
            return kernel  # let the call itself report the bad argument
        self._load_or_compile(kernel, label, sig)
        entry = getattr(kernel, "entry", None)
        if entry is not None:
            self._load_or_compile(entry, f"{label} (entry)", entry_signature(sig))
        runner = entry_call(kernel, sig)
        _ready[seen] = runner  # holding the kernel, whose id() the key names, alive
        if len(_ready) > MAX_READY:
            _ready.popitem(last=False)
        return runner

    def ready(self, argument, label: str) -> None:
        """Compile or load the kernel of a jit.KernelArgument as `prepare` does, and take its
        address (once: tiles.tile_stages hands a frame the same arguments again, and looking
        their signatures up cost a frame 57 us)."""
        if argument.jit_address:
            return
        if hasattr(argument.kernel, "overloads"):  # else the JIT is disabled
            self._load_or_compile(argument.kernel, label, argument.sig)
        argument.ready()

    def _load_or_compile(self, kernel, label: str, sig) -> None:
        if sig in kernel.overloads:
            return
        if is_cached(kernel, sig):
            start = time.perf_counter()
            kernel.compile(sig)
            self.load_s += time.perf_counter() - start
        else:
            self._compile(kernel, label, sig)

    def compile_for(self, kernel, label: str, sig) -> None:
        """Compile `kernel` for `sig` (a tuple of Numba types) unless this process holds it or
        the cache has it: the callees of a tile kernel that a child compiles meanwhile."""
        sig = tuple(sig)
        if not hasattr(kernel, "overloads") or sig in kernel.overloads:
            return
        if not is_cached(kernel, sig):  # else loaded when the tile kernel is
            self._compile(kernel, label, sig)

    def _compile(self, kernel, label: str, sig) -> None:
        """Compile `kernel` for `sig`, timed as compiling and shown while it runs: compiled here,
        or (a cache hit after all) by another process sharing the cache folder while this one
        waited for it (renderer/kernels/jit.py)."""
        start = time.perf_counter()
        self._notice(label)
        hits = sum(kernel.stats.cache_hits.values())
        kernel.compile(sig)
        seconds = time.perf_counter() - start
        self.compile_s += seconds
        self._finished(label, seconds)
        log = os.environ.get("RENDERER_COMPILE_LOG")
        if log:  # for measuring which variants a workload (the test suite) compiles
            how = "waited" if sum(kernel.stats.cache_hits.values()) > hits else "compiled"
            with open(log, "a") as out:
                test = os.environ.get("PYTEST_CURRENT_TEST", "")
                out.write(f"{seconds:.2f}\t{label}\t{self.variant}\t{how}\t{test}\n")

    def _notice(self, label: str) -> None:
        if QUIET:
            return
        if sys.stderr.isatty():
            if self._bar is None:
                from tqdm import tqdm

                self._bar = tqdm(total=self.n_kernels, initial=self.done - 1, file=sys.stderr,
                                 desc=f"renderer: compiling kernels for {self.variant} "
                                      "(once; cached afterwards)",
                                 bar_format="{desc}: {bar} {n_fmt}/{total_fmt} {postfix}",
                                 leave=False)
            self._bar.n = self.done - 1
            self._bar.set_postfix_str(label)
        else:
            print(f"renderer: compiling {label} for {self.variant} "
                  "(once; cached afterwards) ...", file=sys.stderr, flush=True)

    def _finished(self, label: str, seconds: float) -> None:
        if QUIET:
            return
        if self._bar is not None:
            self._bar.n = self.done
            self._bar.refresh()
        else:
            print(f"renderer: compiled {label} in {seconds:.1f} s", file=sys.stderr, flush=True)

    def close(self) -> None:
        """Remove the progress bar, if one was shown."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
