"""The worker kernels run side by side in Python threads (renderer/tile_threads.py), so none of
them may hold a Numba parallel region: two threads launching parallel regions at once would
share Numba's thread pool, which its work-queue layer does not allow. They are compiled with
Numba's parallel pipeline and every parallel transformation off (renderer/kernels/jit.py);
this checks that no loop or array expression became a parallel region anyway.

A kernel loaded from the on-disk cache carries no compile metadata, so the smallest is compiled
afresh here (uncached), and the others are checked to share its pipeline options."""
import numba as nb
import numpy as np
import pytest

import renderer as rd
from renderer.kernels import binning, clip, setup, variants, vertex
from renderer.kernels.layout import AOV_DEPTH, ENV_BACKGROUND, SHADE_FLAT, SHADE_GOURAUD
from renderer.kernels.tiles import run_render_tiles
from renderer.warmup import _scene


def _parallel_regions(kernel) -> int:
    options = {k: v for k, v in kernel.targetoptions.items() if k != "nopython"}
    fresh = nb.njit(**options)(kernel.py_func)
    regions = 0
    for sig in kernel.signatures:
        fresh.compile(sig)
        diagnostics = fresh.get_metadata(sig)["parfor_diagnostics"]
        regions += len(diagnostics.initial_parfors)
    return regions


def _pipeline(kernel) -> tuple:
    """What decides whether Numba's parallel pipeline makes a region of a kernel's code."""
    passes = kernel.targetoptions["parallel"]
    return tuple((name, getattr(passes, name)) for name in passes.__slots__)


def test_worker_kernels_hold_no_parallel_region():
    scene, camera = _scene()
    frame = rd.render(scene, camera, 24, 16, aovs=())
    assert frame.stats["variant"] == "phong"
    workers = [vertex.project_vertices, clip.count_subtriangles, clip.fill_subtriangles,
               setup.setup_triangles, binning.count_tiles, binning.fill_tiles]
    for kernel in workers:
        assert kernel.targetoptions["nogil"], kernel
        assert kernel.targetoptions["parallel"].enabled, kernel
        assert kernel.signatures, kernel
        # One pipeline for all: the same options make the same (no) regions of loops and
        # array expressions; the smallest kernel is compiled afresh (uncached) to see them.
        assert _pipeline(kernel) == _pipeline(vertex.project_vertices), kernel
    assert _parallel_regions(vertex.project_vertices) == 0
    # The tile kernel and everything it calls are compiled by Numba's plain pipeline, which
    # has no parallel regions at all.
    tiles = variants.tile_kernel(variants.Features())
    assert tiles.signatures and not tiles.targetoptions.get("parallel")
    assert tiles.targetoptions["nogil"]


def test_a_prange_would_be_seen():
    """The check above can fail: the same options with prange switched on make a region."""
    from numba.core.cpu_options import ParallelOptions

    options = {k: v for k, v in vertex.project_vertices.targetoptions.items() if k != "nopython"}
    passes = options["parallel"]
    assert isinstance(passes, ParallelOptions) and not (passes.prange or passes.numpy)
    options["parallel"] = ParallelOptions({name: getattr(passes, name) for name in
                                           ParallelOptions.__slots__ if name != "enabled"})
    options["parallel"].prange = True

    def with_prange(out):
        for i in nb.prange(out.shape[0]):
            out[i] = i

    import numpy as np

    fresh = nb.njit(**options)(with_prange)
    fresh(np.zeros(4))
    sig = fresh.signatures[0]
    assert len(fresh.get_metadata(sig)["parfor_diagnostics"].initial_parfors) == 1


def test_a_tile_kernel_runs_from_python_only_through_its_entry():
    """Tile kernels are compiled without Numba's Python wrapper (renderer/kernels/jit.py,
    kernel's entry): called directly they would jump into code that does not exist, so the
    call is refused with an error, and the frame runs them through their entry."""
    tiles = variants.tile_kernel(variants.Features())
    with pytest.raises(TypeError, match="no Python entry"):
        tiles(0, np.zeros(1, np.int64))
    assert tiles.entry is run_render_tiles


def test_a_kernel_passed_by_address_is_the_same_kernel():
    """jit.KernelArgument hands a compiled kernel to another by its address (how the tile
    kernel reaches the raster and the light sums): the call gives what the kernel gives called
    by name, and a declared return type the kernel does not have is refused."""
    from numba import typeof
    from numba.core import types

    from renderer.kernels.jit import KernelArgument, kernel

    @kernel
    def weighted(values, weight):
        total = 0.0
        for v in values:
            total += weight * v
        return total

    @kernel
    def by_address(function, values, weight):
        return function(values, weight)

    @kernel
    def by_name(values, weight):
        return weighted(values, weight)

    values = np.linspace(-1.0, 2.0, 7)
    sig = (typeof(values), typeof(0.5))
    passed = KernelArgument(weighted, sig, types.float64).ready()
    assert by_address(passed, values, 0.5) == by_name(values, 0.5) == 0.5 * values.sum()
    with pytest.raises(TypeError, match="returns float64"):
        KernelArgument(weighted, sig, types.int64).ready()


def test_variants_that_differ_only_in_what_arrives_by_address_share_one_tile_kernel():
    """The raster and the gather arrive by address, so a tile kernel does not depend on the
    visibility, the shading frequency beyond Phong's light sums, the textures, maps, colours
    or the environment behind opaque pixels: such variants are one kernel (one name, one
    cache entry). What its own code does (AOVs, MSAA, blending, the additive and occlusion
    terms, Phong's light sums) still makes a kernel of its own."""
    F = variants.Features
    base = variants.tile_kernel(F(shading=SHADE_FLAT))
    for same in (F(shading=SHADE_GOURAUD), F(shading=SHADE_FLAT, hierarchical_z=False),
                 F(shading=SHADE_FLAT, depth_test=False),
                 F(shading=SHADE_GOURAUD, filters=1 << 4, diffuse_texture=True),
                 F(shading=SHADE_FLAT, vertex_colors=True, double_sided=True, alpha_mask=True),
                 F(shading=SHADE_FLAT, environment=ENV_BACKGROUND)):
        assert variants.tile_kernel(same) is base, same
    phong = variants.tile_kernel(F())
    assert variants.tile_kernel(F(filters=1 << 1, diffuse_texture=True, bump_map=True)) is phong
    others = [phong] + [variants.tile_kernel(F(shading=SHADE_FLAT, **kw)) for kw in (
        dict(aovs=AOV_DEPTH), dict(msaa=True), dict(alpha_blend=True), dict(emission=True),
        dict(occlusion=True, filters=1 << 1), dict(msaa=True, environment=ENV_BACKGROUND))]
    names = {kernel.py_func.__qualname__ for kernel in [base] + others}
    assert len(names) == len(others) + 1
