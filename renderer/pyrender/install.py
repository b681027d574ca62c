"""`install()`: make `import pyrender` give this facade, so that an unchanged pyrender script
runs on this renderer. It changes this process's `sys.modules` only, never files; a real
pyrender that is installed or already imported is left alone unless `force=True`."""
from __future__ import annotations

import importlib.util
import sys

# The facade's submodules under pyrender's own module names, for `from pyrender.x import y`.
SUBMODULES = ("camera", "constants", "light", "material", "mesh", "node", "offscreen",
              "primitive", "renderer", "sampler", "scene", "texture", "utils", "viewer")

_saved: dict | None = None  # what install() replaced, for uninstall()


class RealPyrenderError(RuntimeError):
    """A real pyrender is installed or imported, and install() was not forced."""


def _facade():
    import renderer.pyrender as facade
    return facade


def _real_pyrender_origin() -> str | None:
    """Where a real (not this facade's) pyrender is, imported or importable; None if none."""
    facade = _facade()
    module = sys.modules.get("pyrender")
    if module is not None:
        return None if module is facade else (getattr(module, "__file__", None) or "an imported module")
    try:
        spec = importlib.util.find_spec("pyrender")
    except (ImportError, ValueError):
        return None
    return None if spec is None else (spec.origin or "an installed package")


def install(force: bool = False):
    """Register renderer.pyrender as `pyrender` (and its submodules as `pyrender.<name>`) in
    sys.modules and return it. If a real pyrender is already imported or importable, raise
    RealPyrenderError naming it, unless force=True, which shadows it in this process (nothing
    on disk changes; `uninstall()` restores what was there)."""
    global _saved
    facade = _facade()
    if sys.modules.get("pyrender") is facade:
        return facade
    origin = _real_pyrender_origin()
    if origin is not None and not force:
        raise RealPyrenderError(
            f"a real pyrender is installed or imported ({origin}); renderer.pyrender.install() "
            f"leaves it alone. Call install(force=True) to use this renderer under the name "
            f"pyrender in this process (no files change), or import renderer.pyrender directly.")
    names = ["pyrender"] + [f"pyrender.{name}" for name in SUBMODULES]
    _saved = {name: sys.modules.get(name) for name in names}
    # A real pyrender's other submodules (pyrender.platforms, ...) must not mix with the facade.
    for name in [n for n in sys.modules if n.startswith("pyrender.") and n not in _saved]:
        _saved[name] = sys.modules.pop(name)
    sys.modules["pyrender"] = facade
    for name in SUBMODULES:
        sys.modules[f"pyrender.{name}"] = importlib.import_module(f"renderer.pyrender.{name}")
    return facade


def uninstall() -> None:
    """Undo `install()`: the `pyrender` entries of sys.modules are what they were before."""
    global _saved
    if _saved is None:
        return
    for name, module in _saved.items():
        if module is None:
            sys.modules.pop(name, None)
        else:
            sys.modules[name] = module
    _saved = None
