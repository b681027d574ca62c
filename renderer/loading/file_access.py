"""Which files a scene file may make the loader read, and reading them safely.

A scene names other files: glTF buffer and image uris, OBJ ``mtllib``, MTL ``map_Kd``, ``bump``,
``norm``, ``disp``. A scene rendered by a service comes from someone else, so by default a
referenced file is read only when

- it lies, after symlinks are resolved, inside the folder of the scene file (or below it), so
  that ``../secret.png``, ``/etc/passwd`` or ``/proc/self/environ`` cannot leak into an image;
- it is a regular file: not a FIFO (which would block forever), a device (``/dev/zero`` is
  endless) or a folder;
- it is at most `MAX_REFERENCED_BYTES` long.

`allow_outside=True` (the command line's ``--allow-outside-files``) lifts the first rule only.
A refusal is a `RefusedFileError` whose message says why in words; the loader turns it into a
warning (textures, material libraries: the texture or library is dropped) or an error (buffers:
the geometry cannot be read without them).

`SceneResolver` gives trimesh the same rules, so that trimesh never opens a file itself.
"""
from __future__ import annotations

import errno
import os
import stat
from urllib.parse import unquote

#: The largest file a scene may reference (1 GiB): larger than any real texture or buffer, small
#: enough that a hostile reference cannot exhaust memory.
MAX_REFERENCED_BYTES = 1 << 30


class RefusedFileError(ValueError):
    """A referenced file that the loader will not read: outside the scene's folder, not a regular
    file, too large or unreadable. The message says why, without the scene file's name."""


def inside(path: str, folder: str) -> bool:
    """Whether `path` lies in `folder` or below it, after symlinks in both are resolved."""
    real = os.path.realpath(path)
    root = os.path.realpath(folder)
    return real == root or real.startswith(root.rstrip(os.sep) + os.sep)


def check_referenced(path: str, folder: str, allow_outside: bool = False) -> str:
    """`path` (a file a scene in `folder` names) if the loader may read it; raises
    FileNotFoundError when it does not exist and `RefusedFileError` when it may not be read."""
    if not allow_outside and not inside(path, folder):
        raise RefusedFileError(f"{path} is outside the scene's folder {os.path.realpath(folder)} "
                               "(allow it with --allow-outside-files or allow_outside=True)")
    try:
        info = os.stat(path)  # stat never blocks, even on a FIFO
    except FileNotFoundError:
        raise FileNotFoundError(errno.ENOENT, "file not found", path) from None
    except OSError as exc:
        raise RefusedFileError(f"{path}: cannot read: {_reason(exc)}") from None
    _check_stat(path, info)
    return path


def _check_stat(path: str, info: os.stat_result) -> None:
    if stat.S_ISDIR(info.st_mode):
        raise RefusedFileError(f"{path} is a folder, not a file")
    if not stat.S_ISREG(info.st_mode):
        raise RefusedFileError(f"{path} is not a regular file (a device, FIFO or socket)")
    if info.st_size > MAX_REFERENCED_BYTES:
        raise RefusedFileError(f"{path} is {info.st_size / 2 ** 30:.1f} GiB, more than the "
                               f"{MAX_REFERENCED_BYTES / 2 ** 30:g} GiB a referenced file may have")


def _reason(exc: OSError) -> str:
    """An OSError in words: "permission denied", not "[Errno 13] Permission denied: 'x'"."""
    if exc.strerror:
        return exc.strerror[:1].lower() + exc.strerror[1:]
    return " ".join(str(exc).split()) or type(exc).__name__


def read_referenced(path: str, folder: str, allow_outside: bool = False) -> bytes:
    """The bytes of `path`, checked as `check_referenced` does. The file is opened without
    blocking and checked again on the open descriptor, so that a FIFO or device swapped in after
    the check is still refused, and at most the size cap is read."""
    check_referenced(path, folder, allow_outside)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise FileNotFoundError(errno.ENOENT, "file not found", path) from None
    except OSError as exc:
        raise RefusedFileError(f"{path}: cannot read: {_reason(exc)}") from None
    try:
        _check_stat(path, os.fstat(fd))
        chunks = []
        left = MAX_REFERENCED_BYTES + 1
        while left > 0:
            chunk = os.read(fd, min(left, 1 << 24))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
    except OSError as exc:
        raise RefusedFileError(f"{path}: cannot read: {_reason(exc)}") from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if len(data) > MAX_REFERENCED_BYTES:  # it grew while it was read
        raise RefusedFileError(f"{path} is more than the {MAX_REFERENCED_BYTES / 2 ** 30:g} GiB "
                               "a referenced file may have")
    return data


def reference_path(folder: str, uri: str) -> str:
    """The file a (percent-encoded) relative or absolute uri names, seen from `folder`."""
    return os.path.join(folder, unquote(uri))


def scene_resolver(scene_path: str, allow_outside: bool = False, read=None):
    """A trimesh resolver for the files `scene_path` references, under this module's rules.
    `read(path, root, allow_outside)` reads a file; `read_referenced` when None (the glTF loader
    passes a reader that keeps what it read, to share it)."""
    from trimesh.resolvers import FilePathResolver

    read = read_referenced if read is None else read

    class SceneResolver(FilePathResolver):
        """trimesh's FilePathResolver, reading through `read_referenced`. Unlike trimesh's, it
        never falls back to the bare file name of a reference that is not found (``../x.png``
        is not ``x.png``)."""

        def __init__(self, source: str, allow: bool, root: str | None = None):
            super().__init__(source, allow_anywhere=allow)
            self.allow = allow
            self.root = self.parent if root is None else root  # what references must stay in

        def get(self, name: str) -> bytes:
            return read(reference_path(self.parent, name), self.root, self.allow)

        def namespaced(self, namespace: str):
            return SceneResolver(os.path.join(self.parent, namespace), self.allow, self.root)

        def write(self, name, data):  # loading never writes
            raise RefusedFileError("the scene loader does not write files")

    return SceneResolver(scene_path, allow_outside)
