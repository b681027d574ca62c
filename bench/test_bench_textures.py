"""pytest-benchmark: ms per frame of every texture filter at 1920x1080 on the grazing
checkerboard and on textured Spot (`python -m pytest bench/test_bench_textures.py`).

The error of each filter against the supersampled truth, and llvmpipe beside it, are in
bench/results/textures.md (bench/textures.py).
"""
import numba
import pytest

import renderer as rd
from scenes import SCENES

WIDTH, HEIGHT = 1920, 1080
FILTERS = ("nearest", "bilinear", "bicubic", "trilinear", "anisotropic", "ewa")


@pytest.fixture(scope="module", params=["grazing", "spot"])
def scene_camera(request):
    scene, camera = SCENES[request.param]()
    return request.param, scene, camera


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2,  # render() refuses more than Numba has
                    reason="measured at 2 threads; Numba has 1")
@pytest.mark.parametrize("texture_filter", FILTERS)
def test_filter_frame_time(benchmark, scene_camera, texture_filter):
    name, scene, camera = scene_camera
    kwargs = {"texture_filter": texture_filter, "anisotropy": 16, "threads": 2}
    rd.render(scene, camera, WIDTH, HEIGHT, **kwargs)  # compile, build the pyramid
    benchmark.group = f"{name} textures"
    benchmark.extra_info.update(scene=name, filter=texture_filter, width=WIDTH, height=HEIGHT)
    frame = benchmark.pedantic(rd.render, args=(scene, camera, WIDTH, HEIGHT), kwargs=kwargs,
                               rounds=8, warmup_rounds=1)
    assert (frame.triangle_id >= 0).any()
