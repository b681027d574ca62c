"""Compile kernels ahead of time (`renderer warmup [--all]`): for container images, CI caches
and cluster workers, so that no frame waits for the compiler.

Each variant is compiled by rendering a tiny scene that uses its features, through the same
`render` as every frame, so the compiled signatures are exactly those real frames look up.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np

# (name, what the tiny scene has, render options). The first ones are what `renderer render`
# and a library frame use by default; --all adds the first use of every further feature.
DEFAULT_VARIANTS = (
    ("textured (the CLI's default)", {"texture": True}, {"aovs": ()}),
    ("untextured", {}, {"aovs": ()}),
    ("textured, with every AOV (the library's default)", {"texture": True}, {}),
    ("untextured, with every AOV", {}, {}),
)
FEATURE_VARIANTS = (
    ("flat shading", {"texture": True}, {"aovs": (), "shading": "flat"}),
    ("Gouraud shading", {"texture": True}, {"aovs": (), "shading": "gouraud"}),
    ("nearest filtering", {"texture": True}, {"aovs": (), "texture_filter": "nearest"}),
    ("bilinear filtering", {"texture": True}, {"aovs": (), "texture_filter": "bilinear"}),
    ("bicubic filtering", {"texture": True}, {"aovs": (), "texture_filter": "bicubic"}),
    ("anisotropic filtering", {"texture": True}, {"aovs": (), "texture_filter": "anisotropic"}),
    ("EWA filtering", {"texture": True}, {"aovs": (), "texture_filter": "ewa"}),
    ("normal map", {"texture": True, "normal_map": True}, {"aovs": ()}),
    ("bump map", {"texture": True, "bump_map": True}, {"aovs": ()}),
    ("environment background", {"texture": True, "environment": True}, {"aovs": ()}),
    ("environment reflections", {"texture": True, "environment": True, "reflective": True},
     {"aovs": ()}),
    ("msaa", {"texture": True}, {"aovs": (), "msaa": 4}),
    ("ssaa", {"texture": True}, {"aovs": (), "ssaa": 2}),
    ("ssaa, tent filter", {"texture": True}, {"aovs": (), "ssaa": 2, "ssaa_filter": "tent"}),
    ("painter's algorithm", {"texture": True}, {"aovs": (), "visibility": "painter"}),
    ("alpha mask (cut-outs)", {"texture": True, "alpha": "mask"}, {"aovs": ()}),
    ("alpha blend", {"texture": True, "alpha": "blend"}, {"aovs": ()}),
    ("quality='reference'", {"texture": True}, {"quality": "reference", "ssaa": 2}),
)


def _scene(texture=False, normal_map=False, bump_map=False, environment=False, reflective=False,
           alpha="opaque"):
    """A lit, textured quad with the asked-for features (a few triangles: compiling is the work);
    alpha "mask" gives its texture an alpha channel that cuts it, "blend" makes it half
    transparent."""
    import renderer as rd

    rng = np.random.default_rng(0)
    vertices = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float64)
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    uvs = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float64)
    material = rd.Material(diffuse=(0.8, 0.7, 0.6), specular=(0.3, 0.3, 0.3), shininess=20)
    if texture:
        channels = 4 if alpha == "mask" else 3
        material.diffuse_texture = rd.Texture(rng.integers(0, 256, (16, 16, channels), dtype=np.uint8))
    material.alpha_mode = alpha
    if alpha == "blend":
        material.alpha = 0.5
    if normal_map:
        normal = np.zeros((16, 16, 3), np.float32)
        normal[..., 0] = rng.uniform(0.4, 0.6, (16, 16))
        normal[..., 1] = 0.5
        normal[..., 2] = 1.0
        material.normal_texture = rd.Texture(normal, colorspace="linear")
    if bump_map:
        material.bump_texture = rd.Texture(rng.random((16, 16)).astype(np.float32), colorspace="linear")
    if reflective:
        material.reflectivity = 0.5
    scene = rd.Scene()
    scene.add(rd.Mesh(vertices, faces, uvs=uvs if texture or normal_map or bump_map else None,
                      material=material))
    scene.add(rd.PointLight(position=(0, 0, 3), intensity=(5, 5, 5)))
    if environment:
        scene.environment = rd.Environment(rng.random((8, 16, 3)).astype(np.float32))
    camera = rd.Camera.look_at(eye=(0.3, 0.2, 3), target=(0, 0, 0), up=(0, 1, 0),
                               yfov=math.radians(45), znear=0.1, zfar=10)
    return scene, camera


def warmup(all_features: bool = False, progress: bool = True) -> list:
    """Compile (or load from the cache) the kernels of the default variants, and with
    all_features those of every feature's first use. Returns [(name, variant, compile seconds,
    cache-load seconds)], and with progress prints a bar and one line per variant to stderr."""
    from . import kernel_calls
    from .render import render

    quiet = kernel_calls.QUIET
    kernel_calls.QUIET = True  # one line per variant here, not one per kernel
    try:
        return _warm(render, all_features, progress)
    finally:
        kernel_calls.QUIET = quiet


def _warm(render, all_features: bool, progress: bool) -> list:
    variants = DEFAULT_VARIANTS + (FEATURE_VARIANTS if all_features else ())
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(variants), desc="renderer: warmup", file=sys.stderr, leave=False,
                   disable=not sys.stderr.isatty())
    done = []
    for name, scene_kw, render_kw in variants:
        if bar is not None:
            bar.set_postfix_str(name)
        scene, camera = _scene(**scene_kw)
        start = time.perf_counter()
        frame = render(scene, camera, 32, 32, **render_kw)
        seconds = time.perf_counter() - start
        compiled = frame.stats.get("compile", 0.0)
        loaded = frame.stats.get("cache_load", 0.0)
        done.append((name, frame.stats.get("variant", ""), compiled, loaded, seconds))
        if bar is not None:
            bar.update(1)
        if progress:
            what = (f"compiled in {compiled:.1f} s" if compiled > 0.0 else
                    f"cached, loaded in {loaded:.2f} s" if loaded > 0.0 else "ready")
            print(f"renderer: warmup: {name:<48} [{frame.stats.get('variant', '')}] {what}",
                  file=sys.stderr, flush=True)
    if bar is not None:
        bar.close()
    return done
