"""A frame's features decide what is compiled, not the forms its inputs come in.

Numba compiles a kernel once per argument types, and read-only arrays, int64 faces or float32
UVs are other types. If any of them reached a kernel, two scenes with the same features would
compile the same kernels twice: for users, another wait of many seconds; for this suite,
minutes. The scenes below differ in every such form; each kernel must end with one
signature. They run in a fresh process, so that kernels compiled by other tests (kernel unit
tests call them with their own arguments) do not count.
"""
import json
import os
import subprocess
import sys

SCRIPT = r"""
import json
import numpy as np
import renderer as rd

rng = np.random.default_rng(1)
n = 40
verts = rng.normal(size=(n, 3))
faces = rng.integers(0, n, size=(60, 3))
faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])]
uvs = rng.random((n, 2))
image8 = rng.integers(0, 256, size=(16, 16, 3)).astype(np.uint8)

def scene(v, f, uv, image, pose=np.eye(4), second=False):
    s = rd.Scene(ambient=(0.2, 0.2, 0.2))
    mat = rd.Material(diffuse_texture=rd.Texture(image))
    s.add(rd.Mesh(v, f, uvs=uv, material=mat), pose=pose)
    if second:
        s.add(rd.Mesh(v, f, uvs=uv, material=rd.Material(diffuse_texture=rd.Texture(image8))),
              pose=np.diag([0.5, 0.5, 0.5, 1.0]))
        s.add(rd.DirectionalLight((0, -1, 0), (1, 1, 1)))
    s.add(rd.PointLight((3, 3, 3), (30, 30, 30)))
    return s

forms = [
    scene(verts, faces, uvs, image8),
    scene(verts.astype(np.float32), faces.astype(np.int32), uvs.astype(np.float32), image8),
    scene(verts, faces.astype(np.int32), uvs, image8, pose=np.diag([-1.0, 1.0, 1.0, 1.0])),
    scene(verts, faces, uvs, rng.random((12, 20, 3)).astype(np.float32), second=True),
    scene(verts, faces, uvs, rng.integers(0, 256, size=(9, 7, 4)).astype(np.uint8)),
]
cam = rd.Camera.look_at(eye=(0, 0, 6), target=(0, 0, 0), up=(0, 1, 0))
variants = set()
for s in forms:
    frame = rd.render(s, cam, 32, 24, threads=2)
    variants.add(frame.stats["variant"])
# The kernels the driver calls. (Their callees are compiled into them, and appear as
# dispatchers of their own only when compiled in this process, not when loaded from the cache.)
from renderer.kernels import binning, clip, setup, variants as tile_variants, vertex
called = [vertex.project_vertices, clip.count_subtriangles, clip.fill_subtriangles,
          setup.setup_triangles, binning.count_tiles, binning.fill_tiles]
called += list(tile_variants._variants.values())
counts = {k.py_func.__module__ + "." + k.py_func.__qualname__: len(k.overloads) for k in called}
print(json.dumps({"variants": sorted(variants), "counts": counts}))
"""


def test_same_features_compile_once_whatever_the_input_forms():
    env = dict(os.environ, RENDERER_QUIET="1")
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["variants"] == ["phong+trilinear+aov:depth,normal,id"]
    assert result["counts"], "no kernel was seen"
    twice = {name: n for name, n in result["counts"].items() if n > 1}
    assert not twice, twice


NAMES = r"""
from renderer.kernels.gather import gather_features, make_gather_row
from renderer.kernels.texture_sample import make_sample_texture
from renderer.kernels.variants import Features, tile_kernel
for filters in (1 << 1, 1 << 4):
    features = Features(filters=filters, diffuse_texture=True)
    kernels = (make_gather_row(gather_features(features)), make_sample_texture(filters))
    print(tile_kernel(features).py_func.__qualname__, *(k.py_func.__qualname__ for k in kernels))
"""


def test_each_variant_of_a_factory_has_its_own_name_in_every_process():
    """Numba names a compiled function by its qualified name, argument types and a counter of
    its process: two variants of one factory (bilinear and anisotropic gathers) with one name
    could carry one symbol when one comes from another process's cache, and a call to one
    would reach the other. Each variant is named by what it closes over, alike in every
    process, so that its cached code is found again. (The tile kernel reaches the gather by
    address: the two features share one tile kernel, and so one name.)"""
    runs = [subprocess.run([sys.executable, "-c", NAMES], capture_output=True, text=True,
                           timeout=300, env={**os.environ, "RENDERER_QUIET": "1"})
            for _ in range(2)]
    assert all(r.returncode == 0 for r in runs), [r.stderr for r in runs]
    assert runs[0].stdout == runs[1].stdout
    (tile_b, *bilinear), (tile_a, *anisotropic) = (line.split()
                                                   for line in runs[0].stdout.splitlines())
    assert tile_b == tile_a
    for a, b in zip(bilinear, anisotropic):
        assert a != b and a.rsplit("_", 1)[0] == b.rsplit("_", 1)[0]
