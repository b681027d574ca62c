"""The command line: `renderer render SCENE -o OUT.png [options]`, `renderer turntable SCENE -o
spin.gif | spin.mp4 | frames/ [options]` (renderer/turntable.py, renderer/turntable_output.py),
`renderer info SCENE`, `renderer warmup [--all]` and `renderer batch MANIFEST.jsonl --out DIR`
(docs/batch.md).

`python -m renderer` is the same program. Every error in the input (a missing or malformed scene,
a bad option, an output path that cannot be written) prints ONE line starting with
"renderer: error: " on stderr and exits with status 2, without a traceback and without leaving an
output file behind; Ctrl-C exits with 130. Warnings (a missing texture ...) print one line each,
starting with "renderer: warning: ".

Defaults, when the options do not say otherwise:

camera
    `Camera.for_bounds` (renderer/camera.py): a camera that frames the whole scene from +Z
    (`Camera.framing`, yfov 45 degrees), or from the direction that --view AZ,EL gives
    (`view_direction`; e.g. Spot faces -Z: --view 145,20 shows its face). With --eye and no
    --target it looks at the centre of the scene's bounds; znear and zfar follow from the
    distance to the bounds (`clip_planes`). --camera N uses the file's camera N (glTF)
    instead; --yfov, --znear and --zfar override its values. A turntable's cameras circle
    the scene at --elevation, fitted to its bounding sphere (`turntable_cameras`).
light
    When the scene has no lights and no --light is given: `headlight` (renderer/headlight.py),
    one white point light up and to the right of the eye, with I / r² = 1 at the bounds' centre.
    A turntable moves it with the camera, frame by frame.
ambient
    The scene's ambient intensity Ia, or DEFAULT_AMBIENT when the scene has none (files carry
    none). It is small, as in mesh viewers: files often say Ka 1 (Blender's exporter,
    photogrammetry tools), which then makes a dim ambient term rather than a white surface;
    glTF materials and meshes without a material have ka = kd (renderer/loading/).
"""
from __future__ import annotations

import argparse
import math
import os
import re
import sys
import time
import warnings

from .camera import DEFAULT_YFOV
from .options import (CLI_AOVS, CULLS, MSAA_COUNTS, QUALITIES, SHADINGS, SSAA_FILTERS,
                      TEXTURE_FILTERS, VISIBILITIES)
from .turntable import DEFAULT_ELEVATION as DEFAULT_TURNTABLE_ELEVATION
from .turntable import DEFAULT_FRAMES as DEFAULT_TURNTABLE_FRAMES
from .turntable import DEFAULT_SIZE as DEFAULT_TURNTABLE_SIZE
from .turntable_output import VIDEO_INSTALL

PROG = "renderer"
COLOR_EXTENSIONS = (".png", ".jpg", ".jpeg")
DEFAULT_AMBIENT = 0.1  # Ia when neither the scene nor --ambient gives one (see "ambient" above)


class UsageError(Exception):
    """A bad command line or bad input: reported as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors raised as UsageError instead of usage + exit."""

    def error(self, message):
        raise UsageError(message)


# ------------------------------------------------------------------------------------------------
# option values


def _numbers(text: str, count: int, what: str, allow_single: bool = False) -> tuple:
    parts = [p.strip() for p in str(text).split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what} must be {count} comma-separated numbers, got {text!r}") from None
    if allow_single and len(values) == 1:
        values = values * count
    if len(values) != count:
        raise argparse.ArgumentTypeError(f"{what} must be {count} comma-separated numbers, got {text!r}")
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"{what} must be finite numbers, got {text!r}")
    return tuple(values)


def _vec3(text):
    return _numbers(text, 3, "X,Y,Z")


def _color(text):
    values = _numbers(text, 3, "R,G,B", allow_single=True)
    if min(values) < 0:
        raise argparse.ArgumentTypeError(f"R,G,B must not be negative, got {text!r}")
    return values


def _size(text):
    m = re.fullmatch(r"\s*([+-]?\d+)\s*[xX]\s*([+-]?\d+)\s*", str(text))
    if not m:
        raise argparse.ArgumentTypeError(f"size must be WIDTHxHEIGHT, e.g. 700x700, got {text!r}")
    w, h = int(m.group(1)), int(m.group(2))
    if w <= 0 or h <= 0:
        raise argparse.ArgumentTypeError(f"width and height must be positive, got {text!r}")
    if w > 65536 or h > 65536:
        raise argparse.ArgumentTypeError(f"width and height must be at most 65536, got {text!r}")
    return w, h


def _positive_int(text):
    try:
        value = int(str(text).strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
    return value


def _tile_size(text):
    from .render import MAX_TILE_SIZE

    value = _positive_int(text)
    if value > MAX_TILE_SIZE:
        raise argparse.ArgumentTypeError(f"must lie in 1..{MAX_TILE_SIZE}, got {text!r}")
    return value


def _index(text):
    try:
        value = int(str(text).strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a camera index (0, 1, ...), got {text!r}") from None
    return value


def _float(text):
    try:
        value = float(str(text).strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if math.isnan(value):
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}")
    return value


def _positive_float(text):
    value = _float(text)
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def _finite_float(text):
    value = _float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def _far(text):
    value = _float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a positive number or 'inf', got {text!r}")
    return value


MIN_YFOV_DEGREES = 1e-4  # narrower, and the framing camera's distance overflows float32's range


def _yfov(text):
    value = _float(text)
    if not MIN_YFOV_DEGREES <= value < 180.0:
        raise argparse.ArgumentTypeError(f"must be a vertical field of view in degrees in "
                                         f"[{MIN_YFOV_DEGREES:g}, 180), got {text!r}")
    return value


def _view(text):
    az, el = _numbers(text, 2, "AZ,EL")
    if not -90.0 < el < 90.0:
        raise argparse.ArgumentTypeError(f"elevation must lie in (-90, 90) degrees, got {text!r}")
    return az, el


def _elevation(text):
    value = _finite_float(text)
    if not -90.0 < value < 90.0:
        raise argparse.ArgumentTypeError(f"must lie in (-90, 90) degrees, got {text!r}")
    return value


def _light(text):
    parts = str(text).split(":")
    kinds = {"point": "point", "dir": "dir", "directional": "dir"}
    if len(parts) != 3 or parts[0].strip().lower() not in kinds:
        raise argparse.ArgumentTypeError(
            f"light must be point:X,Y,Z:R,G,B or dir:X,Y,Z:R,G,B, got {text!r}")
    kind = kinds[parts[0].strip().lower()]
    vec = _numbers(parts[1], 3, "the light's X,Y,Z")
    if kind == "dir" and not any(vec):
        raise argparse.ArgumentTypeError(f"a directional light needs a non-zero direction, got {text!r}")
    rgb = _numbers(parts[2], 3, "the light's R,G,B", allow_single=True)
    if min(rgb) < 0:
        raise argparse.ArgumentTypeError(f"light intensity must not be negative, got {text!r}")
    return kind, vec, rgb


def _aovs(text):
    names = [p.strip().lower() for p in str(text).split(",") if p.strip()]
    bad = [n for n in names if n not in CLI_AOVS]
    if not names or bad:
        raise argparse.ArgumentTypeError(
            f"AOVs must be a comma-separated subset of {','.join(CLI_AOVS)}, got {text!r}")
    return tuple(dict.fromkeys(names))


# ------------------------------------------------------------------------------------------------
# the parser


def _value_options(parser: argparse.ArgumentParser) -> set:
    """The option strings, of `parser` and its subcommands, that take a value."""
    found = set()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                found |= _value_options(sub)
        elif action.option_strings and action.nargs != 0:
            found.update(action.option_strings)
    return found


def _glue_negative_values(argv: list, parser: argparse.ArgumentParser | None = None) -> list:
    """`--eye -1,2,3` -> `--eye=-1,2,3`: argparse takes a value that starts with '-' for an option.
    The options that take a value are read from `parser` (default: `build_parser()`)."""
    value_options = _value_options(parser if parser is not None else build_parser())
    out = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if tok in value_options and i + 1 < len(argv) and re.match(r"-[\d.]", argv[i + 1]):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


_ALLOW_OUTSIDE_HELP = ("read textures, material libraries and buffers that the scene references "
                       "from outside the scene file's folder (by default they are refused)")


def _add_scene_options(parser, lighting: str = "lighting (default: the file's lights, else a headlight)") -> None:
    """The options that change the scene: lights, ambient and background, surface detail maps,
    the environment (`_apply_lighting` and `_apply_maps` read them)."""
    from .displacement import RELATIVE_SCALE

    light = parser.add_argument_group(lighting)
    light.add_argument("--light", type=_light, action="append", metavar="point:X,Y,Z:R,G,B|dir:X,Y,Z:R,G,B",
                       help="a point light at X,Y,Z or a directional light travelling along X,Y,Z, "
                            "with intensity R,G,B; repeatable; replaces the file's lights")
    light.add_argument("--ambient", type=_color, metavar="R,G,B", help=f"ambient intensity Ia (default: the scene's, else {DEFAULT_AMBIENT:g})")
    light.add_argument("--background", type=_color, metavar="R,G,B", help="background colour, linear (default 0,0,0)")
    d = parser.add_argument_group("surface detail (applied to every mesh's material; maps need UVs)")
    d.add_argument("--bump-map", metavar="FILE", help="height map (linear, first channel) for bump mapping")
    d.add_argument("--bump-scale", type=_finite_float, metavar="S", help="bump mapping's c1 = c2 (default: the file's, else 1)")
    d.add_argument("--normal-map", metavar="FILE", help="tangent-space normal map (linear, OpenGL convention: +Y up)")
    d.add_argument("--normal-scale", type=_finite_float, metavar="S", help="scale of the normal map's x and y (default: the file's, else 1)")
    d.add_argument("--displacement-map", metavar="FILE", help="height map (linear, first channel) moving real geometry along the normals")
    d.add_argument("--displacement-scale", type=_finite_float, metavar="S",
                   help=f"model-space height of a map value of 1 (default: {RELATIVE_SCALE * 100:g}%% "
                        "of each mesh's bounding-box diagonal)")
    e = parser.add_argument_group("environment")
    e.add_argument("--env", metavar="FILE", help="environment map: the background, and what --reflectivity mirrors "
                                                 "(.hdr, .exr, .png, .jpg; six comma-separated files for --env-format faces)")
    e.add_argument("--env-format", choices=("latlong", "spheremap", "cross", "faces"), default="latlong",
                   help="layout of --env (default latlong)")
    e.add_argument("--env-rotate", type=_finite_float, default=0.0, metavar="DEG", help="turn the environment about +Y")
    e.add_argument("--env-intensity", type=_finite_float, default=1.0, metavar="K", help="scale the environment's radiance")
    e.add_argument("--reflectivity", type=_finite_float, metavar="R", help="mirror reflection weight in [0, 1] for every material")


def _add_quality_options(group) -> None:
    """The options of `rd.render` that change how a frame is drawn (`_render_options` reads them)."""
    group.add_argument("--visibility", choices=VISIBILITIES, default="zbuffer", help="z-buffer or painter's algorithm")
    group.add_argument("--cull", choices=CULLS, default="none", help="back-face culling (default none)")
    group.add_argument("--filter", choices=tuple(TEXTURE_FILTERS), dest="texture_filter", help="texture filter (default: each texture's own, else trilinear)")
    group.add_argument("--anisotropy", type=_positive_int, metavar="N", help="maximum anisotropy for --filter anisotropic")
    group.add_argument("--ssaa", type=_positive_int, default=1, metavar="K", help="K x K supersampling (default 1)")
    group.add_argument("--ssaa-filter", choices=SSAA_FILTERS, default="box",
                       help="how --ssaa's samples make a pixel (default box)")
    group.add_argument("--msaa", type=int, choices=MSAA_COUNTS, default=1, metavar="S",
                       help="S coverage samples per pixel, one shading per triangle (1, 2, 4, 8; default 1)")
    group.add_argument("--quality", choices=QUALITIES, default="fast",
                       help="reference: float64, 8 x 8 (or --ssaa K) jittered samples, EWA; slow (default fast)")
    group.add_argument("--threads", type=_positive_int, metavar="N", help="worker threads (default: all cores)")
    group.add_argument("--tile-size", type=_tile_size, metavar="N", help="screen tile side in pixels, 1..1024 (default 64)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=PROG, description="A JIT-compiled, tile-based CPU renderer "
                     "(Blinn-Phong shading of OBJ/MTL, glTF, GLB, PLY, STL and OFF scenes).")
    parser.add_argument("--version", action="version", version=f"{PROG} {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="{render,turntable,info,warmup,batch}", parser_class=_Parser)
    sub.required = True

    r = sub.add_parser("render", help="render a scene to an image",
                       description="Render SCENE (.obj, .gltf, .glb, .ply, .stl or .off) to OUT (.png, .jpg).")
    r.add_argument("scene", metavar="SCENE", help="scene file: .obj (with .mtl), .gltf, .glb, .ply, .stl or .off")
    r.add_argument("-o", "--output", metavar="OUT", required=True, help="output image: .png, .jpg or .jpeg")
    r.add_argument("--size", type=_size, default=(700, 700), metavar="WxH", help="image size (default 700x700)")
    r.add_argument("--shading", choices=tuple(SHADINGS), default="phong", help="shading frequency (default phong)")
    r.add_argument("--allow-outside-files", action="store_true", help=_ALLOW_OUTSIDE_HELP)
    cam = r.add_argument_group("camera (default: frame the whole scene from +Z)")
    cam.add_argument("--eye", type=_vec3, metavar="X,Y,Z", help="camera position")
    cam.add_argument("--target", type=_vec3, metavar="X,Y,Z", help="point looked at (default: the scene's centre)")
    cam.add_argument("--up", type=_vec3, metavar="X,Y,Z", help="up direction (default 0,1,0)")
    cam.add_argument("--yfov", type=_yfov, metavar="DEG", help=f"vertical field of view in degrees (default {math.degrees(DEFAULT_YFOV):g})")
    cam.add_argument("--znear", type=_positive_float, metavar="Z", help="near plane distance")
    cam.add_argument("--zfar", type=_far, metavar="Z", help="far plane distance ('inf' for none)")
    cam.add_argument("--view", type=_view, metavar="AZ,EL",
                     help="for the framing camera: look from azimuth AZ (degrees about +Y, from +Z "
                          "towards +X) and elevation EL (default 0,0: from +Z)")
    cam.add_argument("--camera", type=_index, metavar="N", help="use camera N stored in the scene file (glTF)")
    _add_scene_options(r)
    q = r.add_argument_group("quality and output")
    _add_quality_options(q)
    q.add_argument("--aov", type=_aovs, default=(), metavar="depth,normal,id,instance,label",
                   help="also write OUT.depth.png (16-bit) + OUT.depth.npy, OUT.normal.png, OUT.id.npy, "
                        "OUT.instance.png (16-bit, instance + 1, 0 = background), OUT.label.png (16-bit)")
    q.add_argument("--rgba", action="store_true",
                   help="write a PNG with alpha: coverage (antialiased under --msaa and --ssaa) over a transparent "
                        "background; --background and the environment's backdrop are not drawn then")
    q.add_argument("--linear", action="store_true", help="write linear values clipped to [0, 1] instead of sRGB")
    q.add_argument("--stats", action="store_true", help="print per-stage timings to stderr")

    t = sub.add_parser("turntable", help="render a spin around a scene: a GIF, an MP4 or PNG frames",
                       description="Render SCENE from FRAMES cameras circling it about +Y, every one "
                                   "fitted to the scene's bounding sphere so that the whole scene "
                                   "is in every frame, to OUT: an animated GIF that loops forever "
                                   "(.gif), an H.264 video (.mp4, with the video extra: "
                                   f"{VIDEO_INSTALL}), or numbered PNGs 0000.png ... in a folder "
                                   "(a path ending in / or naming an existing folder).")
    t.add_argument("scene", metavar="SCENE", help="scene file: .obj (with .mtl), .gltf, .glb, .ply, .stl or .off")
    t.add_argument("-o", "--output", metavar="OUT", required=True,
                   help="spin.gif, spin.mp4 or frames/ (a folder of PNGs)")
    t.add_argument("--frames", type=_positive_int, default=DEFAULT_TURNTABLE_FRAMES, metavar="N",
                   help=f"number of frames, 360 / N degrees apart (default {DEFAULT_TURNTABLE_FRAMES})")
    t.add_argument("--fps", type=_positive_float, default=30.0, metavar="F",
                   help="frames a second (default 30; a GIF plays at most 50, each frame's delay "
                        "rounded to a hundredth of a second)")
    t.add_argument("--elevation", type=_elevation, default=DEFAULT_TURNTABLE_ELEVATION, metavar="DEG",
                   help=f"the cameras' height above the scene's centre, in degrees in (-90, 90) "
                        f"(default {DEFAULT_TURNTABLE_ELEVATION:g})")
    t.add_argument("--azimuth", type=_finite_float, default=0.0, metavar="DEG",
                   help="the first frame's azimuth, degrees about +Y from +Z towards +X, as "
                        "--view's (default 0: from +Z; Spot faces -Z: 145 shows her face); the "
                        "next frames turn towards +X")
    t.add_argument("--size", type=_size, default=(DEFAULT_TURNTABLE_SIZE, DEFAULT_TURNTABLE_SIZE), metavar="WxH",
                   help=f"frame size (default {DEFAULT_TURNTABLE_SIZE}x{DEFAULT_TURNTABLE_SIZE}; "
                        "even for .mp4)")
    t.add_argument("--rgba", action="store_true",
                   help="transparent background from coverage alpha: RGBA PNGs, or a GIF whose "
                        "pixels are transparent where alpha < 0.5 (GIF has 1-bit transparency); "
                        "not for .mp4")
    t.add_argument("--yfov", type=_yfov, metavar="DEG",
                   help=f"vertical field of view in degrees (default {math.degrees(DEFAULT_YFOV):g})")
    t.add_argument("--shading", choices=tuple(SHADINGS), default="phong", help="shading frequency (default phong)")
    t.add_argument("--allow-outside-files", action="store_true", help=_ALLOW_OUTSIDE_HELP)
    _add_scene_options(t, lighting="lighting (default: the file's lights, else a headlight that "
                                   "turns with the camera)")
    tq = t.add_argument_group("quality and output")
    _add_quality_options(tq)
    tq.add_argument("--linear", action="store_true", help="write linear values clipped to [0, 1] instead of sRGB")

    i = sub.add_parser("info", help="describe a scene file",
                       description="Print the meshes, materials, textures, cameras and bounds of SCENE.")
    i.add_argument("scene", metavar="SCENE", help="scene file: .obj, .gltf, .glb, .ply, .stl or .off")
    i.add_argument("--allow-outside-files", action="store_true", help=_ALLOW_OUTSIDE_HELP)

    w = sub.add_parser("warmup", help="compile the kernels ahead of time",
                       description="Compile (or load from the cache) the kernels that renders use, "
                                   "so that no later run waits for the compiler: for container "
                                   "images and cluster workers. Prints what it compiled and how "
                                   "long each took.")
    w.add_argument("--all", action="store_true", dest="all_features",
                   help="also every further feature's variant (filters, maps, environment, "
                        "msaa, ssaa, painter, flat and Gouraud shading, the reference)")

    b = sub.add_parser("batch", help="render a dataset: many scenes and views on Dask",
                       description="Render every scene x view of MANIFEST (JSON Lines, one scene "
                                   "per line; docs/batch.md) into DIR, on a local Dask cluster "
                                   "or the one at --scheduler. Finished work is skipped on a "
                                   "rerun; failures go to DIR/_errors.jsonl and the exit status "
                                   "is 1.")
    b.add_argument("manifest", metavar="MANIFEST.jsonl", help="the manifest: one JSON object per line")
    b.add_argument("--out", required=True, metavar="DIR", help="output folder (made if missing)")
    b.add_argument("--scheduler", metavar="tcp://HOST:8786",
                   help="a running Dask scheduler, with workers started by `dask worker` "
                        "(default: a local cluster)")
    b.add_argument("--workers", type=_positive_int, metavar="N",
                   help="local cluster: worker processes (default: cores / threads per worker)")
    b.add_argument("--threads-per-worker", type=_positive_int, metavar="T",
                   help="local cluster: renderer threads per worker, NUMBA_NUM_THREADS (default 1)")
    b.add_argument("--views-per-task", type=_positive_int, metavar="K",
                   help="views of one scene per task (default 16)")
    b.add_argument("--force", action="store_true", help="render every view again, done or not")
    return parser


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("renderer")
    except Exception:
        return "0.1.0"


# ------------------------------------------------------------------------------------------------
# running


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror and exc.filename:
        text = f"{exc.filename}: {exc.strerror}"  # not "[Errno 13] Permission denied: 'x'"
    else:
        text = str(exc)
    text = " ".join(text.split())
    return text or type(exc).__name__


def _print_warnings(caught) -> None:
    for w in caught:
        cat = w.category
        if issubclass(cat, (DeprecationWarning, PendingDeprecationWarning)):
            continue
        if not (cat.__module__.startswith("renderer") or cat is UserWarning or cat is RuntimeWarning):
            continue
        print(f"{PROG}: warning: {' '.join(str(w.message).split())}", file=sys.stderr)


def _load(path, allow_outside: bool = False):
    from .loading import load_scene

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            return load_scene(path, allow_outside=allow_outside)
        finally:
            _print_warnings(caught)


def _check_output(path: str) -> None:
    ext = os.path.splitext(path)[1].lower()
    if ext not in COLOR_EXTENSIONS:
        raise UsageError(f"unsupported output format {ext or '(no extension)'!r} for {path}: "
                         f"use {', '.join(COLOR_EXTENSIONS)}")
    if os.path.isdir(path):
        raise UsageError(f"output {path} is a folder")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise UsageError(f"output folder does not exist: {os.path.dirname(path) or folder}")
    if not os.access(folder, os.W_OK):
        raise UsageError(f"output folder is not writable: {os.path.dirname(path) or folder}")


def _aov_paths(out: str) -> dict:
    stem = os.path.splitext(out)[0]
    return {"depth": [f"{stem}.depth.png", f"{stem}.depth.npy"], "normal": [f"{stem}.normal.png"],
            "id": [f"{stem}.id.npy"], "instance": [f"{stem}.instance.png"],
            "label": [f"{stem}.label.png"]}


def _camera(args, scene, width: int, height: int):
    from .camera import Camera, view_direction

    yfov = DEFAULT_YFOV if args.yfov is None else math.radians(args.yfov)
    if args.camera is not None:
        if args.eye is not None or args.target is not None or args.up is not None or args.view is not None:
            raise UsageError("--camera cannot be combined with --eye, --target, --up or --view")
        n = len(scene.cameras)
        if n == 0:
            raise UsageError(f"--camera {args.camera}: the scene has no cameras")
        if not 0 <= args.camera < n:
            raise UsageError(f"--camera {args.camera} is out of range: the scene has {n} "
                             f"camera{'s' if n != 1 else ''} (0..{n - 1})")
        base = scene.cameras[args.camera]
        if base.projection == "orthographic":
            if args.yfov is not None:
                raise UsageError(f"--yfov does not apply to camera {args.camera}: it is orthographic")
            return base.with_clip_planes(args.znear if args.znear is not None else base.znear,
                                         base.zfar if args.zfar is None else args.zfar)
        return Camera(base.pose, yfov if args.yfov is not None else base.yfov,
                      args.znear if args.znear is not None else base.znear,
                      base.zfar if args.zfar is None else args.zfar, name=base.name)
    if args.eye is not None and args.view is not None:
        raise UsageError("--view cannot be combined with --eye")
    return Camera.for_bounds(scene.bounds(), width / height, yfov, eye=args.eye, target=args.target,
                             up=args.up if args.up is not None else (0.0, 1.0, 0.0),
                             direction=None if args.view is None else view_direction(*args.view),
                             znear=args.znear, zfar=args.zfar)


def _apply_lighting(args, scene, camera, headlight: bool = True) -> None:
    """--light, --ambient and --background on `scene`; a scene left without lights gets the
    headlight of `camera`, unless `headlight` is False (a turntable lights each frame itself)."""
    import numpy as np

    from .scene import DirectionalLight, PointLight

    if args.light:
        scene.lights = [PointLight(vec, rgb) if kind == "point" else DirectionalLight(vec, rgb)
                        for kind, vec, rgb in args.light]
    elif not scene.lights and headlight:
        from .headlight import headlight

        scene.lights = [headlight(camera, scene.bounds())]
    if args.ambient is not None:
        scene.ambient = np.asarray(args.ambient, dtype=np.float64)
    elif not np.any(scene.ambient):
        scene.ambient = np.full(3, DEFAULT_AMBIENT)
    if args.background is not None:
        scene.background = np.asarray(args.background, dtype=np.float64)


STAT_KERNEL_TIMES = ("compile", "cache_load")  # not stages: shown apart


def _print_stats(stats: dict, extra: dict) -> None:
    """The stages' times, then the counts, then the kernels' compile and cache-load time (spent
    once per process, and timed apart from the stages), in aligned columns on stderr."""
    stages = [("load", extra["load"])] + [(k, v) for k, v in stats.items()
                                          if isinstance(v, float) and k not in STAT_KERNEL_TIMES]
    stages += [(k, v) for k, v in extra.items() if k != "load"]
    counts = [(k, v) for k, v in stats.items() if not isinstance(v, float)]
    kernels = [(k.replace("_", " "), stats.get(k, 0.0)) for k in STAT_KERNEL_TIMES]
    width = max(len(k) for k, _ in stages + counts + kernels)
    for key, value in stages:
        print(f"{PROG}: stats: {key:<{width}}  {value * 1e3:10.2f} ms", file=sys.stderr)
    for key, value in counts:
        print(f"{PROG}: stats: {key:<{width}}  {value!s:>10}", file=sys.stderr)
    for key, value in kernels:
        print(f"{PROG}: stats: {key:<{width}}  {value * 1e3:10.2f} ms  (kernels, once per process)",
              file=sys.stderr)


def _apply_maps(args, scene) -> None:
    """--bump-map / --normal-map attach maps to every material (data maps: linear); the scales
    and --reflectivity override the file's; --env sets the scene's environment. Materials are
    shared between meshes, so each is changed once."""
    from .texture import Texture

    maps = {}
    for option, field in (("bump_map", "bump_texture"), ("normal_map", "normal_texture"),
                          ("displacement_map", "displacement_texture")):
        path = getattr(args, option)
        if path is not None:
            if not os.path.isfile(path):
                raise ValueError(f"--{option.replace('_', '-')}: file not found: {path}")
            maps[field] = Texture(path, colorspace="linear")
    if args.env is not None:
        from .environment import Environment

        files = args.env.split(",") if args.env_format == "faces" else [args.env]
        for f in files:
            if not os.path.isfile(f):
                raise ValueError(f"--env: file not found: {f}")
        scene.environment = Environment(files if args.env_format == "faces" else files[0],
                                        format=args.env_format, rotation=args.env_rotate,
                                        intensity=args.env_intensity)
    if args.reflectivity is not None and not 0.0 <= args.reflectivity <= 1.0:
        raise ValueError(f"--reflectivity must lie in [0, 1], got {args.reflectivity:g}")
    materials = {id(mesh.material): mesh.material for mesh, _ in scene.meshes}
    for material in materials.values():
        if args.reflectivity is not None:
            material.reflectivity = args.reflectivity
        for field, tex in maps.items():
            setattr(material, field, tex)
        if args.bump_scale is not None:
            material.bump_scale = args.bump_scale
        if args.normal_scale is not None:
            material.normal_scale = args.normal_scale
        if args.displacement_scale is not None:
            material.displacement_scale = args.displacement_scale


def _render_options(args) -> dict:
    """`rd.render`'s keywords from --shading and the options of `_add_quality_options` (those
    not given are left to render's defaults)."""
    kwargs = dict(shading=args.shading, ssaa=args.ssaa, ssaa_filter=args.ssaa_filter,
                  msaa=args.msaa, quality=args.quality, visibility=args.visibility,
                  cull=args.cull, threads=args.threads)
    if args.texture_filter is not None:
        kwargs["texture_filter"] = args.texture_filter
    if args.anisotropy is not None:
        kwargs["anisotropy"] = args.anisotropy
    if args.tile_size is not None:
        kwargs["tile_size"] = args.tile_size
    return kwargs


def _cmd_render(args) -> int:
    import numpy as np

    out = args.output
    _check_output(out)
    if args.rgba and os.path.splitext(out)[1].lower() != ".png":
        raise UsageError(f"--rgba needs a .png output ({os.path.splitext(out)[1]} has no alpha): {out}")
    width, height = args.size
    t0 = time.perf_counter()
    scene = _load(args.scene, args.allow_outside_files)
    t_load = time.perf_counter() - t0
    camera = _camera(args, scene, width, height)
    _apply_lighting(args, scene, camera)
    _apply_maps(args, scene)

    from .render import render

    kwargs = dict(width=width, height=height, **_render_options(args),
                  # Only the buffers that will be written: the others cost a frame nothing.
                  aovs=tuple(CLI_AOVS[name] for name in args.aov) + (("alpha",) if args.rgba else ()))
    t1 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            frame = render(scene, camera, **kwargs)
        finally:
            _print_warnings(caught)
    t_render = time.perf_counter() - t1

    from .image_output import (remove_written, write_color_image, write_depth_png, write_normal_png,
                               write_npy, write_rgba_image, write_uint16_png)

    t2 = time.perf_counter()
    written = []
    try:
        aov = _aov_paths(out)
        if "depth" in args.aov:
            write_depth_png(aov["depth"][0], frame.depth)
            written.append(aov["depth"][0])
            write_npy(aov["depth"][1], np.asarray(frame.depth, dtype=np.float32))
            written.append(aov["depth"][1])
        if "normal" in args.aov:
            write_normal_png(aov["normal"][0], frame.normal)
            written.append(aov["normal"][0])
        if "id" in args.aov:
            write_npy(aov["id"][0], np.asarray(frame.triangle_id, dtype=np.int32))
            written.append(aov["id"][0])
        if "instance" in args.aov:
            write_uint16_png(aov["instance"][0], frame.instance_id + 1, "instance id + 1")
            written.append(aov["instance"][0])
        if "label" in args.aov:
            write_uint16_png(aov["label"][0], frame.label, "label")
            written.append(aov["label"][0])
        if args.rgba:
            write_rgba_image(out, frame.rgba(), linear=args.linear)
        else:
            write_color_image(out, frame.color, linear=args.linear)
        written.append(out)
    except BaseException:
        remove_written(written)
        raise
    t_write = time.perf_counter() - t2
    if args.stats:
        _print_stats(frame.stats, {"load": t_load, "render": t_render, "write": t_write,
                                   "total": time.perf_counter() - t0})
    return 0


def _counted(frames, progress):
    """`frames`, counting each one on `progress` as it is drawn."""
    for frame in frames:
        progress.update(1)
        yield frame


def _cmd_turntable(args) -> int:
    from .batch_progress import Progress
    from .turntable import iter_turntable
    from .turntable_output import MissingExtra, check_output, save_turntable

    width, height = args.size
    out = args.output
    try:
        # everything about the output that can be known before the scene is loaded
        check_output(out, width, height, args.fps, args.rgba)
    except MissingExtra as exc:
        raise UsageError(str(exc)) from None
    scene = _load(args.scene, args.allow_outside_files)
    _apply_lighting(args, scene, None, headlight=False)
    _apply_maps(args, scene)
    yfov = DEFAULT_YFOV if args.yfov is None else math.radians(args.yfov)
    frames = iter_turntable(scene, args.frames, args.elevation, width, height, args.azimuth,
                            rgba=args.rgba, yfov=yfov, **_render_options(args))
    progress = Progress(args.frames, label="turntable", log_lines=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            save_turntable(_counted(frames, progress), out, fps=args.fps, alpha=args.rgba,
                           linear=args.linear)
        finally:
            progress.close()
            _print_warnings(caught)
    return 0


def _cmd_info(args) -> int:
    from .scene_info import describe

    scene = _load(args.scene, args.allow_outside_files)
    print(describe(scene, args.scene))
    sys.stdout.flush()
    return 0


def _cmd_warmup(args) -> int:
    from .kernels.jit import cache_folder
    from .warmup import warmup

    t0 = time.perf_counter()
    done = warmup(all_features=args.all_features)
    compiled = sum(row[2] for row in done)
    folder = cache_folder()
    where = f"cached in {folder}" if folder else "not cached: no writable cache folder"
    print(f"{PROG}: warmup: {len(done)} variants ready in {time.perf_counter() - t0:.1f} s "
          f"({compiled:.1f} s compiling; {where})", file=sys.stderr)
    return 0


def _cmd_batch(args) -> int:
    from .batch_manifest import ManifestError, read_manifest
    from .batch_run import DEFAULT_VIEWS_PER_TASK, run_batch

    if args.scheduler is not None and (args.workers is not None or args.threads_per_worker is not None):
        raise UsageError("--workers and --threads-per-worker set up the local cluster; with "
                         "--scheduler, the `dask worker` commands decide them")
    if args.scheduler is not None and not re.match(r"^[a-z][a-z0-9+.-]*://", args.scheduler):
        raise UsageError(f"--scheduler must be an address such as tcp://HOST:8786, got {args.scheduler!r}")
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise UsageError(f"--out {args.out} exists and is not a folder")
    try:
        jobs = read_manifest(args.manifest)
    except ManifestError as exc:
        for message in exc.errors:
            _error(message)
        return 2
    summary = run_batch(jobs, args.out, scheduler=args.scheduler, workers=args.workers,
                        threads_per_worker=args.threads_per_worker or 1, force=args.force,
                        views_per_task=args.views_per_task or DEFAULT_VIEWS_PER_TASK,
                        quiet_logs=not os.environ.get("RENDERER_DEBUG"))
    done = f"{summary.rendered} frames rendered"
    if summary.rendered and summary.render_seconds > 0:
        done += (f" in {summary.render_seconds:.1f} s ({summary.rendered / summary.render_seconds:.1f} "
                 f"frames/s, after {summary.startup_seconds:.1f} s starting the workers)")
    if summary.skipped:
        done += f", {summary.skipped} done before"
    if summary.errors:
        print(f"{PROG}: batch: {done}; {len(summary.errors)} task(s) failed "
              f"({summary.failed_frames} frames): see {os.path.join(args.out, '_errors.jsonl')}",
              file=sys.stderr)
        for record in summary.errors[:5]:
            print(f"{PROG}: error: {record['id']} (line {record['line']}): {record['error']}",
                  file=sys.stderr)
        return 1
    print(f"{PROG}: batch: {done}; output in {args.out}", file=sys.stderr)
    return 0


def _error(message: str) -> int:
    print(f"{PROG}: error: {' '.join(str(message).split())}", file=sys.stderr)
    return 2


def main(argv=None) -> int:
    """Run the command line with `argv` (default sys.argv[1:]); returns the exit status."""
    argv = sys.argv[1:] if argv is None else [os.fspath(a) if isinstance(a, os.PathLike) else str(a) for a in argv]
    if not argv:
        # A bare `renderer` is a new user asking what the program does: name the commands
        # rather than complain that one is missing. Status 2, as for any incomplete command line.
        print(f"usage: {PROG} COMMAND [options]\n"
              "\n"
              "commands:\n"
              "  render SCENE -o OUT.png   render a scene (.obj, .gltf, .glb, .ply, .stl, .off)\n"
              "  turntable SCENE -o OUT    a spin around a scene: OUT.gif, OUT.mp4 or a folder/\n"
              "  info SCENE                describe a scene file\n"
              "  warmup [--all]            compile the kernels ahead of time\n"
              "  batch MANIFEST --out DIR  render many scenes and views (Dask)\n"
              "\n"
              f"'{PROG} COMMAND --help' lists a command's options.", file=sys.stderr)
        return 2
    try:
        parser = build_parser()
        try:
            args = parser.parse_args(_glue_negative_values(argv, parser))
        except SystemExit as exc:  # --help, --version
            return int(exc.code or 0) if not isinstance(exc.code, str) else 2
        import numpy as np

        # No numpy RuntimeWarning (overflow ...) reaches the user, with its source path: every
        # value that can go out of range is checked and reported in one line instead.
        with np.errstate(all="ignore"):
            if args.command == "render":
                return _cmd_render(args)
            if args.command == "turntable":
                return _cmd_turntable(args)
            if args.command == "warmup":
                return _cmd_warmup(args)
            if args.command == "batch":
                return _cmd_batch(args)
            return _cmd_info(args)
    except KeyboardInterrupt:
        return 130
    except UsageError as exc:
        return _error(str(exc))
    except MemoryError:
        return _error("out of memory")
    except BrokenPipeError:
        try:  # stdout closed early (e.g. `renderer info x | head -1`): quiet exit
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError, AttributeError):
            pass
        return 0
    except (ValueError, FileNotFoundError, OSError, TypeError) as exc:
        return _error(_one_line(exc))
    except Exception as exc:  # a bug, not bad input: still one line unless asked for the traceback
        if os.environ.get("RENDERER_DEBUG"):
            raise
        print(f"{PROG}: error: internal error: {type(exc).__name__}: {_one_line(exc)} "
              "(set RENDERER_DEBUG=1 for a traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
