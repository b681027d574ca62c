"""The memo of Numba's call typing (renderer/kernels/typing_memo.py): used only while the
renderer's kernels compile, the same answers as Numba's own typing, bounded and clearable."""
import numba
import numpy as np

from renderer.kernels import typing_memo, variants


def _blend(a, b, t):
    out = 0.0
    for i in range(a.shape[0]):
        out += min(a[i], b[i]) + t * (max(a[i], b[i]) - min(a[i], b[i]))
    return out


def test_other_numba_code_is_typed_as_numba_types_it():
    typing_memo.clear()
    numba.njit(_blend)(np.ones(3), np.zeros(3), 0.5)
    assert typing_memo.size() == 0


def test_memoised_typing_gives_numbas_own_answers():
    a, b = np.linspace(0.0, 1.0, 5), np.linspace(1.0, -1.0, 5)
    plain = numba.njit(_blend)
    expected = plain(a, b, 0.25)
    typing_memo.clear()
    with typing_memo.memoised_typing():
        first = numba.njit(_blend)
        first.compile(plain.signatures[0])
    filled = typing_memo.size()
    assert filled > 0
    with typing_memo.memoised_typing():  # a second kernel of the same calls finds them all
        second = numba.njit(_blend)
        second.compile(plain.signatures[0])
    assert typing_memo.size() == filled
    for kernel in (first, second):
        assert kernel(a, b, 0.25) == expected
        assert (kernel.overloads[plain.signatures[0]].type_annotation.typemap.keys()
                == plain.overloads[plain.signatures[0]].type_annotation.typemap.keys())


def test_the_memo_is_bounded_and_cleared_with_the_variants(monkeypatch):
    monkeypatch.setattr(typing_memo, "MAX_ENTRIES", 3)
    typing_memo.clear()
    with typing_memo.memoised_typing():
        numba.njit(_blend).compile((numba.float64[:], numba.float64[:], numba.float64))
    assert 0 < typing_memo.size() <= 3
    variants.clear_variants()
    assert typing_memo.size() == 0
