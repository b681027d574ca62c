"""pytest-benchmark: ms per frame of ours and of Mesa llvmpipe on the cases of bench/vs_llvmpipe.py
(the 20k and 330k textured spheres and textured Spot at 1920x1080, Spot at 700x700), Phong,
trilinear, 2 threads, colour only (`python -m pytest bench/test_bench_vs_llvmpipe.py`).

The errors against our reference, the 1-thread times, the stage breakdown and the peak memory
are in bench/results/vs_llvmpipe.md (bench/vs_llvmpipe.py). The llvmpipe benchmarks skip when
moderngl cannot make an EGL llvmpipe context. llvmpipe reads LP_NUM_THREADS once per process, so
they run at 2 threads only if no 1-thread GLPeer came first in this pytest process (GLPeer warns).
"""
import numba
import pytest

import llvmpipe
import renderer as rd
from scenes import SCENES
from vs_llvmpipe import CASES, TEXTURE_FILTER, THREADS


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    scene_name, width, height = CASES[request.param]
    scene, camera = SCENES[scene_name]()
    return request.param, scene, camera, width, height


@pytest.fixture(scope="module")
def peers():
    """GLPeers by size, released at the end of the module."""
    ok, reason = llvmpipe.available()
    if not ok:
        pytest.skip(f"llvmpipe not available: {reason}")
    made = {}
    yield made
    for peer in made.values():
        peer.release()


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < THREADS,  # render() refuses more than Numba has
                    reason=f"measured at {THREADS} threads; Numba has {numba.config.NUMBA_NUM_THREADS}")
def test_ours_frame_time(benchmark, case):
    name, scene, camera, width, height = case
    kwargs = {"shading": "phong", "texture_filter": TEXTURE_FILTER, "threads": THREADS, "aovs": ()}
    rd.render(scene, camera, width, height, **kwargs)  # compile, build the pyramid
    benchmark.group = f"{name} vs llvmpipe"
    benchmark.extra_info.update(case=name, renderer="ours", width=width, height=height,
                                threads=THREADS)
    frame = benchmark.pedantic(rd.render, args=(scene, camera, width, height), kwargs=kwargs,
                               rounds=8, warmup_rounds=1)
    assert (frame.color != frame.color[0, 0]).any()  # something was drawn over the background


def test_llvmpipe_frame_time(benchmark, case, peers):
    name, scene, camera, width, height = case
    if (width, height) not in peers:
        peers[width, height] = llvmpipe.GLPeer(width, height, threads=THREADS)
    peer = peers[width, height]
    peer.set_scene(scene, camera, texture_filter=TEXTURE_FILTER, shading="phong")
    benchmark.group = f"{name} vs llvmpipe"
    benchmark.extra_info.update(case=name, renderer="llvmpipe", width=width, height=height,
                                threads=peer.threads, gl_renderer=peer.gl_renderer)
    image = benchmark.pedantic(peer.render, rounds=8, warmup_rounds=1)
    assert (image != image[0, 0]).any()
