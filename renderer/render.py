"""The render driver: one frame through the stages in order.

displace (renderer.displacement, meshes with a displacement map) -> flatten (renderer.flatten) -> vertex -> clip & cull -> setup -> bin -> [per-vertex or per-face
lighting for Gouraud / flat] -> raster & shade per tile -> resolve -> Frame.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from .buffers import output, scratch
from .camera import Camera
from .flatten import flatten_geometry, flatten_scene
from .frame import Frame
from .kernels.layout import M_DOUBLE_SIDED, M_EMISSION, M_UNLIT, MAP_EMISSION, MAP_OCCLUSION
from .kernels.layout import ALPHA_BLEND, ALPHA_MASK, M_ALPHA_MODE, M_UV_SETS
from .kernels.layout import (AOV_ALPHA, AOV_DEPTH, AOV_ID, AOV_NORMAL, EI_FORMAT, M_KS, SHADE_FLAT, SHADE_GOURAUD,
                             SHADE_PHONG, TI_FILTER, Bins, Environment, Geometry, Grid, Lights,
                             Materials, Target, Textures)
from .kernels.variants import Features
from .options import (AOVS, CULLS, DEFAULT_AOVS, MSAA_PATTERNS, QUALITIES, SHADINGS, SSAA_FILTERS,
                      TEXTURE_FILTERS, VISIBILITIES)
from .scene import Scene

MAX_ANISOTROPY = 64
REFERENCE_SAMPLES = 8  # k of the reference's k x k strata when ssaa is left at 1
REFERENCE_SEED = 20261213  # the strata's jitter: the same reference every time
# The fixed-point bound: the guard band (2^20 pixels beyond the screen centre) plus half a side
# of at most MAX_SIDE keeps |screen coordinates| < 2^21 pixels = 2^29 sub-pixel units, so edge
# function products stay below 2^61 in int64 (renderer/kernels/setup.py).
GUARD_BAND_PIXELS = 1 << 20
MAX_SIDE = 1 << 15
MAX_PIXELS = 1 << 28
MAX_CHUNKS = 64
# The largest tile side: a tile's per-worker scratch grows with its area, and a tile larger than
# the image only wastes it.
MAX_TILE_SIZE = 1024
MIN_CHUNK = 1024
# Below this many vertices or triangles a per-triangle pass runs on the calling thread alone:
# handing work to a second thread costs more than the pass itself (Spot's 5,856 triangles
# take a fraction of a millisecond a pass).
PARALLEL_MIN_ITEMS = 16384
DEFAULT_SIZE = 700  # width and height when neither the call nor the camera gives them


def _check_choice(name, value, choices):
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(choices)}; got {value!r}")


def _check_args(scene, camera, width, height, shading, texture_filter, anisotropy, ssaa,
                visibility, cull, threads, tile_size, scale):
    if not isinstance(scene, Scene):
        raise TypeError("scene must be a renderer.Scene")
    if not isinstance(camera, Camera):
        raise TypeError("camera must be a renderer.Camera")
    for name, value in (("width", width), ("height", height), ("ssaa", ssaa), ("tile_size", tile_size)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value <= 0:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    camera.check_image_size(width, height)
    if tile_size > MAX_TILE_SIZE:
        raise ValueError(f"tile_size must lie in 1..{MAX_TILE_SIZE}, got {tile_size!r}")
    if width * height * scale * scale > MAX_PIXELS:
        raise ValueError(f"{width}x{height} with ssaa={ssaa} exceeds {MAX_PIXELS} samples")
    if max(width, height) * scale > MAX_SIDE:
        raise ValueError(f"{width}x{height} with ssaa={ssaa} exceeds {MAX_SIDE} samples on a side")
    _check_choice("shading", shading, tuple(SHADINGS))
    if texture_filter is not None:
        _check_choice("texture_filter", texture_filter, tuple(TEXTURE_FILTERS))
    if (isinstance(anisotropy, bool) or not isinstance(anisotropy, (int, float, np.number))
            or not 1 <= anisotropy <= MAX_ANISOTROPY):
        raise ValueError(f"anisotropy must be a number in 1..{MAX_ANISOTROPY}, got {anisotropy!r}")
    _check_choice("visibility", visibility, VISIBILITIES)
    _check_choice("cull", cull, CULLS)
    import numba  # imported by the first frame, not by `import renderer`

    if threads is not None and not (1 <= int(threads) <= numba.config.NUMBA_NUM_THREADS):
        raise ValueError(f"threads must lie in 1..{numba.config.NUMBA_NUM_THREADS}, got {threads!r}")


def render(scene: Scene, camera: Camera, width: int | None = None, height: int | None = None,
           shading: str = "phong",
           texture_filter: str | None = None, anisotropy: float = 16, ssaa: int = 1,
           visibility: str = "zbuffer", cull: str = "none", threads: int | None = None,
           tile_size: int = 64, aovs=DEFAULT_AOVS, quality: str = "fast",
           ssaa_filter: str = "box", msaa: int = 1, hierarchical_z: bool = True) -> Frame:
    """Render `scene` seen by `camera` into a width x height Frame.

    width, height: the image size; when not given, that of a camera made from intrinsics
    (`Camera.from_intrinsics`), else 700. Such a camera renders at its own size or one of the
    same aspect ratio (K scaled); another size is a ValueError.

    shading: "flat" | "gouraud" | "phong". texture_filter: "nearest" | "bilinear" | "bicubic"
    (base level only) | "trilinear" | "anisotropic" | "ewa" (mipmapped) for every texture, or
    None for each texture's own filter (its glTF sampler's), trilinear where it has none.
    anisotropy: the largest footprint ratio "anisotropic" and "ewa" follow (probes along the
    major axis, EXT_texture_filter_anisotropic). ssaa: k for k x k supersampling, resolved by
    ssaa_filter: "box" (the mean of the pixel's samples) or "tent" (a tent of radius one pixel
    over its and its neighbours' samples: smoother edges, slightly softer detail); msaa: 1, 2,
    4 or 8 coverage and depth samples per pixel (the standard D3D / Vulkan positions) with one
    shading per pixel per triangle, at the centroid of the samples it covers, as GPUs do with
    centroid sampling: antialiased edges for about the cost of one shading per pixel;
    visibility: "zbuffer" or "painter" (triangles sorted far to near by centroid depth, drawn
    without a depth test); cull: "none" | "back" (counter-clockwise in NDC is front; double-sided
    materials are never culled); threads:
    worker threads (default: all); tile_size: the side of a screen tile in pixels; aovs: the
    buffers to fill beside colour, any of "depth", "normal", "triangle_id" (the default: these
    three), "instance" (the index in scene.meshes of the instance seen, -1 for background) and
    "label" (its scene.labels entry, 0 for background); instance and label are looked up from
    the triangle ids, so they are exact (never antialiased) and agree with triangle_id on every
    pixel; "alpha", coverage: the share of each pixel's samples some triangle covers, antialiased
    under msaa and ssaa (then `Frame.rgba()` gives the image over a transparent background).
    The Frame's others are None, and a frame that needs none of them does not pay for them.
    hierarchical_z: skip triangles hidden behind a tile's depth bound (the image is the same
    either way; off is for benchmarks and tests).

    quality="reference" renders the truth that errors are measured against: float64 geometry,
    depth and colour, k x k stratified samples per pixel (k = ssaa, or 8 when ssaa is 1), each
    at a jittered position in its stratum (a fixed seed, so the same image every time) with
    texture footprints of 1/k pixel, EWA texture filtering (bilinear where a sample magnifies)
    at the largest anisotropy, and a box resolve. texture_filter and anisotropy are ignored
    there; colour is float64, the AOVs are those of the sample nearest the pixel's centre.
    """
    _check_choice("quality", quality, QUALITIES)
    if isinstance(camera, Camera) and camera.intrinsics is not None:
        width = camera.intrinsics[4] if width is None else width
        height = camera.intrinsics[5] if height is None else height
    width = DEFAULT_SIZE if width is None else width
    height = DEFAULT_SIZE if height is None else height
    # The reference draws its k x k samples as passes of the frame's own size: no buffer is
    # k times larger, so the size limits apply to the frame alone.
    _check_args(scene, camera, width, height, shading, texture_filter, anisotropy, ssaa,
                visibility, cull, threads, tile_size, 1 if quality == "reference" else ssaa)
    _check_choice("ssaa_filter", ssaa_filter, SSAA_FILTERS)
    if isinstance(msaa, bool) or not isinstance(msaa, (int, np.integer)) or msaa not in MSAA_PATTERNS:
        raise ValueError(f"msaa must be one of {', '.join(map(str, MSAA_PATTERNS))}; got {msaa!r}")
    aov_bits = _aov_bits(aovs)
    names = _aov_names(aovs)
    if quality == "reference":
        k = REFERENCE_SAMPLES if ssaa == 1 else ssaa

        def draw_scene(scene, aov_bits):
            return _render_reference(scene, camera, width, height, shading, k, visibility, cull,
                                     tile_size, aov_bits, bool(hierarchical_z))
    else:
        def draw_scene(scene, aov_bits):
            return _render(scene, camera, width, height, shading, texture_filter,
                           float(anisotropy), ssaa, visibility, cull, tile_size, aov_bits,
                           ssaa_filter=ssaa_filter, msaa=msaa,
                           hierarchical_z=bool(hierarchical_z))

    def draw():
        frame = _with_instances(draw_scene(scene, aov_bits), scene, names)
        if "alpha" in names:
            frame.background = _background_seen(scene, draw_scene, aov_bits)
        return frame

    if threads is None:
        return draw()
    import numba

    # Numba's thread count is process-wide: restore it, so that `threads` applies to this frame only.
    previous = numba.get_num_threads()
    numba.set_num_threads(int(threads))
    try:
        return draw()
    finally:
        numba.set_num_threads(previous)


def render_views(scene: Scene, cameras, width: int | None = None, height: int | None = None, **options):
    """Render `scene` from each of `cameras` (an iterable of `Camera`, e.g. from `rd.views`),
    yielding one `Frame` per camera, in order; the size and `options` are `render`'s.

    The work that does not depend on the camera is done once for all the views: the world-space
    geometry, displaced meshes, decoded textures, their pyramids and packed texels are cached by
    the first frame and reused by the others (renderer/caches.py), and the kernels compile once.
    Each frame's buffers are its own, so frames kept by the caller stay as they were rendered.
    """
    for k, camera in enumerate(cameras):
        if not isinstance(camera, Camera):
            raise TypeError(f"cameras[{k}] is a {type(camera).__name__}, not a renderer.Camera")
        yield render(scene, camera, width, height, **options)


def _background_seen(scene: Scene, draw_scene, aov_bits: int) -> np.ndarray:
    """What the frame's partly covered pixels were composited over, for Frame.rgba to take
    out again: the flat background colour, (3,) float32, or, under an environment, the
    environment drawn alone through the same camera, samples and resolve, (H, W, 3) (only
    frames that ask for alpha under an environment pay for this second, triangle-free draw;
    it asks for the frame's own AOVs, so that an untextured scene's draw shares its kernels)."""
    if scene.environment is None:
        return np.asarray(scene.background, np.float32)
    empty = Scene(scene.ambient, scene.background)
    empty.environment = scene.environment
    return draw_scene(empty, aov_bits).color


def _with_instances(frame: Frame, scene: Scene, names: set) -> Frame:
    """The frame with its instance and label buffers (those asked for), looked up from its
    triangle ids through the geometry the frame drew; triangle_id dropped if not asked for."""
    if not names & {"instance", "label"}:
        return frame
    tid = frame.triangle_id
    face_mesh = flatten_geometry(scene).face_mesh  # cached: the frame's own geometry
    instance = np.where(tid >= 0, face_mesh[np.maximum(tid, 0)] if len(face_mesh) else 0, -1)
    instance = instance.astype(np.int32)
    if "instance" in names:
        frame.instance_id = instance
    if "label" in names:
        labels = np.zeros(len(scene.meshes) + 1, np.int32)  # the last entry: the background's 0
        given = np.asarray(scene.labels[:len(scene.meshes)], np.int32)
        labels[:len(given)] = given
        frame.label = labels[instance]  # -1 picks the background's entry
    if "triangle_id" not in names:
        frame.triangle_id = None
    return frame


def _render_reference(scene, camera, width, height, shading, k, visibility, cull, tile_size,
                      aov_bits, hierarchical_z) -> Frame:
    """quality="reference": the mean of k x k float64 passes, pass (i, j) shifted by a jittered
    sub-pixel offset in stratum (i, j) of every pixel (render's docstring)."""
    rng = np.random.default_rng(REFERENCE_SEED)
    total = np.zeros((height, width, 3))
    stats: dict = {}
    aov_pass = (k // 2, k // 2)  # the stratum holding (or, for even k, next to) the centre
    aov_frame = None
    # Coverage is the mean over the samples, like colour; the other AOVs are one sample's. Every
    # pass asks for the same AOVs all the same: one float64 variant to compile, not two, for
    # writes that cost next to nothing beside the reference's shading.
    alpha = np.zeros((height, width)) if aov_bits & AOV_ALPHA else None
    for sy in range(k):
        for sx in range(k):
            jx, jy = rng.random(2)
            offset = ((sx + jx) / k - 0.5, (sy + jy) / k - 0.5)
            frame = _render(scene, camera, width, height, shading, "ewa", float(MAX_ANISOTROPY),
                            1, visibility, cull, tile_size, aov_bits, precision=np.float64,
                            offset=offset, footprint=1.0 / k, hierarchical_z=hierarchical_z)
            total += frame.color
            if alpha is not None:
                alpha += frame.alpha
            if (sx, sy) == aov_pass:
                aov_frame = frame
            for key, value in frame.stats.items():
                stats[key] = stats.get(key, 0) + value if isinstance(value, float) else value
    total *= 1.0 / (k * k)
    stats["samples"] = k * k
    if alpha is not None:
        alpha *= 1.0 / (k * k)
    return Frame(total, aov_frame.depth, aov_frame.normal, aov_frame.triangle_id, stats,
                 alpha=alpha)


def _in_precision(flat, dtype):
    """The FlatScene with its geometry attributes (normals, UVs, face normals, tangents, light
    vectors) in `dtype`; the same object for float32."""
    if dtype == np.float32:
        return flat
    return dataclasses.replace(
        flat, normals=flat.normals.astype(dtype), uvs=flat.uvs.astype(dtype),
        face_normals=flat.face_normals.astype(dtype), tangents=flat.tangents.astype(dtype),
        light_vec=flat.light_vec.astype(dtype), uvs2=flat.uvs2.astype(dtype))


def _aov_names(aovs) -> set:
    return {aovs} if isinstance(aovs, str) else set(aovs)


def _aov_bits(aovs) -> int:
    if isinstance(aovs, str):
        aovs = (aovs,)
    try:
        names = list(aovs)
    except TypeError:
        raise ValueError(f"aovs must be a sequence of names from {', '.join(AOVS)}; got {aovs!r}") from None
    bits = 0
    for name in names:
        if name not in AOVS:
            raise ValueError(f"aovs must name {', '.join(AOVS)}; got {name!r}")
        bits |= AOVS[name]
    return bits


def _features(flat, mode, aov_bits, msaa, visibility, hierarchical_z, precision) -> Features:
    """The feature signature of one frame's tile kernel (renderer/kernels/variants.py)."""
    n_textures = len(flat.textures)
    filters = 0
    for code in flat.tex_info[:n_textures, TI_FILTER]:
        filters |= 1 << int(code)
    return Features(
        shading=mode, filters=filters,
        diffuse_texture=bool((flat.material_texture >= 0).any()),
        vertex_colors=bool(flat.vertex_colors),
        emission=bool((flat.materials[:, M_EMISSION:M_EMISSION + 3] != 0).any()
                      or (flat.map_tex[:, MAP_EMISSION] >= 0).any()),
        unlit=bool((flat.materials[:, M_UNLIT] > 0).any()),
        occlusion=bool((flat.map_tex[:, MAP_OCCLUSION] >= 0).any()),
        double_sided=bool((flat.materials[:, M_DOUBLE_SIDED] > 0).any()),
        alpha_mask=bool((flat.materials[:, M_ALPHA_MODE] == ALPHA_MASK).any()),
        alpha_blend=bool((flat.materials[:, M_ALPHA_MODE] == ALPHA_BLEND).any()),
        second_uv=bool((flat.materials[:, M_UV_SETS] != 0).any()),
        normal_map=bool((flat.map_tex[:, 0] >= 0).any()),
        bump_map=bool((flat.map_tex[:, 1] >= 0).any()),
        environment=int(flat.env_mode), environment_format=int(flat.env_info[EI_FORMAT]),
        msaa=msaa > 1, aovs=int(aov_bits),
        depth_test=visibility == "zbuffer", hierarchical_z=bool(hierarchical_z),
        precision=np.dtype(precision).name)


def _blended_last(bins, tile_start, sub_src, flat, clip_pos) -> np.ndarray:
    """Reorder each tile's list in bins ((b,) int32, in place) so that the sub-triangles of
    ALPHA_BLEND materials come after the others, back to front by the eye depth of their source
    triangle's centroid (ties in their order), as the tile kernel draws them; returns
    blend_start, (n_tiles,) int64: where each tile's blended sub-triangles start."""
    n_tiles = len(tile_start) - 1
    tile = np.repeat(np.arange(n_tiles), np.diff(tile_start))
    src = sub_src[bins]
    blended = (flat.materials[:, M_ALPHA_MODE] == ALPHA_BLEND)[flat.face_material[src]]
    depth = np.zeros(len(bins))
    depth[blended] = clip_pos[flat.faces[src[blended]], 2].mean(axis=1)  # clip z: eye depth
    order = np.lexsort((-depth, blended, tile))  # stable: ties keep their order
    bins[:] = bins[order]
    return tile_start[:-1] + np.bincount(tile[~blended], minlength=n_tiles)


def clip_transform(camera: Camera, width: int, height: int, offset=(0.0, 0.0)) -> np.ndarray:
    """(4, 4) float64: camera-relative world positions (world orientation, the camera's position
    at the origin) to the kernels' clip space for a width x height grid of samples, each sampling
    `offset` (x, y) pixels (y down) from its centre.

    x and y are the camera's projection matrix's; w is -z_eye for a perspective camera and 1
    for an orthographic one; z is replaced by the eye-space depth d = -z_eye, which the kernels
    clip on (znear <= d <= zfar) and interpolate for the depth buffer (renderer/kernels/clip.py,
    setup.py). For a perspective camera z = w exactly."""
    view = np.eye(4)
    view[:3, :3] = camera.pose[:3, :3].T
    projection = camera.projection_matrix(width / height)
    projection[2] = (0.0, 0.0, -1.0, 0.0)
    # A sample offset shifts the image the other way: clip x' = x - (2 dx / W) w, y' = y + (2 dy / H) w.
    shift = np.eye(4)
    shift[0, 3] = -2.0 * offset[0] / width
    shift[1, 3] = 2.0 * offset[1] / height
    return shift @ projection @ view


def shading_eye(camera: Camera) -> np.ndarray:
    """The eye in homogeneous shading-space coordinates, (4,) float64, that view vectors point to
    (layout.Lights): (0, 0, 0, 1), the camera's position, for a perspective camera; (b, 0) for
    an orthographic one, b its unit back axis: a point at infinity, so every view vector is b."""
    if camera.projection == "orthographic":
        return np.append(camera.pose[:3, 2], 0.0)
    return np.array([0.0, 0.0, 0.0, 1.0])


def _render(scene, camera, width, height, shading, texture_filter, anisotropy, ssaa, visibility,
            cull, tile_size, aov_bits, precision=np.float32, offset=(0.0, 0.0),
            footprint=1.0, ssaa_filter="box", msaa=1, hierarchical_z=True) -> Frame:
    """The stages of one frame, in order (arguments checked by `render`). precision: the dtype
    of positions, attributes, depth and colour in the kernels; offset: (x, y) in pixels (y
    down) of the point each pixel samples, from its centre; footprint: the texture footprint
    as a fraction of a pixel."""
    # The kernels (and Numba) are imported by the first frame: `import renderer` stays quick.
    import numba

    from . import compile_ahead
    from .kernel_calls import CompileLog, fingerprint_of, worker_signature
    from .kernels import binning, clip, resolve, setup, shade, vertex
    from .kernels.tiles import tile_stages
    from .kernels.variants import tile_kernel
    from .tile_scratch import worker_scratch

    n_threads = numba.get_num_threads()
    stats = {}
    clock = time.perf_counter()
    kernels = None
    prepared = 0.0  # seconds of compiling and loading kernels so far

    def lap(name):
        # Compiling and loading kernels is timed apart from the stage it happened in.
        nonlocal clock, prepared
        now = time.perf_counter()
        spent = kernels.compile_s + kernels.load_s if kernels is not None else 0.0
        stats[name] = now - clock - (spent - prepared)
        prepared = spent
        clock = now

    W, H = width * ssaa, height * ssaa
    filter_code = None if texture_filter is None else TEXTURE_FILTERS[texture_filter]
    # Flatten displaces the meshes that have a displacement map (once per mesh and parameters)
    # and packs the mip pyramid of every texture read with a mipmapped filter.
    flat = _in_precision(flatten_scene(scene, camera.position, filter_code), precision)
    lap("flatten")
    mode = SHADINGS[shading]
    features = _features(flat, mode, aov_bits, msaa, visibility, hierarchical_z, precision)
    n_kernels = 6 + (mode != SHADE_PHONG) + (ssaa > 1) + (ssaa > 1 and ssaa_filter == "tent")
    kernels = CompileLog(features.describe(), n_kernels)
    call = kernels.call

    # Vertex stage: world -> camera-relative (float64, then float32) -> clip space.
    view_projection = clip_transform(camera, W, H, offset)
    n_vertices = len(flat.positions)
    rel_pos = scratch("rel_pos", (n_vertices, 3), precision)
    # Clip space is float64 at every quality: a vertex 1e7 away keeps its place to 1e-9, where
    # float32 would move a huge triangle's plane (and its depth and barycentrics) visibly.
    clip_pos = scratch("clip_pos", (n_vertices, 4), np.float64)
    tiles_x = (W + tile_size - 1) // tile_size
    tiles_y = (H + tile_size - 1) // tile_size
    n_tiles = tiles_x * tiles_y
    n_workers = min(n_threads, n_tiles)
    sample_offsets = np.array(MSAA_PATTERNS[msaa], np.int64) * (setup.SUBPIXEL // 16)
    # The view direction of NDC (x, y) is x a + y b + c (world space; Camera.view_rays).
    env_camera = camera.view_rays(W / H)
    env_camera[2] += (2.0 * offset[0] / W) * env_camera[0] - (2.0 * offset[1] / H) * env_camera[1]
    eye = shading_eye(camera)
    specular = bool((flat.materials[:, M_KS:M_KS + 3] != 0).any())

    def tile_args(bins, vertex_light, face_light, color, depth, normal, triangle_id, alpha, hidden,
                  buffers, stand_in=False):
        """The tile kernel's arguments after (worker, counter): specular, the bundles and the
        kernels it calls by address (tiles.tile_stages)."""
        args = (specular, bins,
                Grid(W, H, tile_size, tiles_x, n_workers, float(footprint), sample_offsets),
                Geometry(flat.faces, rel_pos, flat.normals, flat.uvs, flat.face_normals,
                         flat.face_material, flat.tangents, vertex_light, face_light, flat.colors,
                         flat.uvs2),
                Materials(flat.materials, flat.material_texture, flat.map_tex, flat.map_scale),
                Textures(flat.texels, flat.levels, flat.tex_info, flat.tex_lod, float(anisotropy)),
                Environment(flat.env_texels, flat.env_levels, flat.env_info, flat.env_params,
                            env_camera),
                Lights(flat.light_vec, flat.light_rgb, flat.light_kind, flat.ambient,
                       flat.background, eye),
                Target(color, depth, normal, triangle_id, alpha, hidden), buffers)
        fingerprint = None if stand_in else tuple(fingerprint_of(a) for a in args)
        return args + (tile_stages(features, args, fingerprint),)

    # A child process compiles the tile kernel meanwhile when it is not ready
    # (renderer/compile_ahead.py), for the types of stand-ins of the arrays the stages below
    # make: the same dtypes and ranks.
    tiles = tile_kernel(features)
    overlap = compile_ahead.has_own_work(vertex.project_vertices, (
        0, np.zeros(1, np.int64), flat.positions, camera.position, view_projection, rel_pos,
        clip_pos))
    ahead = None
    if overlap:
        stand_in = tile_args(
            Bins(np.zeros((0, 3, 2), np.int32), np.zeros((0, 4), np.int32), np.zeros((0, 4, 3)),
                 np.zeros(0, np.int32), np.zeros(0, np.int32), np.zeros(1, np.int64),
                 np.zeros(1, np.int64)),
            np.zeros((1, 6), precision), np.zeros((1, 6), precision), np.zeros((1, 1, 3), precision),
            np.zeros((1, 1), np.float32), np.zeros((1, 1, 3), np.float32), np.zeros((1, 1), np.int32),
            np.zeros((1, 1), np.float32), np.zeros(1, np.int64),
            worker_scratch(1, 1, 1, precision, features.alpha_blend, reuse=False), stand_in=True)
        ahead = compile_ahead.start(tiles, features, worker_signature(tiles, stand_in),
                                    stand_in)
    if ahead is not None:
        # While the child compiles the gather (and the texture sampler it calls), the light
        # sums and then the tile kernel, this process compiles the rest of what the tile
        # kernel calls, the raster and the combine, then its own per-triangle kernels
        # (compile_ahead.frame_share says why this split).
        for callee, label, sig in compile_ahead.frame_share(features, stand_in):
            kernels.compile_for(callee, label, sig)
    workers = kernels.run
    pass_workers = n_threads if max(n_vertices, len(flat.faces)) >= PARALLEL_MIN_ITEMS else 1
    workers(vertex.project_vertices, "vertex", pass_workers, flat.positions, camera.position,
            view_projection, rel_pos, clip_pos)
    lap("vertex")

    # Clip & cull.
    m = len(flat.faces)
    if visibility == "painter":
        # Clip z is the eye-space depth (clip_transform), w in perspective.
        centroid_depth = clip_pos[flat.faces, 2].mean(axis=1) if m else np.zeros(0)
        order = np.argsort(-centroid_depth, kind="stable").astype(np.int32)
    else:
        order = np.arange(m, dtype=np.int32)
    znear = np.float64(camera.znear)
    zfar = np.float64(camera.zfar) if camera.zfar is not None else np.float64(-1.0)
    gx = 2.0 * GUARD_BAND_PIXELS / W
    gy = 2.0 * GUARD_BAND_PIXELS / H
    # Per triangle: culled when back-facing under cull="back", unless its material is double-sided.
    cull_face = scratch("cull_face", (m,), np.uint8)
    if cull == "back" and m:
        cull_face[:] = (flat.materials[:, M_DOUBLE_SIDED] == 0)[flat.face_material]
    else:
        cull_face[:] = 0
    # Work units for the per-triangle passes, taken dynamically by the threads; each has a row
    # of tile counts in the bin stage, so there are not many.
    n_chunks = max(1, min(MAX_CHUNKS, m // MIN_CHUNK))
    sub_count = scratch("sub_count", (m,), np.int32)
    clipped_count = scratch("clipped_count", (m,), np.int32)
    workers(clip.count_subtriangles, "clip (count)", pass_workers, clip_pos, flat.faces, order,
            cull_face, znear, zfar, gx, gy, n_chunks, sub_count, clipped_count)
    sub_offset = scratch("sub_offset", (m + 1,), np.int64)
    sub_offset[0] = 0
    np.cumsum(sub_count, out=sub_offset[1:])
    # Read only for triangles that are clipped: most frames clip nothing and skip this sum.
    clipped_offset = scratch("clipped_offset", (m + 1,), np.int64)
    clipped_offset[[0, -1]] = 0
    if m and clipped_count.max() > 0:
        np.cumsum(np.maximum(clipped_count, 0), out=clipped_offset[1:])
    k = int(sub_offset[-1])
    c = int(clipped_offset[-1])
    sub_src = scratch("sub_src", (k,), np.int32)
    sub_slot = scratch("sub_slot", (k,), np.int32)
    clipped_clip = scratch("clipped_clip", (c, 3, 4), np.float64)
    clipped_bary = scratch("clipped_bary", (c, 3, 3), np.float64)
    workers(clip.fill_subtriangles, "clip (fill)", pass_workers, clip_pos, flat.faces, order, znear,
            zfar, gx, gy, n_chunks, sub_count, clipped_count, sub_offset, clipped_offset, sub_src,
            sub_slot, clipped_clip, clipped_bary)
    lap("clip")

    # Setup.
    corners = scratch("corners", (k, 3, 2), np.int32)
    bbox = scratch("bbox", (k, 4), np.int32)
    planes = scratch("planes", (k, 4, 3), np.float64)
    workers(setup.setup_triangles, "setup", pass_workers, clip_pos, flat.faces, sub_src, sub_slot,
            clipped_clip, clipped_bary, W, H, cull_face, int(np.abs(sample_offsets).max()),
            corners, bbox, planes)
    lap("setup")

    # Bin.
    bin_chunks = max(1, min(MAX_CHUNKS, k // MIN_CHUNK))
    counts = np.zeros((bin_chunks, n_tiles), np.int32)
    workers(binning.count_tiles, "bin (count)", pass_workers, bbox, tile_size, tiles_x, bin_chunks,
            counts)
    per_tile = counts.sum(axis=0, dtype=np.int64)
    tile_start = np.zeros(n_tiles + 1, np.int64)
    np.cumsum(per_tile, out=tile_start[1:])
    offsets = tile_start[:-1][None, :] + np.cumsum(counts, axis=0, dtype=np.int64) - counts
    bins = scratch("bins", (int(tile_start[-1]),), np.int32)
    workers(binning.fill_tiles, "bin (fill)", pass_workers, bbox, tile_size, tiles_x, bin_chunks,
            offsets, bins)
    if features.alpha_blend:
        blend_start = _blended_last(bins, tile_start, sub_src, flat, clip_pos)
    else:
        blend_start = tile_start[1:]
    lap("bin")

    # Lighting that flat and Gouraud shading evaluate before rasterisation.
    vertex_light = np.zeros((1, 6), precision)
    face_light = np.zeros((1, 6), precision)
    if mode == SHADE_GOURAUD:
        # front and, for double-sided materials, back (reversed normals) light sums
        vertex_light = scratch("vertex_light", (n_vertices, 12 if features.double_sided else 6),
                               precision)
        call(shade.shade_vertices, "Gouraud lighting", rel_pos, flat.normals, flat.vertex_material,
             flat.materials, flat.light_vec, flat.light_rgb, flat.light_kind, eye, vertex_light)
    elif mode == SHADE_FLAT:
        face_light = scratch("face_light", (m, 6), precision)
        call(shade.shade_faces, "flat lighting", rel_pos, flat.faces, flat.face_normals,
             flat.face_material, flat.materials, flat.light_vec, flat.light_rgb, flat.light_kind,
             eye, face_light)
    lap("light")

    # With supersampling the full-size buffers are internal; the resolved ones are the output.
    # An AOV not asked for is a 1-pixel stand-in the kernels never write.
    take = scratch if ssaa > 1 else output

    def aov(take, name, shape, dtype, bit):
        return take(name, shape, dtype) if aov_bits & bit else np.zeros((1,) * len(shape), dtype)

    color = take("color", (H, W, 3), precision)
    depth = aov(take, "depth", (H, W), np.float32, AOV_DEPTH)
    normal = aov(take, "normal", (H, W, 3), np.float32, AOV_NORMAL)
    triangle_id = aov(take, "triangle_id", (H, W), np.int32, AOV_ID)
    alpha = aov(take, "alpha", (H, W), np.float32, AOV_ALPHA)
    hidden = np.zeros(n_workers, np.int64)
    worker_args = tile_args(Bins(corners, bbox, planes, sub_src, bins, tile_start, blend_start), vertex_light,
                            face_light, color, depth, normal, triangle_id, alpha, hidden,
                            worker_scratch(n_workers, len(sample_offsets), tile_size, precision,
                                           features.alpha_blend))
    if ahead is not None:
        # Done with its own kernels, the frame takes what the child has not reached yet from
        # the end of its share rather than wait idle (compile_ahead.help_child).
        for callee, label, sig in compile_ahead.help_child(ahead, features, stand_in):
            kernels.compile_for(callee, label, sig)
    kernels.wait(compile_ahead.finish, ahead, "raster and shade")
    for stage, label in zip(worker_args[-1], ("raster", "raster (blended)", "gather", "light sums")):
        kernels.ready(stage, label)
    workers(tiles, "raster and shade", n_workers, *worker_args)
    lap("raster_shade")

    if ssaa > 1:
        out_color = output("color", (height, width, 3), np.float32)
        out_depth = aov(output, "depth", (height, width), np.float32, AOV_DEPTH)
        out_normal = aov(output, "normal", (height, width, 3), np.float32, AOV_NORMAL)
        out_id = aov(output, "triangle_id", (height, width), np.int32, AOV_ID)
        out_alpha = aov(output, "alpha", (height, width), np.float32, AOV_ALPHA)
        call(resolve.resolve_box, "resolve", color, depth, normal, triangle_id, alpha, ssaa,
             out_color, out_depth, out_normal, out_id, out_alpha, bool(aov_bits & AOV_DEPTH),
             bool(aov_bits & AOV_NORMAL), bool(aov_bits & AOV_ID), bool(aov_bits & AOV_ALPHA))
        if ssaa_filter == "tent":  # colour (and coverage) again, over the neighbours' samples too
            call(resolve.resolve_tent, "tent resolve", color, alpha, ssaa,
                 resolve.tent_weights(ssaa), out_color, out_alpha, bool(aov_bits & AOV_ALPHA))
        color, depth, normal, triangle_id, alpha = out_color, out_depth, out_normal, out_id, out_alpha
        lap("resolve")
    kernels.close()
    if not aov_bits & AOV_DEPTH:
        depth = None
    if not aov_bits & AOV_NORMAL:
        normal = None
    if not aov_bits & AOV_ID:
        triangle_id = None
    if not aov_bits & AOV_ALPHA:
        alpha = None
    stats["triangles"] = m
    stats["subtriangles"] = k
    stats["clipped"] = c
    stats["binned"] = int(tile_start[-1])
    stats["hidden_by_hiz"] = int(hidden.sum())  # (triangle, tile) pairs skipped whole
    stats["variant"] = features.describe()
    stats["compile"] = kernels.compile_s
    stats["cache_load"] = kernels.load_s
    return Frame(color, depth, normal, triangle_id, stats, alpha=alpha)
