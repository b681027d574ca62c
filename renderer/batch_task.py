"""One batch task, as a Dask worker runs it: one scene x a range of its views, rendered and
written to the scene's folder, then its done-marker (renderer/batch_output.py).

`render_task(spec)` returns a dict, never raising for bad input: a scene that cannot be loaded,
or a view that cannot be rendered (ValueError, OSError, TypeError: the same causes the command
line reports in one line) comes back as {"ok": False, "error": "one line"}, so that Dask does
not retry what will fail again. Anything else (a bug, MemoryError) is raised, and Dask retries
the task; a worker that dies takes its task with it, and the scheduler runs it again on another.

A worker keeps the last few scenes it loaded (`MAX_SCENES`), so the tasks of one scene that land
on the same worker load it once and share its flattened geometry and textures.
"""
from __future__ import annotations

import os
import time
import warnings
from collections import OrderedDict

import numpy as np

from . import batch_output as bo
from .batch_cameras import camera_record, cameras_for

MAX_SCENES = 2  # per worker: a scene's tasks usually run back to back
DEFAULT_AMBIENT = 0.1  # as the command line's (renderer/cli.py): files rarely carry one
_SCENES: OrderedDict = OrderedDict()  # (path, allow_outside, mtime_ns, size) -> _Loaded


class _Loaded:
    """A loaded scene with what the file itself gave (its lights, ambient and background), which
    each view starts from, and the one-line warnings loading it raised."""

    def __init__(self, scene, messages):
        self.scene = scene
        self.lights = list(scene.lights)
        self.ambient = np.array(scene.ambient, dtype=np.float64)
        self.background = np.array(scene.background, dtype=np.float64)
        self.bounds = scene.bounds()
        self.warnings = messages


def one_line(exc: BaseException) -> str:
    """An exception as the command line prints it: one line, the file named, no errno."""
    if isinstance(exc, OSError) and exc.strerror and exc.filename:
        text = f"{exc.filename}: {exc.strerror}"
    else:
        text = str(exc)
    return " ".join(text.split()) or type(exc).__name__


def _load(job) -> _Loaded:
    from .loading import load_scene

    stat = os.stat(job.scene) if os.path.isfile(job.scene) else None
    key = (job.scene, job.allow_outside_files) + ((stat.st_mtime_ns, stat.st_size) if stat else ())
    hit = _SCENES.get(key)
    if hit is not None:
        _SCENES.move_to_end(key)
        return hit
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = load_scene(job.scene, allow_outside=job.allow_outside_files)
    messages = [" ".join(str(w.message).split()) for w in caught
                if issubclass(w.category, UserWarning) and w.category.__module__.startswith("renderer")]
    loaded = _SCENES[key] = _Loaded(scene, messages)
    if len(_SCENES) > MAX_SCENES:
        while len(_SCENES) > MAX_SCENES:
            _SCENES.popitem(last=False)
        # The renderer's caches hold work for scenes this worker will not see again (decoded
        # images are kept by file path until their byte budget): a worker going through
        # thousands of scenes keeps a flat RSS only if it lets them go with the scene.
        from .caches import clear_caches

        clear_caches()
    return loaded


def _lit(loaded: _Loaded, job, camera):
    """The loaded scene set up for one view: the file's lights, or a headlight that follows the
    camera when it has none (as the command line does); the line's ambient and background, or
    the file's (ambient DEFAULT_AMBIENT when the file has none)."""
    from .headlight import headlight

    scene = loaded.scene
    scene.lights = list(loaded.lights) or [headlight(camera, loaded.bounds)]
    if job.ambient is not None:
        scene.ambient = np.asarray(job.ambient, dtype=np.float64)
    else:
        scene.ambient = loaded.ambient if np.any(loaded.ambient) else np.full(3, DEFAULT_AMBIENT)
    scene.background = (np.asarray(job.background, dtype=np.float64) if job.background is not None
                        else loaded.background)
    return scene


RENDER_AOVS = {"depth": "depth", "normal": "normal", "id": "triangle_id", "instance": "instance",
               "label": "label"}


def _write_view(folder: str, name: str, frame, aovs) -> list:
    """Write one view's files (colour last: a view whose colour image exists has all its files
    unless one was deleted since). Returns their names."""
    from .image_output import write_color_image, write_normal_png, write_npy, write_uint16_png

    files = bo.view_files(name, aovs)
    path = {f: os.path.join(folder, f) for f in files}
    for aov, f in zip(aovs, files[1:]):
        if aov == "depth":
            write_npy(path[f], np.asarray(frame.depth, dtype=np.float32))
        elif aov == "normal":
            write_normal_png(path[f], frame.normal)
        elif aov == "id":
            write_npy(path[f], np.asarray(frame.triangle_id, dtype=np.int32))
        elif aov == "instance":
            write_uint16_png(path[f], frame.instance_id + 1, "instance id + 1")
        elif aov == "label":
            write_uint16_png(path[f], frame.label, "label")
    write_color_image(path[files[0]], frame.color)
    return files


def render_task(spec: dict, on_view=None) -> dict:
    """Render and write views [spec["first"], spec["stop"]) of spec["job"] (a
    renderer.batch_manifest.Job) into spec["folder"], then the done-marker holding
    spec["hash"]; with spec["redo"] (view indices), only those views (a rerun's views with a
    file missing; the marker stays, since its hash already matches). on_view(k), if given, is
    called after view k's files are written.

    Returns {"ok": True, "frames": count, "cameras": [camera records], "warnings": [...],
    "seconds": wall time, "pid": worker process} or {"ok": False, "error": "one line",
    "frames": count, ...} for input that cannot be rendered."""
    job, first, stop, folder = spec["job"], spec["first"], spec["stop"], spec["folder"]
    start = time.perf_counter()
    redo = set(spec.get("redo", range(first, stop)))
    result = {"ok": True, "frames": len(redo), "warnings": [], "pid": os.getpid()}
    try:
        os.makedirs(folder, exist_ok=True)
        if "redo" not in spec:
            bo.drop_overlapping_markers(folder, first, stop)  # from here on: not done
        bo.remove_stale_temporaries(folder, [job.names[k] for k in redo])
        loaded = _load(job)
        result["warnings"] = loaded.warnings
        cameras = cameras_for(job.views, loaded.bounds, job.width, job.height)[first:stop]
        from .render import render

        aovs = tuple(RENDER_AOVS[a] for a in job.aovs)
        files, records = [], []
        with np.errstate(all="ignore"):
            for k, (name, camera) in enumerate(zip(job.names[first:stop], cameras), start=first):
                records.append(camera_record(name, camera, job.width, job.height))
                if k not in redo:  # its files are there (spec["redo"]: a rerun's missing ones)
                    files += bo.view_files(name, job.aovs)
                    continue
                scene = _lit(loaded, job, camera)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # reported once per scene, when it loaded
                    frame = render(scene, camera, job.width, job.height, aovs=aovs, **_options(job))
                files += _write_view(folder, name, frame, job.aovs)
                if on_view is not None:
                    on_view(k)
        bo.write_marker(folder, first, stop, spec["hash"], files, records)
        result["cameras"] = records
    except (ValueError, OSError, TypeError) as exc:
        result.update(ok=False, error=one_line(exc))
    result["seconds"] = time.perf_counter() - start
    return result


def _options(job) -> dict:
    options = dict(job.options)
    if options.get("texture_filter") is None:
        options.pop("texture_filter", None)  # each texture's own filter
    return options
