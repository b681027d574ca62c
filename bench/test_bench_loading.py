"""pytest-benchmark: seconds spent preparing a scene (`python -m pytest bench/test_bench_loading.py`).

Times that the test suite must not assert (they depend on the machine and its load): the
displacement stage on a 256 x 256 map, its fall-back under the triangle limit, and the refusal
of textures too big to decode, as an array, as a PNG header and through an OBJ's material. Each
records the budget it is expected to stay within in extra_info["budget_s"]; the tests hold the
behaviour (tests/test_displacement.py, tests/test_texture_input.py).
"""
import math
import struct
import warnings
import zlib

import numpy as np
import pytest
import trimesh

import renderer as rd
from renderer.displacement import TessellationLimitWarning, displace
from renderer.loading import SceneLoadError, load_scene


def height_texture(values):
    """A linear data texture from a (H, W) array given with row 0 at v = 0."""
    return rd.Texture(np.asarray(values, np.float32)[::-1].copy(), colorspace="linear")


def unit_icosphere(subdivisions, texture, scale):
    """A unit icosphere with latitude-longitude UVs, displaced by `texture`."""
    ico = trimesh.creation.icosphere(subdivisions=subdivisions)
    v = np.array(ico.vertices, dtype=np.float64)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    uv = np.stack([0.5 + np.arctan2(v[:, 0], -v[:, 2]) / (2 * np.pi),
                   0.5 + np.arcsin(np.clip(v[:, 1], -1.0, 1.0)) / np.pi], axis=1)
    material = rd.Material(displacement_texture=texture, displacement_scale=scale)
    return rd.Mesh(v, ico.faces, normals=v, uvs=uv, material=material)


def _chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def absurd_png():
    """A PNG whose header claims 16000 x 16000 RGBA at 16 bits (2 GB decoded), holding one byte."""
    ihdr = struct.pack(">IIBBBBB", 16000, 16000, 16, 6, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", ihdr) + _chunk(b"IDAT", zlib.compress(b"\0"))
            + _chunk(b"IEND", b""))


def test_displace_icosphere_on_a_256_map(benchmark):
    # A fresh mesh every round: displace caches its result on the mesh.
    tex = height_texture(np.random.default_rng(3).random((256, 256)))
    target = 2 * 2 * math.pi / 256  # two texels at the equator
    benchmark.group = "loading"
    benchmark.extra_info.update(budget_s=2.0, triangles_in=1280)
    out = benchmark.pedantic(lambda mesh: displace(mesh, target_edge=target),
                             setup=lambda: ((unit_icosphere(3, tex, 0.05),), {}),
                             rounds=5, warmup_rounds=1)
    assert len(out.faces) == 20480


def test_displace_falls_back_under_the_triangle_limit(benchmark):
    tex = height_texture(np.ones((4, 4)))

    def run(mesh):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", TessellationLimitWarning)
            return displace(mesh, target_edge=1e-6, max_triangles=20_000)

    benchmark.group = "loading"
    benchmark.extra_info.update(budget_s=5.0)
    out = benchmark.pedantic(run, setup=lambda: ((unit_icosphere(3, tex, 0.25),), {}),
                             rounds=5, warmup_rounds=1)
    assert len(out.faces) == 1280 * 4


def test_huge_array_refused(benchmark):
    # A 16000 x 16000 RGBA float32 view of one texel: 4 GB if it were decoded.
    view = np.broadcast_to(np.zeros((1, 1, 4), np.float32), (16000, 16000, 4))

    def run():
        with pytest.raises(ValueError, match="1 GiB"):
            rd.Texture(view)

    benchmark.group = "loading"
    benchmark.extra_info.update(budget_s=5.0)
    benchmark.pedantic(run, rounds=5, warmup_rounds=1)


def test_absurd_png_header_refused(benchmark, tmp_path):
    path = tmp_path / "bomb.png"
    path.write_bytes(absurd_png())

    def run():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with pytest.raises(ValueError, match="exceeds"):
                rd.Texture(path)

    benchmark.group = "loading"
    benchmark.extra_info.update(budget_s=5.0)
    benchmark.pedantic(run, rounds=5, warmup_rounds=1)


def test_obj_with_an_absurd_texture_header_refused(benchmark, tmp_path):
    (tmp_path / "bomb.png").write_bytes(absurd_png())
    (tmp_path / "m.mtl").write_text("newmtl painted\nKd 0.2 0.4 0.6\nmap_Kd bomb.png\n")
    obj = tmp_path / "m.obj"
    obj.write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
                   "usemtl painted\nf 1/1 2/2 3/3\n")

    def run():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with pytest.raises(SceneLoadError, match="bomb.png"):
                load_scene(obj)

    benchmark.group = "loading"
    benchmark.extra_info.update(budget_s=5.0)
    benchmark.pedantic(run, rounds=5, warmup_rounds=1)
