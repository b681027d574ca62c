"""renderer.buffers and the flat arrays: output arrays are recycled only when nobody else holds
them, and a frame does not copy what it can share."""
import platform
import sys

import numpy as np

from renderer.buffers import OUTPUT_SETS, output, scratch


def test_output_is_recycled_only_when_free():
    a = output("t1", (4, 5), np.float32)
    first = id(a)
    del a
    b = output("t1", (4, 5), np.float32)
    assert id(b) == first                     # dropped by the caller: reused
    c = output("t1", (4, 5), np.float32)
    assert c is not b                          # b still held: a second buffer
    b[:] = 7.0
    view = b[1:]
    del b
    d = output("t1", (4, 5), np.float32)
    assert d is not c and np.all(view == 7.0)  # a view keeps its base alive
    assert output("t1", (5, 4), np.float32).shape == (5, 4)


def test_output_pool_is_bounded():
    held = [output("t2", (3,), np.float64) for _ in range(OUTPUT_SETS + 3)]
    assert len({id(h) for h in held}) == len(held)
    from renderer import buffers
    assert len(buffers._pool("output")["t2"]) == OUTPUT_SETS


def test_scratch_reuses_and_grows():
    s = scratch("t3", (10,), np.int32)
    s[:] = 1
    t = scratch("t3", (5, 2), np.int32)
    assert t.base is s.base and t.shape == (5, 2)
    u = scratch("t3", (100,), np.int32)
    assert u.size == 100 and u.dtype == np.int32
    assert u.base.size == 100 + 100 // 8  # a buffer that had to grow gets a margin


def test_first_scratch_buffer_is_exact():
    # A still scene keeps its first buffers for good, so they carry no margin.
    assert scratch("t4", (1000, 3), np.float64).base.size == 3000


def test_one_mesh_frame_uses_the_mesh_arrays_without_copies():
    """A scene of one mesh at the identity pose: the flat geometry is the mesh's own vertices
    and (int32) faces, not copies of them (330k triangles would hold both twice)."""
    import renderer as rd
    from renderer.flatten import flatten_geometry

    mesh = rd.Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], np.array([[0, 1, 2], [1, 3, 2]], np.int64))
    assert mesh.faces.dtype == np.int32 and mesh.faces.flags.owndata
    scene = rd.Scene()
    scene.add(mesh)
    geo = flatten_geometry(scene)
    # read-only views of them (every flat array is read-only, so the kernels see one type)
    assert geo.positions.base is mesh.vertices and geo.faces.base is mesh.faces
    assert not geo.positions.flags.writeable and not geo.faces.flags.writeable
    moved = rd.Scene()
    moved.add(mesh, pose=np.diag([2.0, 1.0, 1.0, 1.0]))
    assert np.array_equal(flatten_geometry(moved).positions[:, 0], 2 * mesh.vertices[:, 0])


def test_big_new_buffers_first_return_the_free_heap(monkeypatch):
    """A big buffer that has to be allocated first trims the malloc heap (on glibc); reusing a
    pooled buffer, or allocating a small one, does not."""
    from renderer import buffers

    calls = []
    monkeypatch.setattr(buffers, "_malloc_trim", lambda pad: calls.append(pad))
    scratch("t5", (buffers.TRIM_BYTES // 8,), np.float64)
    assert calls == [0]
    scratch("t5", (buffers.TRIM_BYTES // 8,), np.float64)  # reused
    scratch("t6", (16,), np.float64)                       # small
    assert calls == [0]
    held = output("t7", (buffers.TRIM_BYTES,), np.uint8)
    assert calls == [0, 0]
    if sys.platform.startswith("linux") and "glibc" in platform.libc_ver()[0]:
        assert buffers._load_malloc_trim() is not None
    del held
