"""pytest-benchmark: ms per frame after warm-up, 1920x1080, Phong (`python -m pytest bench/`).

Compile time is excluded by a warm-up render before timing; bench/core_figures.py reports compile
time, cached start-up and the error against the reference beside these times.
"""
import numba
import pytest

import renderer as rd
from scenes import SCENES

WIDTH, HEIGHT = 1920, 1080


CORE_SCENES = ("spot", "sphere20k", "sphere330k")  # the textured spheres: test_bench_vs_llvmpipe


@pytest.fixture(scope="module", params=CORE_SCENES)
def scene_camera(request):
    scene, camera = SCENES[request.param]()
    rd.render(scene, camera, WIDTH, HEIGHT)  # compile and fill the caches
    return request.param, scene, camera


@pytest.mark.parametrize("aovs", [(), ("depth", "normal", "triangle_id")], ids=["colour", "all-aovs"])
# 2 threads only where Numba has them: render() refuses more (a 1-core machine).
@pytest.mark.parametrize("threads", [1, pytest.param(2, marks=pytest.mark.skipif(
    numba.config.NUMBA_NUM_THREADS < 2, reason="Numba has 1 thread"))])
def test_frame_time(benchmark, scene_camera, threads, aovs):
    name, scene, camera = scene_camera
    benchmark.group = name
    benchmark.extra_info.update(scene=name, threads=threads, width=WIDTH, height=HEIGHT,
                                aovs=",".join(aovs) or "colour only")
    frame = benchmark.pedantic(rd.render, args=(scene, camera, WIDTH, HEIGHT),
                               kwargs={"shading": "phong", "threads": threads, "aovs": aovs},
                               rounds=10, warmup_rounds=2)
    assert (frame.color != frame.color[0, 0]).any()  # something was drawn over the background
