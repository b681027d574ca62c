"""Reading a batch manifest (`renderer batch MANIFEST.jsonl`): one JSON object per line, each a
scene and its views, size, AOVs and render options (docs/batch.md gives the schema).

`read_manifest` checks every line before anything renders and returns a `Job` per line; the
bad lines raise one `ManifestError` that lists them all, one line of text each, with the
manifest's path and the line number ("m.jsonl:3: size must be [width, height] ..."). A line
that passes has cameras for any scene with geometry: its views are built for a unit box here,
by the code the workers use (renderer/batch_cameras.py). Scene files are not opened here: a
missing or broken scene is the batch's business (it is recorded and the batch goes on).
"""
from __future__ import annotations

import dataclasses
import difflib
import json
import math
import os
import re

from .batch_cameras import GENERATOR_ARGS, REQUIRED_GENERATOR_ARGS, UNIT_BOX, cameras_for
from .options import CULLS, MSAA_COUNTS, QUALITIES, SHADINGS, SSAA_FILTERS, TEXTURE_FILTERS, VISIBILITIES

# The buffers a line may ask for beside colour: the CLI's names (renderer/options.py CLI_AOVS),
# in the order their files are listed.
BATCH_AOVS = ("depth", "normal", "id", "instance", "label")
# Render options: name -> default (what a line that leaves it out gets, and what its hash says).
RENDER_DEFAULTS = {"shading": "phong", "texture_filter": None, "anisotropy": 16, "ssaa": 1,
                   "ssaa_filter": "box", "msaa": 1, "quality": "fast", "visibility": "zbuffer",
                   "cull": "none", "tile_size": 64}
CHOICES = {"shading": tuple(SHADINGS), "texture_filter": tuple(TEXTURE_FILTERS),
           "ssaa_filter": SSAA_FILTERS, "quality": QUALITIES, "visibility": VISIBILITIES,
           "cull": CULLS}
SCENE_KEYS = ("ambient", "background", "allow_outside_files")
KEYS = ("scene", "id", "views", "size", "aovs") + tuple(RENDER_DEFAULTS) + SCENE_KEYS
VIEW_KEYS = ("name", "pose", "R", "t", "eye", "target", "up", "yfov", "K", "xmag", "ymag",
             "znear", "zfar")
MAX_SIDE = 65536
MAX_VIEWS = 1_000_000  # per line: a typo's extra zeros stop here, not after a day of rendering
ID_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")  # a folder name on every system


class ManifestError(ValueError):
    """Bad manifest lines. `errors` is a list of one-line messages, "PATH:LINE: what is wrong"."""

    def __init__(self, errors: list):
        super().__init__(errors[0] if len(errors) == 1 else f"{len(errors)} bad manifest lines")
        self.errors = list(errors)


class _Bad(ValueError):
    """One thing wrong with one line (its message, without the line number)."""


@dataclasses.dataclass(frozen=True)
class Job:
    """One manifest line, checked and with its defaults filled in.

    line: 1-based line number. scene: the scene file's absolute path (a relative one is taken
    from the working directory, as `renderer render` takes it). id: the scene's output folder
    name (default: the file's stem). views: {"kind": "orbit" | "sphere" | "random", "args":
    {...}} or {"kind": "list", "list": [view, ...]} (renderer/batch_cameras.py). names: one
    file stem per view. width, height: pixels. aovs: buffers beside colour, from BATCH_AOVS.
    options: `rd.render`'s keywords (RENDER_DEFAULTS filled in). ambient, background: (3,)
    lists or None for the scene's own; allow_outside_files: as the CLI's option."""

    line: int
    scene: str
    id: str
    views: dict
    names: tuple
    width: int
    height: int
    aovs: tuple
    options: dict
    ambient: list | None = None
    background: list | None = None
    allow_outside_files: bool = False

    def spec(self) -> dict:
        """Everything that decides this line's output, JSON-ready (the done-markers' hash is
        taken over it; the line number is not part of it, so moving a line changes nothing)."""
        d = dataclasses.asdict(self)
        del d["line"]
        d["names"] = list(self.names)
        d["aovs"] = list(self.aovs)
        return d

    @property
    def n_views(self) -> int:
        return len(self.names)


def read_manifest(path) -> list:
    """The `Job`s of the manifest at `path`, in order. Raises ManifestError listing every bad
    line, or for a manifest without any line; OSError when the file cannot be read."""
    path = os.fspath(path)
    if os.path.isdir(path):
        raise ManifestError([f"{path}: is a folder, not a manifest"])
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except FileNotFoundError:
        raise ManifestError([f"manifest not found: {path}"]) from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ManifestError([f"{path}: not UTF-8 text (byte {exc.start})"]) from None
    return parse_manifest(text, path)


def parse_manifest(text: str, path: str = "<manifest>") -> list:
    """The `Job`s of manifest `text` (JSON Lines; blank lines are skipped), named `path` in
    messages. Raises ManifestError as `read_manifest` does."""
    jobs, errors, ids = [], [], {}
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            job = parse_line(line, number)
            if job.id in ids:
                raise _Bad(f"scene id {job.id!r} is already line {ids[job.id]}'s; give this line "
                           f'its own "id"')
            ids[job.id] = number
            jobs.append(job)
        except _Bad as exc:
            errors.append(f"{path}:{number}: {' '.join(str(exc).split())}")
    if errors:
        raise ManifestError(errors)
    if not jobs:
        raise ManifestError([f"{path}: no scenes (the manifest has no lines)"])
    return jobs


def parse_line(line: str, number: int = 1) -> Job:
    """One manifest line -> `Job`; raises _Bad (a ValueError) saying what is wrong."""
    try:
        entry = json.loads(line, parse_constant=_no_constant)
    except json.JSONDecodeError as exc:
        raise _Bad(f"not valid JSON: {exc.msg} (column {exc.colno})") from None
    if not isinstance(entry, dict):
        raise _Bad(f"must be a JSON object {{...}}, got {_kind(entry)}")
    _check_keys(entry, KEYS, "key")
    scene = entry.get("scene")
    if not isinstance(scene, str) or not scene.strip():
        raise _Bad('"scene" (the scene file\'s path) is required and must be a non-empty string')
    scene_path = os.path.abspath(os.path.expanduser(scene))
    scene_id = entry.get("id")
    if scene_id is None:
        scene_id = re.sub(r"[^A-Za-z0-9._-]", "_", os.path.splitext(os.path.basename(scene_path))[0])
        scene_id = scene_id.lstrip("._-") or "scene"
    elif not isinstance(scene_id, str) or not ID_PATTERN.fullmatch(scene_id):
        raise _Bad(f'"id" must be a folder name of letters, digits, ".", "_" and "-" that starts '
                   f"with a letter or digit (at most 100 characters), got {scene_id!r}")
    width, height = _size(entry.get("size"))
    aovs = _aovs(entry.get("aovs", []))
    options = {key: _option(key, entry[key]) if key in entry else default
               for key, default in RENDER_DEFAULTS.items()}
    views, names = _views(entry.get("views"))
    ambient = _rgb(entry["ambient"], "ambient") if entry.get("ambient") is not None else None
    background = (_rgb(entry["background"], "background")
                  if entry.get("background") is not None else None)
    allow = entry.get("allow_outside_files", False)
    if not isinstance(allow, bool):
        raise _Bad(f'"allow_outside_files" must be true or false, got {_kind(allow)}')
    try:  # the workers' own code, on a unit box: a line that passes builds cameras anywhere
        cameras_for(views, UNIT_BOX, width, height)
    except (ValueError, TypeError) as exc:  # (explicit views' messages name the view)
        raise _Bad(f"views: {exc}" if views["kind"] in GENERATOR_ARGS else str(exc)) from None
    return Job(number, scene_path, scene_id, views, names, width, height, aovs, options,
               ambient, background, allow)


# ------------------------------------------------------------------------------------------------
# the parts of a line


def _no_constant(name):
    raise _Bad(f"{name} is not a number JSON allows")


def _kind(value) -> str:
    names = {dict: "an object", list: "a list", str: "a string", bool: "true/false",
             type(None): "null", int: "a number", float: "a number"}
    return f"{names.get(type(value), type(value).__name__)} {json.dumps(value)[:40]}"


def _check_keys(entry: dict, known, what: str, where: str = "") -> None:
    for key in entry:
        if key not in known:
            close = difflib.get_close_matches(str(key), known, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else f" (known: {', '.join(known)})"
            raise _Bad(f"{where}unknown {what} {key!r}{hint}")


def _number(value, what: str, integer: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _Bad(f"{what} must be a {'whole ' if integer else ''}number, got {_kind(value)}")
    if integer and value != int(value):
        raise _Bad(f"{what} must be a whole number, got {value!r}")
    return int(value) if integer else float(value)


def _matrix(value, rows: int, cols: int, what: str) -> list:
    shape = f"{rows} numbers" if cols == 0 else f"{rows} rows of {cols} numbers"
    if not isinstance(value, list) or len(value) != rows:
        raise _Bad(f"{what} must be a list of {shape}, got {_kind(value)}")
    if cols == 0:
        return [_number(v, what) for v in value]
    out = []
    for row in value:
        if not isinstance(row, list) or len(row) != cols:
            raise _Bad(f"{what} must be a list of {shape}, got a row {_kind(row)}")
        out.append([_number(v, what) for v in row])
    return out


def _size(value) -> tuple:
    if (not isinstance(value, list) or len(value) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
        raise _Bad(f'"size" is required: [width, height] in pixels, e.g. [256, 256]; got '
                   f"{_kind(value) if value is not None else 'none'}")
    w, h = value
    if not (0 < w <= MAX_SIDE and 0 < h <= MAX_SIDE):
        raise _Bad(f'"size" must be two whole numbers in 1..{MAX_SIDE}, got {value}')
    return w, h


def _aovs(value) -> tuple:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise _Bad(f'"aovs" must be a list of names from {", ".join(BATCH_AOVS)}; got {_kind(value)}')
    for name in value:
        if name not in BATCH_AOVS:
            raise _Bad(f'"aovs": unknown buffer {name!r}; known: {", ".join(BATCH_AOVS)} '
                       "(colour is always written)")
    return tuple(a for a in BATCH_AOVS if a in value)


def _option(key: str, value):
    if key in CHOICES:
        if value is None and key == "texture_filter":
            return None
        if value not in CHOICES[key]:
            raise _Bad(f'"{key}" must be one of {", ".join(CHOICES[key])}; got {_kind(value)}')
        return value
    if key == "msaa":
        if isinstance(value, bool) or value not in MSAA_COUNTS:
            raise _Bad(f'"msaa" must be one of {", ".join(map(str, MSAA_COUNTS))}; got {_kind(value)}')
        return int(value)
    if key == "anisotropy":
        v = _number(value, '"anisotropy"')
        if not 1 <= v <= 64:
            raise _Bad(f'"anisotropy" must lie in 1..64, got {value!r}')
        return v
    v = _number(value, f'"{key}"', integer=True)  # ssaa, tile_size
    top = 1024 if key == "tile_size" else 64
    if not 1 <= v <= top:
        raise _Bad(f'"{key}" must lie in 1..{top}, got {value!r}')
    return v


def _rgb(value, key: str) -> list:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value] * 3
    rgb = _matrix(value, 3, 0, f'"{key}" (R, G, B, or one number)')
    if min(rgb) < 0:
        raise _Bad(f'"{key}" must not be negative, got {value}')
    return rgb


def _views(value) -> tuple:
    """(normalised views entry, view names) of a line's "views"."""
    if isinstance(value, dict):
        if len(value) != 1 or next(iter(value)) not in GENERATOR_ARGS:
            raise _Bad('"views" as an object names one generator, {"orbit": {...}}, {"sphere": '
                       f'{{...}}}} or {{"random": {{...}}}}; got keys {", ".join(map(repr, value)) or "none"}')
        kind, args = next(iter(value.items()))
        if not isinstance(args, dict):
            raise _Bad(f'views: "{kind}" takes an object of arguments, got {_kind(args)}')
        _check_keys(args, GENERATOR_ARGS[kind], f"argument of {kind}", "views: ")
        for key in REQUIRED_GENERATOR_ARGS:
            if key not in args:
                raise _Bad(f'views: {kind} needs "{key}" (how many views)')
        norm = {}
        for key, v in args.items():
            if v is None:
                continue
            if key == "target":
                norm[key] = _matrix(v, 3, 0, f"views: {kind}'s target")
            elif key in ("n", "seed"):
                norm[key] = _number(v, f"views: {kind}'s {key}", integer=True)
            else:
                norm[key] = _number(v, f"views: {kind}'s {key}")
        if not 1 <= norm["n"] <= MAX_VIEWS:
            raise _Bad(f"views: {kind}'s n must lie in 1..{MAX_VIEWS}, got {norm['n']}")
        if "seed" in norm and norm["seed"] < 0:
            raise _Bad(f"views: random's seed must not be negative, got {norm['seed']}")
        names = tuple(f"{k:04d}" for k in range(norm["n"]))
        return {"kind": kind, "args": norm}, names
    if isinstance(value, list):
        if not value:
            raise _Bad('"views" is an empty list')
        if len(value) > MAX_VIEWS:
            raise _Bad(f'"views" lists {len(value)} views; at most {MAX_VIEWS}')
        views, names = [], []
        for k, view in enumerate(value):
            norm = _explicit_view(view, f"views[{k}]: ")
            name = norm.pop("name", None) or f"{k:04d}"
            if name in names:
                raise _Bad(f"views[{k}]: view name {name!r} is used twice")
            views.append(norm)
            names.append(name)
        return {"kind": "list", "list": views}, tuple(names)
    raise _Bad('"views" is required: a generator such as {"orbit": {"n": 8, "elevation": 20}} or '
               f"a list of views; got {_kind(value) if value is not None else 'none'}")


def _explicit_view(view, where: str) -> dict:
    if not isinstance(view, dict):
        raise _Bad(f"{where}a view is an object, got {_kind(view)}")
    _check_keys(view, VIEW_KEYS, "key", where)
    placements = [k for k in ("pose", "R", "eye") if k in view]
    if len(placements) != 1:
        raise _Bad(f'{where}place the camera with exactly one of "pose" (4x4 camera-to-world, '
                   f'OpenGL), "R" with "t" (OpenCV world-to-camera) or "eye" (with "target")')
    if ("R" in view) != ("t" in view):
        raise _Bad(f'{where}"R" and "t" go together')
    lenses = [k for k in ("yfov", "K", "xmag") if k in view]
    if len(lenses) > 1 or ("xmag" in view) != ("ymag" in view):
        raise _Bad(f'{where}give at most one lens: "yfov" (degrees), "K" (3x3) or "xmag" with "ymag"')
    norm = {}
    if "name" in view:
        if not isinstance(view["name"], str) or not ID_PATTERN.fullmatch(view["name"]):
            raise _Bad(f'{where}"name" must be a file stem of letters, digits, ".", "_" and "-", '
                       f"got {view['name']!r}")
        norm["name"] = view["name"]
    for key, rows, cols in (("pose", 4, 4), ("R", 3, 3), ("t", 3, 0), ("eye", 3, 0),
                            ("target", 3, 0), ("up", 3, 0), ("K", 3, 3)):
        if view.get(key) is not None:
            norm[key] = _matrix(view[key], rows, cols, f"{where}{key}")
    for key in ("yfov", "xmag", "ymag", "znear", "zfar"):
        if view.get(key) is not None:
            norm[key] = _number(view[key], f"{where}{key}")
    if "yfov" in norm and not 0 < norm["yfov"] < 180:
        raise _Bad(f"{where}yfov is in degrees and must lie in (0, 180), got {norm['yfov']:g}")
    return norm


def chunks(n_views: int, per_task: int, skip=()) -> list:
    """The view ranges [(first, stop), ...] of the tasks for views 0 .. n_views - 1 without
    those in `skip` (a set of indices): each run of consecutive views cut into ranges of
    `per_task` views (the last of a run shorter)."""
    out, first = [], None
    for k in range(n_views + 1):
        if k < n_views and k not in skip and (first is None or k - first < per_task):
            first = k if first is None else first
            continue
        if first is not None:
            out.append((first, k))
            first = None
        if k < n_views and k not in skip:
            first = k
    return out
