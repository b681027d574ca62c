"""The renderer's caches of derived data: bounded, least recently used first out, and cleared
together by `clear_caches()`.

What they hold is work a frame would otherwise repeat: decoded images, world-space geometry
per mesh and pose, tangents, displaced meshes, a scene's concatenated arrays. None of it is
stored on the user's objects. Keys name objects by id(); an entry watches the objects its key
names through weak references and is dropped as soon as one of them is collected, so that an
entry neither keeps a user's mesh alive nor outlives it (a new object could reuse its id).
"""
from __future__ import annotations

import weakref
from collections import OrderedDict

import numpy as np

_ALL: list = []


def _nbytes(value) -> int:
    """The bytes of the numpy arrays in `value` (nested tuples, lists and dicts, and the array
    attributes of the objects in them), each array's memory counted once."""
    seen = set()
    total = 0
    stack = [value]
    while stack:
        v = stack.pop()
        if isinstance(v, np.ndarray):
            base = v if v.base is None else v.base
            if id(base) not in seen and isinstance(base, np.ndarray):
                seen.add(id(base))
                total += base.nbytes
        elif isinstance(v, (tuple, list)):
            stack.extend(v)
        elif isinstance(v, dict):
            stack.extend(v.values())
        elif hasattr(v, "__dict__") and not isinstance(v, type):
            # an object's own arrays, not the objects it refers to (a mesh's material's textures)
            stack.extend(a for a in vars(v).values() if isinstance(a, np.ndarray))
    return total


class BoundedCache:
    """A least-recently-used table of at most `max_items` entries and about `max_bytes` bytes
    of arrays (an entry larger than the bound alone is not kept)."""

    def __init__(self, name: str, max_items: int, max_bytes: int = 1 << 30):
        self.name = name
        self.max_items = max_items
        self.max_bytes = max_bytes
        self._entries: OrderedDict = OrderedDict()  # key -> (value, weak refs to owners, nbytes)
        self._bytes = 0
        _ALL.append(self)

    def get(self, key, default=None):
        """The value cached for `key` (now the most recently used), or `default`."""
        entry = self._entries.get(key)
        if entry is None:
            return default
        self._entries.move_to_end(key)
        return entry[0]

    def put(self, key, value, owners=()):
        """Cache `value` for `key`; `owners`: the objects whose id() the key holds (None items are
        skipped): the entry goes when one of them is collected. Returns value."""
        self._drop(key)
        size = _nbytes(value)
        if size > self.max_bytes:
            return value
        token = object()  # this entry, as the callbacks see it (the key may be cached again later)

        def gone(_ref, key=key, token=token, table=weakref.ref(self)):
            cache = table()
            if cache is not None and key in cache._entries and cache._entries[key][1][0] is token:
                cache._drop(key)

        refs = (token,) + tuple(weakref.ref(o, gone) for o in owners if o is not None)
        self._entries[key] = (value, refs, size)
        self._bytes += size
        while len(self._entries) > self.max_items or self._bytes > self.max_bytes:
            _, (_, _, dropped) = self._entries.popitem(last=False)
            self._bytes -= dropped
        return value

    def _drop(self, key) -> None:
        old = self._entries.pop(key, None)
        if old is not None:
            self._bytes -= old[2]

    def clear(self) -> None:
        self._entries.clear()
        self._bytes = 0

    def __len__(self) -> int:
        return len(self._entries)

    @property
    def nbytes(self) -> int:
        return self._bytes


def clear_caches() -> None:
    """Empty every cache of the renderer (decoded images, geometry, tangents, displaced meshes,
    packed textures). Compiled kernels stay; so do the pyramids of textures still in use."""
    for cache in _ALL:
        cache.clear()


def cache_sizes() -> dict:
    """{cache name: (entries, bytes of arrays)} for every cache of the renderer."""
    return {cache.name: (len(cache), cache.nbytes) for cache in _ALL}
