"""Compiling the tile kernel ahead in a child process (renderer/compile_ahead.py): the frame
predicts the tile kernel's signature from stand-ins before its stages make the real arrays, so
the prediction must match the call exactly, or the child's work is wasted; and the child's
failure must leave the frame as it was."""
import pickle

import pytest

import renderer as rd
from renderer import compile_ahead
from renderer.kernels import jit, variants
from renderer.warmup import _scene

# Feature sets whose kernel variants other tests compile too (the command line's, the library's
# default AOVs): each case checks the prediction without a compile of its own.
CASES = (
    ({"texture": True}, {"aovs": ()}),
    ({}, {}),
    ({}, {"shading": "gouraud"}),
    ({}, {"shading": "flat"}),
    ({"texture": True}, {"aovs": (), "msaa": 4}),
    ({"texture": True}, {"aovs": (), "quality": "reference", "ssaa": 2}),
)


@pytest.mark.parametrize("scene_kw, render_kw", CASES)
def test_predicted_signature_is_the_calls(monkeypatch, scene_kw, render_kw):
    predicted = []

    def record(kernel, features, sig, tile_args=None):
        predicted.append((kernel, sig))
        return None

    monkeypatch.setattr(compile_ahead, "start", record)
    # as on a cold cache, where the frame has per-triangle kernels to compile meanwhile
    monkeypatch.setattr(compile_ahead, "has_own_work", lambda kernel, args: True)
    scene, camera = _scene(**scene_kw)
    rd.render(scene, camera, 24, 16, **render_kw)
    assert predicted
    for kernel, sig in predicted:
        assert sig is not None
        assert sig in kernel.overloads, (sig, list(kernel.overloads))


def test_failed_child_is_waited_for_and_harmless(monkeypatch, tmp_path):
    from numba.core import types

    fake = tmp_path / "python-that-fails"
    fake.write_text("#!/bin/sh\ncat > /dev/null\nexit 1\n")  # reads its task, then fails
    fake.chmod(0o755)
    monkeypatch.setattr(compile_ahead.sys, "executable", str(fake))
    monkeypatch.setattr(compile_ahead, "_cores", lambda: 2)
    if jit.cache_folder() is None:
        pytest.skip("no writable kernel cache here")
    compile_ahead.finish(compile_ahead._child)  # one child at a time: an earlier frame's first
    kernel = variants.tile_kernel(variants.Features())
    child = compile_ahead.start(kernel, variants.Features(), (types.int64,))  # never cached
    assert child is not None
    compile_ahead.finish(child)
    assert child.returncode == 1
    scene, camera = _scene(texture=True)
    assert rd.render(scene, camera, 24, 16, aovs=()).stats["variant"] == "phong+trilinear"


def test_no_child_when_the_frame_has_nothing_to_compile_meanwhile(monkeypatch):
    calls = []
    monkeypatch.setattr(compile_ahead, "start", lambda *a: calls.append(a))
    scene, camera = _scene(texture=True)
    rd.render(scene, camera, 24, 16, aovs=())  # the per-triangle kernels are ready after this
    calls.clear()
    rd.render(scene, camera, 24, 16, aovs=("depth",))  # another variant
    assert calls == []


def test_child_that_ends_before_reading_its_task_is_reaped(monkeypatch, tmp_path):
    from numba.core import types

    if jit.cache_folder() is None:
        pytest.skip("no writable kernel cache here")
    fake = tmp_path / "python-that-ends"
    fake.write_text("#!/bin/sh\nexit 3\n")
    fake.chmod(0o755)
    monkeypatch.setattr(compile_ahead.sys, "executable", str(fake))
    monkeypatch.setattr(compile_ahead, "_cores", lambda: 2)
    big = (types.int64,) * 2  # a payload the pipe cannot take before the child has ended
    monkeypatch.setattr(compile_ahead.pickle, "dumps", lambda obj: b"x" * (1 << 20))
    compile_ahead.finish(compile_ahead._child)
    child = compile_ahead.start(variants.tile_kernel(variants.Features()), variants.Features(), big)
    assert child is None  # the frame compiles in-process


def _callee_types(kernel, sig=None) -> dict:
    """{callee dispatcher: {argument types}} of the calls in `kernel`, typed afresh (uncached:
    a kernel loaded from the cache has no typing to read) for `sig` (default: its first
    signature)."""
    import numba as nb
    from numba.core import types

    options = {k: v for k, v in kernel.targetoptions.items() if k != "nopython"}
    fresh = nb.njit(**options)(kernel.py_func)
    sig = kernel.signatures[0] if sig is None else sig
    fresh.compile(sig)
    annotation = fresh.overloads[sig].type_annotation
    found = {}
    for expr, call in annotation.calltypes.items():
        if getattr(expr, "op", None) != "call":
            continue
        callee = annotation.typemap.get(expr.func.name)
        if isinstance(callee, types.Dispatcher):
            found.setdefault(callee.dispatcher, set()).add(tuple(call.args))
    return found


@pytest.mark.parametrize("scene_kw, render_kw", [
    CASES[0], CASES[2],
    # The command line's --filter variants (tests/test_cli.py), whose gather inlines the
    # sampler.
    ({"texture": True}, {"aovs": (), "texture_filter": "anisotropic"}),
    ({"texture": True}, {"aovs": (), "texture_filter": "ewa"})])
def test_the_callees_compiled_meanwhile_have_the_tile_kernels_types(monkeypatch, scene_kw,
                                                                     render_kw):
    """While a child compiles its share of the tile kernel's callees (the gather and the light
    sums: compile_ahead.child_share) and then the tile kernel, the frame compiles, before its
    per-triangle kernels, the other share (the raster and the combine: frame_share), for the
    types the tile kernel will call them with: any other types would be a second, wasted
    compile. The calls are read from the tile kernel's own typing."""
    from renderer.kernel_calls import CompileLog

    helped = []
    order = []
    shares = {}
    monkeypatch.setattr(compile_ahead, "has_own_work", lambda kernel, args: True)

    def start(kernel, features, sig, tile_args):
        shares["child"] = compile_ahead.child_share(features, tile_args)
        shares["features"] = features
        return Ended()  # a child that did its share: the frame has nothing to help with

    monkeypatch.setattr(compile_ahead, "start", start)
    monkeypatch.setattr(compile_ahead, "finish", lambda child: None)
    monkeypatch.setattr(CompileLog, "compile_for", lambda self, kernel, label, sig: (
        helped.append((kernel, label, sig)), order.append(label)))
    real_prepare = CompileLog.prepare

    def prepare(self, kernel, label, args):
        order.append(label)
        return real_prepare(self, kernel, label, args)

    monkeypatch.setattr(CompileLog, "prepare", prepare)
    scene, camera = _scene(**scene_kw)
    frame = rd.render(scene, camera, 24, 16, **render_kw)
    labels = [label for _, label, _ in helped]
    shading = render_kw.get("shading", "phong")
    assert labels == ["raster", "combine"]
    assert order[:len(labels) + 1] == labels + ["vertex"]  # all before the frame's own kernels
    assert [label for _, label, _ in shares["child"]] == (
        ["gather"] + (["light sums"] if shading == "phong" else []) + ["raster and shade (entry)"])
    assert frame.stats["variant"] == shares["features"].describe()
    tiles = variants.tile_kernel(shares["features"])
    calls = _callee_types(tiles)
    # The raster, the gather and the light sums arrive by address (tiles.tile_stages), in its
    # last argument.
    by_address = {tuple(t.signature.args) for t in tiles.signatures[0][-1].types}
    *callees, (entry, _, entry_sig) = shares["child"]
    for kernel, label, sig in helped + callees:
        if label in ("raster", "gather", "light sums"):
            assert tuple(sig) in by_address, (label, sig, by_address)
        else:
            assert calls.get(kernel) == {tuple(sig)}, (label, sig, calls.get(kernel))
    # The entry through which Python runs the tile kernel, for the types the frame ran it with.
    assert entry is tiles.entry and entry_sig == jit.entry_signature(tiles.signatures[0])
    assert entry_sig in entry.overloads
    # The child, given the labels and types only (pickled), finds the same kernels again.
    task = [(label, sig) for _, label, sig in shares["child"]]
    assert pickle.loads(pickle.dumps(task)) == task
    for kernel, label, _ in shares["child"]:
        assert compile_ahead._share_kernel(shares["features"], label) is kernel


class Ended:
    """A stand-in of a child process that has ended."""

    def poll(self):
        return 0


def test_the_frame_helps_from_the_end_of_the_childs_share_while_it_runs():
    """Once its own kernels are done, the frame compiles the child's share from the last
    kernel back (the child works from the first), and stops helping when the child has ended
    (then it compiles what is missing itself, as without a child)."""
    features = variants.Features(filters=1 << 4, diffuse_texture=True)
    scene, camera = _scene(texture=True)
    captured = {}

    def start(kernel, features, sig, tile_args):
        captured["tile_args"] = tile_args
        return None

    import unittest.mock as mock
    with mock.patch.object(compile_ahead, "start", start), \
            mock.patch.object(compile_ahead, "has_own_work", lambda kernel, args: True):
        rd.render(scene, camera, 8, 8, aovs=())
    share = compile_ahead.child_share(features, captured["tile_args"])

    class Running:
        def poll(self):
            return None

    helped = list(compile_ahead.help_child(Running(), features, captured["tile_args"]))
    assert [label for _, label, _ in helped] == [label for _, label, _ in reversed(share)]
    assert [sig for _, _, sig in helped] == [sig for _, _, sig in reversed(share)]
    assert list(compile_ahead.help_child(Ended(), features, captured["tile_args"])) == []
