"""renderer.buffers: output arrays are recycled only when nobody else holds them."""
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
