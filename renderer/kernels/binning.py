"""Bin stage: sort sub-triangles into screen tiles by their pixel bounding boxes, in two
parallel passes (count, fill) over contiguous chunks of sub-triangles.

Each chunk writes only its own row of counts and its own ranges of the bins, so no two threads
write one location, whichever thread takes the chunk from the shared counter
(kernels.work_queue); and every tile lists its triangles in drawing order (the chunks are
contiguous and laid out chunk by chunk) -- the z-test's tie rule and the painter's algorithm
depend on that order.
"""

from .jit import kernel
from .work_queue import next_unit


@kernel(nogil=True, parallel="passes")
def count_tiles(worker, counter, bbox, tile_size, tiles_x, n_chunks, counts):
    """Run by several workers at once (worker: the worker's number, counter: the (1,) int64
    work queue they share, zero at the start; renderer/tile_threads.py). bbox (k, 4) int32 from setup; counts (n_chunks, n_tiles) int32, zeroed, output."""
    k = bbox.shape[0]
    while True:
        chunk = next_unit(counter)
        if chunk >= n_chunks:
            break
        for s in range(chunk * k // n_chunks, (chunk + 1) * k // n_chunks):
            if bbox[s, 0] > bbox[s, 1] or bbox[s, 2] > bbox[s, 3]:
                continue
            for ty in range(bbox[s, 2] // tile_size, bbox[s, 3] // tile_size + 1):
                for tx in range(bbox[s, 0] // tile_size, bbox[s, 1] // tile_size + 1):
                    counts[chunk, ty * tiles_x + tx] += 1


@kernel(nogil=True, parallel="passes")
def fill_tiles(worker, counter, bbox, tile_size, tiles_x, n_chunks, offsets, bins):
    """Workers as in count_tiles. offsets (n_chunks, n_tiles) int64: where chunk c starts writing in tile t's range of
    bins (an exclusive prefix sum of counts, tile-major). bins (total,) int32 output: sub-triangle
    indices. offsets is advanced in place."""
    k = bbox.shape[0]
    while True:
        chunk = next_unit(counter)
        if chunk >= n_chunks:
            break
        for s in range(chunk * k // n_chunks, (chunk + 1) * k // n_chunks):
            if bbox[s, 0] > bbox[s, 1] or bbox[s, 2] > bbox[s, 3]:
                continue
            for ty in range(bbox[s, 2] // tile_size, bbox[s, 3] // tile_size + 1):
                for tx in range(bbox[s, 0] // tile_size, bbox[s, 1] // tile_size + 1):
                    t = ty * tiles_x + tx
                    bins[offsets[chunk, t]] = s
                    offsets[chunk, t] += 1
