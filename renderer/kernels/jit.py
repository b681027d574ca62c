"""How every kernel is compiled and cached.

`kernel` is numba.njit with the project's options and an on-disk cache whose key covers more
than Numba's own. Numba keys a cached function on its own file only: a kernel that inlines
helpers from other files would keep running their old code after those files changed (an
edit, or an upgrade that left the kernel's own file as it was). Here every cached entry is
keyed on a hash of all the sources under renderer/kernels/ and the package version too, so any
change there compiles afresh.

Kernels built by factories (one per feature signature, renderer/kernels/variants.py) are
closures over constants and other kernels. Numba would key them on a pickle of their closure,
which holds each captured dispatcher's random uuid and so never matches in the next process;
the key below describes a captured kernel by its name, code and own closure instead.

Processes sharing a cache folder compile a kernel for a signature one at a time, under a file
lock; the others wait and load the result. Each factory-built kernel is named by a digest of
its closure, so that two variants never share a compiled symbol.

Where the cache lives: Numba's rules. NUMBA_CACHE_DIR when set; else __pycache__ beside the
sources when that is writable (an editable install); else a per-user folder
(~/.cache/numba, or $XDG_CACHE_HOME/numba) for a read-only site-packages. When none of these
is writable the kernels still compile, once per process, after one warning.
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import sys
import time
import warnings
from pathlib import Path

import numba as nb


def _import_numba_math_without_the_blas_probe() -> None:
    """Import numba.np.arraymath with SciPy's linear algebra out of reach.

    The module probes for a BLAS when first imported, by importing scipy.linalg: 0.1-0.2 s of
    every process that loads a kernel, when SciPy is installed. No kernel here uses BLAS. The
    probe's only effect is which inner product Numba's np.correlate and np.convolve use (a loop
    instead of BLAS); np.dot and np.linalg look for SciPy again when they are compiled, and
    scipy.linalg imports normally afterwards. Skipped when scipy.linalg is already imported
    (then the probe costs nothing)."""
    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return
    sys.modules["scipy.linalg"] = None  # makes `import scipy.linalg...` raise ImportError
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        if sys.modules.get("scipy.linalg", 0) is None:
            del sys.modules["scipy.linalg"]


_import_numba_math_without_the_blas_probe()

from numba.core import cgutils, sigutils, types  # noqa: E402
from numba.core.caching import FunctionCache, NullCache  # noqa: E402
from numba.core.compiler_lock import global_compiler_lock  # noqa: E402
from numba.core.cpu_options import ParallelOptions  # noqa: E402
from numba.core.dispatcher import Dispatcher  # noqa: E402
from numba.core.errors import NumbaPerformanceWarning  # noqa: E402
from numba.core.registry import CPUDispatcher  # noqa: E402

from .typing_memo import memoised_typing  # noqa: E402

_KERNEL_DIR = Path(__file__).resolve().parent
_warned = False
# parallel="passes": every parallel transformation off (an options object, which Numba copies;
# it empties a dict it is given, and would turn everything on at the next compile).
PASSES_ONLY = ParallelOptions({"comprehension": False, "reduction": False, "inplace_binop": False,
                               "setitem": False, "numpy": False, "stencil": False,
                               "fusion": False, "prange": False})
# Kernels compiled with parallel="passes" make no parallel region on purpose.
warnings.filterwarnings("ignore", category=NumbaPerformanceWarning,
                        message=r"(?s).*no transformation for parallel execution was possible")


def _package_version() -> str:
    try:
        from importlib.metadata import version

        return version("renderer")
    except Exception:  # running from a source tree that was never installed
        return "0+unknown"


@functools.lru_cache(maxsize=1)
def sources_hash() -> str:
    """sha256 of the package version and every source file under renderer/kernels/ (computed
    once per process, when the first kernel is looked up in the cache)."""
    digest = hashlib.sha256(_package_version().encode())
    for path in sorted(_KERNEL_DIR.glob("*.py")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _describe(value):
    """A description of a closure cell that is the same in every process for the same code."""
    if isinstance(value, Dispatcher):
        func = value.py_func
        return ("kernel", func.__module__, func.__qualname__,
                hashlib.sha256(func.__code__.co_code).hexdigest(), _closure(func))
    if isinstance(value, (tuple, list)):
        return tuple(_describe(v) for v in value)
    if isinstance(value, type):
        return ("type", value.__module__, value.__qualname__)
    return repr(value)


def _closure(func) -> tuple:
    return tuple(_describe(cell.cell_contents) for cell in (func.__closure__ or ()))


class SourceKeyedCache(FunctionCache):
    """Numba's function cache, keyed also on every kernel source and the package version."""

    def _index_key(self, sig, codegen):
        func = self._py_func
        closure = hashlib.sha256(repr(_closure(func)).encode()).hexdigest()
        code = hashlib.sha256(func.__code__.co_code).hexdigest()
        return (sig, codegen.magic_tuple(), (code, closure, sources_hash()))

    def save_overload(self, sig, data):
        """Numba's save, except that a cache that cannot be written (a full disk, a file-size
        limit) costs a warning and a compile next run, not the frame. Numba writes each file
        under a temporary name and renames it, so nothing half-written is left to load; the
        index of a kernel's entries is read, extended and written back under a lock, so that
        two processes saving two variants of one kernel at once keep both."""
        try:
            with _file_lock(self._cache_file._index_path + ".lock"):
                super().save_overload(sig, data)
        except OSError as error:
            _warn_cache_not_saved(self._cache_path, error)

    def compile_lock_path(self, sig, codegen) -> str:
        """The lock file that one process holds while it compiles this kernel for `sig`."""
        key = hashlib.sha256(repr(self._index_key(sig, codegen)).encode()).hexdigest()[:20]
        return os.path.join(self._cache_path, f"{self._impl.filename_base}-{key}.lock")


LOCK_WAIT_LIMIT = 600.0  # seconds a process waits for another's compile before its own


@contextlib.contextmanager
def _file_lock(path: str, limit: float = LOCK_WAIT_LIMIT):
    """Hold an exclusive advisory lock on the file `path` (made when missing) for the block.
    The system releases it when its holder exits, however it exits; a holder that is alive but
    stuck is waited for at most `limit` seconds, after which the block runs without the lock
    (correct, only possibly duplicated work). Without fcntl (not POSIX), no lock."""
    try:
        import fcntl
    except ImportError:
        yield
        return
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError:  # a read-only or vanished cache folder: nothing to share anyway
        yield
        return
    try:
        deadline = time.monotonic() + limit
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    break
                time.sleep(0.05)
            except OSError:  # a file system without locks
                break
        yield
    finally:
        os.close(fd)  # releases the lock


def _compile_once_across_processes(dispatcher: Dispatcher) -> None:
    """Let one process at a time compile `dispatcher` for a signature; the others wait and then
    load its result from the shared on-disk cache.

    Test workers, cluster workers and the compile-ahead child (renderer/compile_ahead.py) that
    share a cache folder often need the same kernel at the same moment, and each would compile
    it: seconds of duplicated work per kernel. Numba takes its in-process compiler lock first,
    so a thread of this process never waits on the file while holding what another needs. The
    call graph of kernels has no cycles, so nested compiles take their locks in one order."""
    compile_here = dispatcher.compile

    def compile_typing_memoised(sig):  # renderer/kernels/typing_memo.py
        with memoised_typing():
            return compile_here(sig)

    def compile(sig):
        cache = dispatcher._cache
        if not isinstance(cache, SourceKeyedCache):
            return compile_typing_memoised(sig)
        args, _ = sigutils.normalize_signature(sig)
        if tuple(args) in dispatcher.overloads:
            return compile_here(sig)
        with global_compiler_lock:
            try:
                path = cache.compile_lock_path(tuple(args), dispatcher.targetctx.codegen())
            except Exception:
                return compile_typing_memoised(sig)
            with _file_lock(path):
                # loads what another process saved meanwhile
                return compile_typing_memoised(sig)

    dispatcher.compile = compile


def _warn_no_cache(error: Exception) -> None:
    global _warned
    if not _warned:
        _warned = True
        print("renderer: warning: no writable cache folder (site-packages, $HOME and "
              "NUMBA_CACHE_DIR are read-only or unset), so kernels compile on every run; "
              "set NUMBA_CACHE_DIR to a writable folder to keep them", file=sys.stderr)


_warned_save = False


def _warn_cache_not_saved(folder, error: OSError) -> None:
    global _warned_save
    if not _warned_save:
        _warned_save = True
        reason = error.strerror or str(error)
        print(f"renderer: warning: compiled kernels could not be saved in {folder} ({reason}); "
              "they compile again next run", file=sys.stderr)


def _enable_cache(dispatcher: Dispatcher) -> None:
    try:
        dispatcher._cache = SourceKeyedCache(dispatcher.py_func)
    except RuntimeError as error:  # "cannot cache function ...: no locator available"
        dispatcher._cache = NullCache()
        _warn_no_cache(error)


def _compile_calls_unliteral(dispatcher: Dispatcher) -> None:
    """Type calls to `dispatcher` from other kernels on the arguments' plain types.

    Numba compiles a callee for the argument types it sees at the call site, literals included:
    a count that starts as `n = 0` in the caller is first typed Literal[int](0), and the callee
    compiled for that (then again for int64 once the caller's typing settles). That cost a
    second compile of light_sums_span and combine in every Phong frame (1.5 s cold). Literal
    values buy nothing here: Numba prunes branches on captured constants, not on argument
    values (no kernel uses literally or literal_unroll)."""
    get_call_template = dispatcher.get_call_template

    def get_call_template_unliteral(args, kws):
        return get_call_template(tuple(types.unliteral(a) for a in args),
                                 {k: types.unliteral(v) for k, v in kws.items()})

    dispatcher.get_call_template = get_call_template_unliteral


def _name_by_closure(func) -> None:
    """Give a kernel built by a factory (a closure) a name of its own: its qualified name plus
    a digest of what it closes over, the same in every process for the same variant.

    Numba names a compiled function by its qualified name, its argument types and a counter
    of this process. Two variants from one factory (two gather_row of two feature signatures)
    have the same name and argument types, so one compiled in this process and one compiled
    in another process that shares the cache folder could carry the same symbol; loaded into
    one process, a call to one of them reached the other (a frame drawn with another
    variant's texture filters). Each variant also gets its own cache index file."""
    if func.__closure__:
        digest = hashlib.sha256(repr(_closure(func)).encode()).hexdigest()[:16]
        func.__qualname__ = f"{func.__qualname__}_{digest}"


class _EntryOnly(CPUDispatcher):
    """A kernel compiled without Numba's Python wrapper (kernel(entry=...)): Python reaches it
    through its entry kernel only (`entry_call`). Calling it directly would run code that
    does not exist, so it is refused."""

    def __call__(self, *args, **kwargs):
        raise TypeError(f"{self.py_func.__qualname__} has no Python entry of its own: call "
                        "renderer.kernels.jit.entry_call(kernel, signature)(*args)")


def kernel(function=None, *, parallel=False, inline: bool = False, nogil: bool = False,
           entry=None):
    """Compile `function` with Numba (nopython, numpy error model, cached as above).

    parallel: True for a kernel with prange loops; "passes" for Numba's parallel pipeline
    with every parallel transformation off (no parallel region is made, so a kernel that
    Python threads run side by side may use it); inline: inlined into its callers in Numba's
    IR (small helpers of hot loops); nogil: releases the GIL, for kernels that Python threads
    run side by side; entry: for a kernel built once per variant, a kernel that takes it as
    its first argument (a first-class function) and calls it with the rest, returning
    nothing: then this one is compiled without Numba's Python wrapper, and Python calls it
    through `entry_call`. Usable as @kernel or @kernel(parallel=True).

    Why entries: Numba gives every compiled kernel a wrapper that unboxes its arguments from
    Python objects. The tile kernel takes about seventy arrays in its bundles, and its
    wrapper alone took 0.8 s of each variant's 2.5 s compile (a kernel with the same
    arguments and an empty body). An entry is compiled once per argument types, whatever
    the variant, and reaches the variant through its address."""
    def wrap(func):
        _name_by_closure(func)
        # Numba's parallel pipeline without turning any loop or array expression into a
        # parallel region. Its other passes leave the worker kernels' loops in a shape LLVM
        # optimises far better: setup ran 4x, raster and shade 1.5x faster than compiled by
        # the plain pipeline (330k triangles at 1080p).
        parallel_option = PASSES_ONLY if parallel == "passes" else parallel
        options = dict(no_cpython_wrapper=True) if entry is not None else {}
        # Numba's C wrapper is for callers outside Numba: nothing here calls one (KernelArgument
        # calls the kernel itself), and it was a tenth of a tile kernel's compile.
        options["no_cfunc_wrapper"] = True
        dispatcher = nb.njit(parallel=parallel_option, error_model="numpy", nogil=nogil,
                             inline="always" if inline else "never", **options)(func)
        if entry is not None:
            dispatcher.entry = entry
        if not nb.config.DISABLE_JIT:
            if entry is not None:
                dispatcher.__class__ = _EntryOnly
            _enable_cache(dispatcher)
            _compile_calls_unliteral(dispatcher)
            _compile_once_across_processes(dispatcher)
        return dispatcher

    return wrap(function) if function is not None else wrap


def is_ready(dispatcher, args) -> bool:
    """Whether calling `dispatcher` with `args` needs no compilation: compiled in this process
    already, or found in the on-disk cache (for the progress shown while kernels compile)."""
    if not isinstance(dispatcher, Dispatcher):
        return True  # the JIT is disabled
    try:
        sig = tuple(dispatcher.typeof_pyval(a) for a in args)
    except Exception:
        return False
    return sig in dispatcher.overloads or is_cached(dispatcher, sig)


def is_cached(dispatcher, sig) -> bool:
    """Whether the on-disk cache holds `dispatcher` compiled for `sig` (a tuple of Numba types)."""
    cache = getattr(dispatcher, "_cache", None)
    if not isinstance(cache, SourceKeyedCache):
        return False
    try:
        key = cache._index_key(sig, dispatcher.targetctx.codegen())
        return key in cache._cache_file._load_index()
    except Exception:
        return False


class KernelArgumentType(types.Callable):
    """The Numba type of a KernelArgument: a kernel of one signature, called at the address
    it arrives with (Numba's calling convention)."""

    def __init__(self, signature):
        self.signature = signature
        super().__init__(name=f"KernelArgument[{signature}]")

    @property
    def key(self):
        return self.signature

    def get_call_type(self, context, args, kws):
        # Exactly the types it was compiled for: the caller passes what tile_stages typed.
        if kws or tuple(types.unliteral(a) for a in args) != self.signature.args:
            return None
        return self.signature.replace(recvr=self)

    def get_call_signatures(self):
        return [self.signature], True

    def get_impl_key(self, sig):
        return type(self)


nb.extending.register_model(KernelArgumentType)(nb.extending.models.OpaqueModel)


@nb.extending.lower_builtin(KernelArgumentType, types.VarArg(types.Any))
def _call_kernel_argument(context, builder, sig, args):
    signature = sig.args[0].signature
    pointer_type = context.call_conv.get_function_type(signature.return_type,
                                                       signature.args).as_pointer()
    function = builder.bitcast(args[0], pointer_type)
    status, result = context.call_conv.call_function(builder, function, signature.return_type,
                                                     signature.args, args[1:])
    with cgutils.if_unlikely(builder, status.is_error):
        context.call_conv.return_status_propagate(builder, status)
    return result


class KernelArgument:
    """A compiled kernel handed to another kernel as an argument, which calls it by its
    address: `kernel` for argument types `sig` (a tuple of Numba types), returning `returns`.

    A kernel that calls another by name links the callee's code into its own and LLVM
    optimises and emits it again, in every caller: the raster and the light sums cost 0.25 s
    each in every tile kernel variant. Called through an argument, the callee is compiled
    once, and its callers see only its signature. `ready` compiles (or loads) it and takes
    its address; the unboxing reads it without calling into Python (0.4 us an argument,
    where Numba's own path for a dispatcher argument looked its signature up twice, tens of
    microseconds a call).

    The call is a plain call through the address (KernelArgumentType). Numba's first-class
    functions, which this used before, also compile at every call site a fallback that finds
    the function from Python under the GIL, and need the callee's C wrapper: dropping both
    took 0.2 s off each tile kernel variant's 1.5 s compile."""

    def __init__(self, kernel, sig, returns=types.none):
        self.kernel = kernel
        self.sig = tuple(sig)
        self.type = KernelArgumentType(returns(*self.sig))
        self.jit_address = 0  # the kernel itself, Numba's calling convention

    def ready(self):
        """Compile or load the kernel for its signature and take its address; returns self."""
        if self.jit_address == 0 and isinstance(self.kernel, Dispatcher):
            self.kernel.compile(self.sig)
            compiled = self.kernel.overloads[self.sig]
            if compiled.signature.return_type != self.type.signature.return_type:
                raise TypeError(f"{self.kernel.py_func.__qualname__} returns "
                                f"{compiled.signature.return_type}, not "
                                f"{self.type.signature.return_type}")
            self.jit_address = compiled.library.get_pointer_to_function(
                compiled.fndesc.llvm_func_name)
        return self

    def __call__(self, *args):  # without the JIT (NUMBA_DISABLE_JIT): a plain call
        return self.kernel(*args)


@nb.extending.typeof_impl.register(KernelArgument)
def _typeof_kernel_argument(value, context):
    return value.type


@nb.extending.unbox(KernelArgumentType)
def _unbox_kernel_argument(typ, obj, c):
    address = c.pyapi.object_getattr_string(obj, "jit_address")
    pointer = c.pyapi.long_as_voidptr(address)
    c.pyapi.decref(address)
    return nb.extending.NativeValue(pointer)


def entry_signature(sig) -> tuple:
    """The argument types of the entry kernel (kernel(entry=...)) of a kernel compiled for
    `sig` (a tuple of Numba types): that kernel as a KernelArgument returning nothing, then
    `sig`."""
    return (KernelArgumentType(types.none(*sig)),) + tuple(sig)


def entry_call(dispatcher, sig):
    """What Python calls to run `dispatcher` on arguments of types `sig`: the dispatcher
    itself, or, for a kernel with an entry kernel (kernel(entry=...)), that entry with the
    kernel bound as its first argument. Both must be compiled or loaded for `sig` already."""
    entry = getattr(dispatcher, "entry", None)
    if entry is None or not isinstance(dispatcher, Dispatcher):
        return dispatcher if entry is None else functools.partial(entry, dispatcher)
    compiled = entry.overloads[entry_signature(sig)]
    return functools.partial(compiled.entry_point, KernelArgument(dispatcher, sig).ready())


def cache_folder() -> str | None:
    """The folder this installation's kernel cache is written to, or None without one."""
    probe = kernel(lambda: 0)
    cache = getattr(probe, "_cache", None)
    if not isinstance(cache, SourceKeyedCache):
        return None
    return cache.cache_path


@nb.extending.intrinsic
def _borrowed(typingctx, bundle):
    """`bundle` (a tuple or namedtuple of arrays and scalars) with every array's reference
    count detached: the same arrays, seen through views without an owner (a null meminfo).

    Numba counts a reference to an array each time a kernel passes it to a kernel it calls
    (or reads it out of a bundle), and the count is an atomic add on memory every worker
    shares: per pixel (the texture sampler's four arrays), two workers spent a quarter of
    the tile stage bouncing those cache lines between the cores. A view without an owner
    makes each count a test of a null pointer. Only for a kernel's own arguments: its caller
    keeps them alive for the whole call (a view of an array the kernel allocated itself would
    not keep that array alive)."""
    if not isinstance(bundle, types.BaseTuple):
        return None

    def codegen(context, builder, signature, args):
        value = args[0]
        for i, field in enumerate(signature.args[0].types):
            if isinstance(field, types.Array):
                array = builder.extract_value(value, i)
                meminfo = builder.extract_value(array, 0)  # the array struct's first field
                array = builder.insert_value(array, meminfo.type(None), 0)
                value = builder.insert_value(value, array, i)
        return value

    return bundle(bundle), codegen


# Without the JIT (NUMBA_DISABLE_JIT, the stability tests' pure-Python run) there are no counts.
borrowed = (lambda bundle: bundle) if nb.config.DISABLE_JIT else _borrowed
