"""kernels.binning (count_tiles / fill_tiles) against a plain numpy reference of which tiles
each bounding box overlaps; every tile must list its sub-triangles in ascending index (drawing
order) whatever the number of chunks.
"""
import numpy as np
import pytest

from renderer.kernels import binning
from renderer.tile_threads import run_workers  # the kernels run as worker threads


def run_binning(bbox, tile_size, width, height, n_chunks):
    """The two passes with the prefix sums a driver computes: returns (counts, tile_start, bins)."""
    bbox = np.ascontiguousarray(bbox, np.int32)
    tiles_x = (width + tile_size - 1) // tile_size
    tiles_y = (height + tile_size - 1) // tile_size
    n_tiles = tiles_x * tiles_y
    counts = np.zeros((n_chunks, n_tiles), np.int32)
    run_workers(binning.count_tiles, 2, bbox, tile_size, tiles_x, n_chunks, counts)
    per_tile = counts.sum(axis=0, dtype=np.int64)
    tile_start = np.zeros(n_tiles + 1, np.int64)
    np.cumsum(per_tile, out=tile_start[1:])
    # Chunk c of tile t starts after tile t's earlier tiles and after chunks 0..c-1 of tile t.
    offsets = np.empty((n_chunks, n_tiles), np.int64)
    for t in range(n_tiles):
        acc = tile_start[t]
        for c in range(n_chunks):
            offsets[c, t] = acc
            acc += counts[c, t]
    start_copy = offsets.copy()
    bins = np.full(int(tile_start[-1]), -1, np.int32)
    run_workers(binning.fill_tiles, 2, bbox, tile_size, tiles_x, n_chunks, offsets, bins)
    # Each chunk's offset was advanced by exactly its count.
    np.testing.assert_array_equal(offsets - start_copy, counts)
    return counts, tile_start, bins


def reference_bins(bbox, tile_size, width, height):
    """For every tile (row-major), the ascending list of boxes that overlap it."""
    tiles_x = (width + tile_size - 1) // tile_size
    tiles_y = (height + tile_size - 1) // tile_size
    out = []
    for ty in range(tiles_y):
        for tx in range(tiles_x):
            tx0, tx1 = tx * tile_size, (tx + 1) * tile_size - 1
            ty0, ty1 = ty * tile_size, (ty + 1) * tile_size - 1
            hits = [s for s, (x0, x1, y0, y1) in enumerate(bbox)
                    if x0 <= x1 and y0 <= y1 and x0 <= tx1 and x1 >= tx0 and y0 <= ty1 and y1 >= ty0]
            out.append(hits)
    return out


def random_bboxes(rng, k, width, height):
    """Clamped boxes as setup writes them: some empty (x0 > x1 or y0 > y1), some on tile edges."""
    x0 = rng.integers(0, width, k)
    y0 = rng.integers(0, height, k)
    x1 = np.minimum(x0 + rng.geometric(0.05, k) - 1, width - 1)
    y1 = np.minimum(y0 + rng.geometric(0.05, k) - 1, height - 1)
    bbox = np.stack([x0, x1, y0, y1], axis=1)
    empty = rng.random(k) < 0.15
    bbox[empty & (rng.random(k) < 0.5)] = (1, 0, 1, 0)
    only_y = empty & ~np.all(bbox == (1, 0, 1, 0), axis=1)
    bbox[only_y, 3] = bbox[only_y, 2] - 1          # empty in y only
    return bbox


@pytest.mark.parametrize("tile_size, width, height", [(16, 100, 70), (64, 130, 64), (7, 50, 29)])
def test_bins_match_reference(tile_size, width, height):
    rng = np.random.default_rng(tile_size)
    k = 500
    bbox = random_bboxes(rng, k, width, height)
    # Boxes that end / start exactly on tile boundaries.
    # (Boxes must lie on the screen, as setup clamps them: the kernel does not bounds-check.)
    edge = min(tile_size, height - 1)
    bbox[:20] = [(tile_size - 1, tile_size - 1, 0, edge - 1), (tile_size, tile_size, edge, edge)] * 10
    bbox[20] = (0, width - 1, 0, height - 1)   # the whole screen
    ref = reference_bins(bbox, tile_size, width, height)
    for n_chunks in (1, 3, 8, k):
        counts, tile_start, bins = run_binning(bbox, tile_size, width, height, n_chunks)
        np.testing.assert_array_equal(np.diff(tile_start), [len(r) for r in ref])
        for t, r in enumerate(ref):
            got = bins[tile_start[t]:tile_start[t + 1]].tolist()
            assert got == r, f"tile {t}, {n_chunks} chunks"
        # Per-chunk counts: chunk c covers the contiguous range [c k / n, (c + 1) k / n).
        for c in range(n_chunks):
            lo, hi = c * k // n_chunks, (c + 1) * k // n_chunks
            expected = np.array([sum(lo <= s < hi for s in r) for r in ref])
            np.testing.assert_array_equal(counts[c], expected)


def test_chunk_counts_give_identical_bins():
    rng = np.random.default_rng(9)
    width, height, tile_size = 128, 96, 32
    bbox = random_bboxes(rng, 3000, width, height)
    results = [run_binning(bbox, tile_size, width, height, n)[1:] for n in (1, 3, 8, 13)]
    for tile_start, bins in results[1:]:
        np.testing.assert_array_equal(tile_start, results[0][0])
        np.testing.assert_array_equal(bins, results[0][1])
    # Ascending within each tile (the painter's algorithm and the z-test tie rule rely on it).
    tile_start, bins = results[0]
    for t in range(len(tile_start) - 1):
        seg = bins[tile_start[t]:tile_start[t + 1]]
        assert np.all(np.diff(seg) > 0)


def test_single_tile_and_no_boxes():
    bbox = np.array([(0, 9, 0, 9), (3, 3, 5, 5), (1, 0, 1, 0)], np.int32)
    counts, tile_start, bins = run_binning(bbox, 64, 10, 10, 1)
    assert tile_start.tolist() == [0, 2]
    assert bins.tolist() == [0, 1]
    counts, tile_start, bins = run_binning(np.zeros((0, 4), np.int32), 16, 40, 40, 1)
    assert tile_start.tolist() == [0] * 10 and len(bins) == 0
