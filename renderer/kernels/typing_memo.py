"""A memo of Numba's typing of calls, used while the renderer's kernels compile.

Numba's type inference resolves every call in a kernel (every `+`, `min`, `np.float64`, ...)
again on each pass of its fixed-point iteration, and again in every kernel: each resolution
tries the function's templates in turn, the generic NumPy overloads among them. The same
handful of calls on the same types make up most of a gather, so the answer is kept, keyed on
the function's type, the typing context and the exact argument types (literals included).
A textured gather compiled in 2.3 s instead of 3.3 s, Spot's first frame on one core in
17.3 s instead of 20.2 s.

Only Numba's plain function types (`types.Function`: operators, builtins, `@overload`s) are
memoised; calls of other kernels (dispatchers) and methods are typed as before. What a first
resolution records for lowering (the implementation key of the signature) stays recorded on
the function type, which the key holds. The memo applies only inside `memoised_typing()`,
which renderer/kernels/jit.py holds while it compiles one of the renderer's kernels, under
Numba's compiler lock, so that nobody else's Numba code is typed through it. It is bounded,
and `clear()` empties it.
"""
from __future__ import annotations

import contextlib
from collections import OrderedDict

from numba.core.compiler_lock import global_compiler_lock
from numba.core.types import functions

MAX_ENTRIES = 50_000  # resolved calls kept (a few kilobytes of signatures each, at most)
_memo: OrderedDict = OrderedDict()
_active = 0  # how many of the renderer's compiles are running (nested: a kernel's callees)


def _install() -> None:
    original = functions.BaseFunction.get_call_type
    if getattr(original, "renderer_memo", False):
        return

    def get_call_type(self, *call, **options):
        if not _active or options or len(call) != 3:  # (another Numba's form: as it is)
            return original(self, *call, **options)
        context, args, kws = call
        try:
            key = (self, context, tuple(args), tuple(sorted(kws.items())))
            hit = _memo.get(key)
        except (TypeError, AttributeError):  # a type that cannot be hashed
            return original(self, context, args, kws)
        if hit is not None:
            return hit
        sig = original(self, context, args, kws)  # raises when no template matches
        if sig is not None:
            _memo[key] = sig
            if len(_memo) > MAX_ENTRIES:
                _memo.popitem(last=False)
        return sig

    get_call_type.renderer_memo = True
    functions.BaseFunction.get_call_type = get_call_type


@contextlib.contextmanager
def memoised_typing():
    """Within the block (which holds Numba's compiler lock), calls are typed through the memo."""
    global _active
    with global_compiler_lock:
        _active += 1
        try:
            yield
        finally:
            _active -= 1


def clear() -> None:
    """Forget every memoised call typing."""
    _memo.clear()


def size() -> int:
    """How many call typings the memo holds."""
    return len(_memo)


_install()
