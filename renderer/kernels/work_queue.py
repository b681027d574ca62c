"""A shared work counter for dynamic scheduling inside parallel kernels.

Numba's prange hands each thread a fixed share of the iterations. On a shared machine one core
is often slowed for a while, and the whole frame then waits for it; with a counter that workers
take the next work unit from, the faster core simply takes more units. The counter is bumped
with an atomic fetch-and-add, the one thing Numba does not offer in nopython code.

Use: `for _ in prange(n_units): while (u := next_unit(counter)) < n_units: ...` -- each thread's
first prange iteration takes units until none are left, and its later iterations find the
queue empty. (Asking numba.get_num_threads() inside a kernel would keep it out of the cache.)
"""
import numba as nb
from numba.core import cgutils, types
from numba.extending import intrinsic
from .jit import kernel


@intrinsic
def _fetch_add(typingctx, counter, value):
    """Atomically add `value` to counter[0] (a 1-D int64 array) and return its old value."""
    if not (isinstance(counter, types.Array) and counter.dtype == types.int64 and counter.ndim == 1):
        return None
    sig = types.int64(counter, types.int64)

    def codegen(context, builder, signature, args):
        array_type = signature.args[0]
        array = context.make_array(array_type)(context, builder, args[0])
        zero = context.get_constant(types.intp, 0)
        pointer = cgutils.get_item_pointer(context, builder, array_type, array, [zero])
        return builder.atomic_rmw("add", pointer, args[1], "monotonic")

    return sig, codegen


@kernel(inline=True)
def next_unit(counter):
    """The next unclaimed work unit: 0, 1, 2, ... across all threads (counter: (1,) int64, 0 at
    the start). A worker stops when it gets one past the last unit."""
    return _fetch_add(counter, 1)


if nb.config.DISABLE_JIT:
    # Plain Python cannot run an intrinsic; prange runs sequentially there, so a plain
    # increment is atomic enough, and the kernels run (and are tested) as Python.
    def next_unit(counter):  # noqa: F811
        """The next unclaimed work unit (plain-Python twin of the compiled one above)."""
        value = int(counter[0])
        counter[0] += 1
        return value
