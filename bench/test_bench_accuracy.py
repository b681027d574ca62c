"""pytest-benchmark: ms per frame of every (scene, mode) point of bench/accuracy.py, ours and
llvmpipe's, with each point's error against the scene's reference in its extra_info
(`python -m pytest bench/test_bench_accuracy.py`).

The size is 1920x1080, or BENCH_ACCURACY_SIZE=WxH. The references come from the cache that
bench/accuracy.py fills (~/.cache/renderer-bench); a missing one is rendered first (10-60 s per
scene at 1080p). The figure, the Pareto fronts and the "which mode to pick" summary are in
bench/results/accuracy.md (bench/accuracy.py). The llvmpipe benchmarks skip when moderngl cannot
make an EGL llvmpipe context; they cover the scenes GLPeer can draw (no normal maps, no
environments).
"""
import functools
import math
import os

import numba
import numpy as np
import pytest

import accuracy
import renderer as rd
from accuracy_scenes import ACCURACY_SCENES

# Ours and the references render at accuracy.THREADS: render() refuses more than Numba has.
pytestmark = pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < accuracy.THREADS,
                                reason=f"measured at {accuracy.THREADS} threads; Numba has "
                                       f"{numba.config.NUMBA_NUM_THREADS}")
WIDTH, HEIGHT = accuracy.parse_size(os.environ.get("BENCH_ACCURACY_SIZE", "1920x1080"))
ROUNDS = 5


@functools.lru_cache(maxsize=None)
def scene(name):
    """(scene, camera, textured) of ACCURACY_SCENES[name], built once per session."""
    built, camera = ACCURACY_SCENES[name]()
    return built, camera, accuracy.is_textured(built)


@functools.lru_cache(maxsize=None)
def truth(name):
    """The scene's reference colour at WIDTH x HEIGHT (bench/accuracy.reference)."""
    built, camera, _ = scene(name)
    return accuracy.reference(name, built, camera, WIDTH, HEIGHT)[0]


def points(modes, peer=False):
    """pytest params (scene, mode) of the distinct modes each scene draws (accuracy.select);
    with peer=True only on the scenes GLPeer can draw."""
    return [pytest.param(name, mode, id=f"{name}-{mode.name}")
            for name in ACCURACY_SCENES if not peer or accuracy.peer_can_draw(scene(name)[0])
            for mode in accuracy.select(modes, scene(name)[2])]


@functools.lru_cache(maxsize=None)
def black_rmse(name):
    """The RMSE of an all-black frame against the scene's reference: the error bound below
    which a frame shows something of the scene."""
    return accuracy.errors(np.zeros_like(truth(name)), truth(name))["rmse"]


def record(benchmark, name, mode, renderer, image):
    """Group and label the benchmark, put the point's errors in its extra_info, and check that
    the image is finite and closer to the truth than a black frame (a broken mode fails here,
    not only in the figure)."""
    err = accuracy.errors(image, truth(name))
    assert math.isfinite(err["rmse"]) and err["rmse"] < black_rmse(name)
    benchmark.group = f"accuracy {name} {WIDTH}x{HEIGHT}"
    benchmark.extra_info.update(scene=name, renderer=renderer, mode=mode.name, width=WIDTH,
                                height=HEIGHT, threads=accuracy.THREADS, **err)


@pytest.mark.parametrize("name, mode", points(accuracy.MODES))
def test_ours_frame_time(benchmark, name, mode):
    built, camera, _ = scene(name)
    kwargs = mode.kwargs()
    first = rd.render(built, camera, WIDTH, HEIGHT, **kwargs)  # compile, build the pyramids
    record(benchmark, name, mode, "ours", first.color)
    frame = benchmark.pedantic(rd.render, args=(built, camera, WIDTH, HEIGHT), kwargs=kwargs,
                               rounds=ROUNDS, warmup_rounds=0)
    assert (frame.color != frame.color[0, 0]).any()


@pytest.fixture(scope="module")
def peer():
    """One accuracy.Peer for the module (llvmpipe fixes its thread count per process)."""
    made, reason = accuracy.make_peer(WIDTH, HEIGHT)
    if made is None:
        pytest.skip(f"llvmpipe not available: {reason}")
    yield made
    made.release()


@pytest.mark.parametrize("name, mode", points(accuracy.PEER_MODES, peer=True))
def test_llvmpipe_frame_time(benchmark, peer, name, mode):
    built, camera, _ = scene(name)
    if not peer.supports(mode):
        pytest.skip(f"llvmpipe does not offer {mode.name}")
    peer.configure(built, camera, mode)
    record(benchmark, name, mode, "llvmpipe", peer.render())  # also the warm-up
    image = benchmark.pedantic(peer.render, rounds=ROUNDS, warmup_rounds=0)
    assert (image != image[0, 0]).any()
