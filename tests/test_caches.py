"""The renderer's caches (renderer/caches.py): bounded, cleared by rd.clear_caches(), and never
stored on the user's objects."""
from __future__ import annotations

import numpy as np

import renderer as rd
from renderer.caches import BoundedCache


def test_bound_on_entries_and_bytes():
    cache = BoundedCache("test entries", max_items=3, max_bytes=1000)
    for k in range(5):
        cache.put(k, np.zeros(10, np.uint8))
    assert len(cache) == 3 and cache.get(0) is None and cache.get(4) is not None
    cache.get(2)  # now the most recent: 3 goes first
    cache.put(5, np.zeros(10, np.uint8))
    assert cache.get(3) is None and cache.get(2) is not None
    cache.put("big", np.zeros(600, np.uint8))
    cache.put("bigger", np.zeros(600, np.uint8))  # 1200 bytes: "big" goes
    assert cache.get("big") is None and cache.nbytes <= 1000
    cache.put("huge", np.zeros(2000, np.uint8))  # larger than the bound alone: not kept
    assert cache.get("huge") is None
    rd.clear_caches()
    assert len(cache) == 0 and cache.nbytes == 0


def test_views_count_their_memory_once():
    cache = BoundedCache("test views", max_items=10, max_bytes=10_000)
    a = np.zeros(1000, np.uint8)
    cache.put("k", (a, a[:10], a.reshape(10, 100)))
    assert cache.nbytes == 1000


def test_rendering_stores_nothing_on_user_objects():
    tex = rd.Texture(np.random.default_rng(0).random((8, 8, 3)).astype(np.float32), colorspace="linear")
    mat = rd.Material(diffuse_texture=tex, normal_texture=rd.Texture(
        np.random.default_rng(1).random((8, 8, 3)).astype(np.float32), colorspace="linear"))
    v = np.array([[-1, -1, -3], [1, -1, -3], [0, 1, -3]], float)
    mesh = rd.Mesh(v, [[0, 1, 2]], uvs=[[0, 0], [1, 0], [0, 1]], material=mat)
    scene = rd.Scene(ambient=(0.1, 0.1, 0.1))
    scene.add(mesh)
    scene.add(rd.PointLight((0, 0, 0)))
    before = {name: dict(vars(obj)) for name, obj in
              (("mesh", mesh), ("scene", scene), ("material", mat), ("texture", tex))}
    rd.render(scene, rd.Camera(), 16, 16, aovs=())
    for name, obj in (("mesh", mesh), ("scene", scene), ("material", mat), ("texture", tex)):
        assert vars(obj).keys() == before[name].keys(), name
    sizes = rd.cache_sizes()
    assert sizes["world geometry"][0] >= 1 and sizes["tangents"][0] >= 1
    rd.clear_caches()
    assert all(n == 0 for n, _ in rd.cache_sizes().values())
    # and a frame after clearing is the same frame
    a = rd.render(scene, rd.Camera(), 16, 16, aovs=())
    rd.clear_caches()
    b = rd.render(scene, rd.Camera(), 16, 16, aovs=())
    np.testing.assert_array_equal(a.color, b.color)


def test_replacing_an_attribute_is_seen():
    """mesh.colors = ... after a frame: the next frame uses the new colours (the caches key on
    the arrays, not only on the mesh)."""
    v = np.array([[-1, -1, -3], [1, -1, -3], [0, 1, -3]], float)
    mesh = rd.Mesh(v, [[0, 1, 2]], material=rd.Material(ambient=(0, 0, 0), specular=(0, 0, 0)))
    scene = rd.Scene()
    scene.add(mesh)
    scene.add(rd.DirectionalLight((0, 0, -1)))
    white = rd.render(scene, rd.Camera(), 16, 16, aovs=()).color
    mesh.colors = rd.Mesh(v, [[0, 1, 2]], colors=np.tile([0.5, 0.25, 1.0], (3, 1))).colors
    tinted = rd.render(scene, rd.Camera(), 16, 16, aovs=()).color
    inside = white[..., 0] > 0
    np.testing.assert_allclose(tinted[inside], white[inside] * [0.5, 0.25, 1.0], rtol=1e-6)


def test_entries_go_with_their_objects():
    import gc
    import weakref

    cache = BoundedCache("test owners", max_items=10)
    owner = rd.Mesh(np.zeros((3, 3)), [[0, 1, 2]])
    cache.put(("k", id(owner)), np.zeros(5), owners=(owner, None))
    assert len(cache) == 1
    alive = weakref.ref(owner)
    del owner
    gc.collect()
    assert alive() is None and len(cache) == 0 and cache.nbytes == 0


def test_compiled_variants_are_bounded_and_cleared():
    """The tile kernels and the gathers they share are held in bounded tables, which
    clear_variants empties (the on-disk cache stays)."""
    from renderer.kernels import variants
    from renderer.kernels.gather import MAX_GATHERS, gather_features, make_gather_row

    assert make_gather_row.cache_info().maxsize == MAX_GATHERS
    features = variants.Features(aovs=1)
    tile = variants.tile_kernel(features)
    assert variants.tile_kernel(features) is tile
    assert make_gather_row(gather_features(features)) is make_gather_row(gather_features(
        variants.Features(aovs=4, depth_test=False)))  # AOVs and visibility share one gather
    from renderer.kernels import tiles
    from renderer.kernels.tiles import MAX_STAGES

    assert MAX_STAGES > 0
    tiles._stages["probe"] = ()  # the table of kernels handed to the tile kernels by address
    variants.clear_variants()
    assert make_gather_row.cache_info().currsize == 0 and not variants._variants
    assert not tiles._stages
    assert variants.tile_kernel(features) is not tile
