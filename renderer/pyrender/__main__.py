"""`python -m renderer.pyrender SCRIPT [ARGS...]`: run an unchanged pyrender script on this
renderer. It calls `install(force=True)`, so that the script's `import pyrender` gives the facade
(the command itself is the choice of this renderer, so a real pyrender installed beside it is
shadowed in this process only), then runs SCRIPT as `__main__` as `python SCRIPT ARGS...`
would: sys.argv is [SCRIPT, ARGS...], sys.path[0] is SCRIPT's folder and __file__ its absolute
path (a folder or zip archive with a __main__.py runs through runpy.run_path). The exit status
is the script's. A script that does not exist prints one line and exits with status 2."""
from __future__ import annotations

import builtins
import importlib.machinery
import io
import os
import runpy
import sys
import types
import zipfile

PROG = "python -m renderer.pyrender"
USAGE = f"usage: {PROG} SCRIPT [ARGS...]: run a pyrender script on this renderer, without OpenGL"


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else list(argv)
    if not args:
        print(USAGE, file=sys.stderr)
        return 2
    if args[0] in ("-h", "--help"):
        print(USAGE)
        return 0
    script = args[0]
    if not os.path.exists(script):
        print(f"{PROG}: error: no such script: {script}", file=sys.stderr)
        return 2
    from renderer.pyrender.install import install

    install(force=True)
    sys.argv = args
    if os.path.isdir(script) or zipfile.is_zipfile(script):  # with a __main__.py inside
        runpy.run_path(script, run_name="__main__")  # puts it on sys.path itself
    else:
        run_file(script)
    return 0


def run_file(script: str) -> None:
    """Run a Python file as `python SCRIPT` runs it: in a new `__main__` module whose
    __file__ is SCRIPT's absolute path, with SCRIPT's folder as sys.path[0] and sys.argv[0]
    left as given (runpy.run_path would set sys.argv[0] to the path it is passed)."""
    path = os.path.abspath(script)
    folder = os.path.dirname(path)
    if sys.path and sys.path[0] in ("", os.getcwd()):
        sys.path[0] = folder  # where `python -m` put the current folder
    else:
        sys.path.insert(0, folder)
    with io.open_code(path) as fh:
        code = compile(fh.read(), path, "exec", dont_inherit=True)
    main = types.ModuleType("__main__")
    main.__dict__.update(__file__=path, __cached__=None, __package__=None, __spec__=None,
                         __loader__=importlib.machinery.SourceFileLoader("__main__", path),
                         __builtins__=builtins)
    sys.modules["__main__"] = main
    exec(code, main.__dict__)


if __name__ == "__main__":
    sys.exit(main())
