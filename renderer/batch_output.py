"""The files of a batch (docs/batch.md#output): where each goes, the done-markers that make a
rerun skip finished work, the dataset's camera files and the error log.

    DIR/<scene-id>/<view>.png             colour, sRGB, 8-bit
    DIR/<scene-id>/<view>.depth.npy       eye depth, float32 (H, W), 0 where nothing was drawn
    DIR/<scene-id>/<view>.normal.png      world-space unit normals, [-1, 1] -> [0, 255]
    DIR/<scene-id>/<view>.id.npy          triangle ids, int32 (H, W), -1 for background
    DIR/<scene-id>/<view>.instance.png    instance index + 1, 16-bit grey (0 = background)
    DIR/<scene-id>/<view>.label.png       the instance's label, 16-bit grey (0 = background)
    DIR/<scene-id>/transforms.json        NeRF form: intrinsics, and per frame its OpenGL pose
    DIR/<scene-id>/cameras.json           per view: OpenCV K and world-to-camera R, t
    DIR/<scene-id>/_done/<first>-<stop>.json   a task's done-marker, written after its files
    DIR/_errors.jsonl                     one JSON object per failed task of the latest run

Every file is written under a temporary name beside it and renamed into place
(renderer/image_output.py `atomic_write`), so a file that exists is whole. A task's marker is
written last and holds the hash of the task's spec: a task is done when its marker's hash
matches and every file it lists exists.
"""
from __future__ import annotations

import glob
import hashlib
import json
import math
import os
import re

from .image_output import write_bytes

BATCH_FORMAT = 1  # bump when the files a task writes change, so that old markers stop matching
DONE_FOLDER = "_done"
ERRORS_FILE = "_errors.jsonl"
AOV_SUFFIXES = {"depth": ".depth.npy", "normal": ".normal.png", "id": ".id.npy",
                "instance": ".instance.png", "label": ".label.png"}


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("renderer")
    except Exception:
        return "0.1.0"


def scene_folder(out: str, scene_id: str) -> str:
    return os.path.join(out, scene_id)


def view_files(name: str, aovs) -> list:
    """The file names (relative to the scene's folder) of one view: colour first, then one per
    AOV in `aovs` (names of renderer.batch_manifest.BATCH_AOVS)."""
    return [f"{name}.png"] + [name + AOV_SUFFIXES[a] for a in aovs]


def task_files(job, first: int, stop: int) -> list:
    """The file names (relative to the scene's folder) that the task of views [first, stop)
    of `job` (a renderer.batch_manifest.Job) writes, its marker excepted."""
    return [f for name in job.names[first:stop] for f in view_files(name, job.aovs)]


def task_hash(job, first: int, stop: int) -> str:
    """sha256 (hex) of everything that decides what the task of views [first, stop) writes:
    the line's spec, the range, the renderer's version and BATCH_FORMAT. The scene file's
    contents are not in it: after editing a scene, rerun with --force."""
    spec = {"job": job.spec(), "first": first, "stop": stop, "renderer": _version(),
            "format": BATCH_FORMAT}
    text = json.dumps(spec, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def marker_path(folder: str, first: int, stop: int) -> str:
    return os.path.join(folder, DONE_FOLDER, f"{first:06d}-{stop:06d}.json")


_MARKER_NAME = re.compile(r"(\d{6,})-(\d{6,})\.json")


def marker_ranges(folder: str) -> list:
    """The view ranges [(first, stop), ...] of the done-markers in a scene's folder, sorted."""
    try:
        names = os.listdir(os.path.join(folder, DONE_FOLDER))
    except OSError:
        return []
    found = (_MARKER_NAME.fullmatch(n) for n in names)
    return sorted((int(m.group(1)), int(m.group(2))) for m in found
                  if m and int(m.group(1)) < int(m.group(2)))


def drop_overlapping_markers(folder: str, first: int, stop: int) -> None:
    """Remove every marker whose range meets [first, stop), before a task renders those views
    again: a task killed half-way through is then never taken for done, and the markers of a
    scene never overlap (the planner only sends fresh tasks over views no valid marker covers,
    so what is removed here claimed nothing that is still done)."""
    for a, b in marker_ranges(folder):
        if a < stop and first < b:
            try:
                os.unlink(marker_path(folder, a, b))
            except FileNotFoundError:
                pass


def read_marker(path: str) -> dict | None:
    """A done-marker's contents, or None when it is missing or unreadable."""
    try:
        with open(path, encoding="utf-8") as fh:
            marker = json.load(fh)
    except (OSError, ValueError):
        return None
    return marker if isinstance(marker, dict) else None


def missing_views(folder: str, job, first: int, stop: int, digest: str) -> list:
    """The indices of the views in [first, stop) that the task must render: none when its
    marker's hash is `digest` and every file it writes is in `folder`; those with a file
    missing when the hash matches; all of them otherwise (no marker, or another spec's)."""
    marker = read_marker(marker_path(folder, first, stop))
    if marker is None or marker.get("hash") != digest:
        return list(range(first, stop))
    return [k for k in range(first, stop)
            if not all(os.path.isfile(os.path.join(folder, f))
                       for f in view_files(job.names[k], job.aovs))]


def write_marker(folder: str, first: int, stop: int, digest: str, files: list, cameras: list) -> None:
    """Write the task's done-marker (last of its files): hash, the files, the cameras' records;
    left as it is when it holds exactly that already."""
    os.makedirs(os.path.join(folder, DONE_FOLDER), exist_ok=True)
    write_json_if_changed(marker_path(folder, first, stop),
                          {"hash": digest, "renderer": _version(), "files": files, "cameras": cameras})


def remove_stale_temporaries(folder: str, names) -> None:
    """Remove the temporary files that a killed attempt at writing these views' files left
    (`atomic_write` names them ".<stem>.<random><ext>" beside the file)."""
    for name in names:
        for path in glob.glob(os.path.join(glob.escape(folder), f".{glob.escape(name)}.*")):
            try:
                os.unlink(path)
            except OSError:
                pass


def write_json(path: str, value, indent: int | None = None) -> None:
    """Write `value` as JSON (UTF-8, NaN refused) under a temporary name, then rename."""
    data = (json.dumps(value, indent=indent, allow_nan=False) + "\n").encode("utf-8")
    write_bytes(path, data)


_NUMBER_LIST = re.compile(r"\[\s*(-?[0-9][-+0-9.eE]*(?:,\s*-?[0-9][-+0-9.eE]*)*)\s*\]")


def pretty_json(value) -> str:
    """`value` as indented JSON with each list of numbers (a matrix row, a vector) on one line."""
    text = json.dumps(value, indent=2, allow_nan=False)
    return _NUMBER_LIST.sub(lambda m: "[" + ", ".join(p.strip() for p in m.group(1).split(",")) + "]",
                            text) + "\n"


def write_json_if_changed(path: str, value) -> bool:
    """Write `value` as JSON (`pretty_json`) to `path` unless the file already holds exactly
    that text (so a rerun that changes nothing writes nothing). Returns whether it wrote."""
    text = pretty_json(value)
    try:
        with open(path, encoding="utf-8") as fh:
            if fh.read() == text:
                return False
    except (OSError, ValueError):
        pass
    data = text.encode("utf-8")
    write_bytes(path, data)
    return True


# ------------------------------------------------------------------------------------------------
# the dataset's camera files


def transforms_json(records: list, aovs) -> dict:
    """NeRF's transforms.json (instant-ngp / nerfstudio form) from the views' camera records
    (renderer.batch_cameras.camera_record), in view order: the first perspective view's
    camera_angle_x, fl_x, fl_y, cx, cy (OpenCV pixels, (0, 0) the centre of the top-left
    pixel), w, h at the top; a frame whose intrinsics differ carries its own. Each frame has
    file_path (the colour image, relative to the file), transform_matrix (the (4, 4)
    camera-to-world pose, OpenGL axes: the camera looks down -Z with +Y up), and
    depth_file_path when depth was rendered. An orthographic view's frame gives xmag, ymag."""
    out: dict = {}
    shared = None
    frames = []
    for rec in records:
        frame = {"file_path": f"{rec['name']}.png", "transform_matrix": rec["pose"]}
        if "depth" in aovs:
            frame["depth_file_path"] = rec["name"] + AOV_SUFFIXES["depth"]
        if rec["projection"] == "orthographic":
            frame.update(camera_model="ORTHOGRAPHIC", xmag=rec["xmag"], ymag=rec["ymag"],
                         w=rec["width"], h=rec["height"])
        else:
            intr = _nerf_intrinsics(rec)
            if shared is None:
                shared = intr
                out.update(intr)
            elif intr != shared:
                frame.update(intr)
        frames.append(frame)
    if shared is None:  # every view orthographic: no pinhole intrinsics to share
        out.update(w=records[0]["width"], h=records[0]["height"])
    out["camera_model"] = "PINHOLE"  # nerfstudio's name for K without distortion
    out["frames"] = frames
    return out


def _nerf_intrinsics(rec: dict) -> dict:
    K = rec["K"]
    fx, fy, cx, cy = K[0][0], K[1][1], K[0][2], K[1][2]
    w, h = rec["width"], rec["height"]
    return {"camera_angle_x": 2.0 * math.atan(w / (2.0 * fx)),
            "camera_angle_y": 2.0 * math.atan(h / (2.0 * fy)),
            "fl_x": fx, "fl_y": fy, "cx": cx, "cy": cy, "w": w, "h": h}


def cameras_json(records: list) -> dict:
    """cameras.json: per view (in order) its name, file, width, height, projection, OpenCV K
    ((3, 3); absent for an orthographic view, which has xmag, ymag), and world-to-camera R
    ((3, 3)) and t ((3,)) with X_cv = R X_world + t in OpenCV's camera frame (+X right, +Y
    down, +Z forward), and znear / zfar (null: no far plane)."""
    views = []
    for rec in records:
        view = {"name": rec["name"], "file_path": f"{rec['name']}.png", "width": rec["width"],
                "height": rec["height"], "projection": rec["projection"]}
        for key in ("K", "xmag", "ymag", "R", "t", "znear", "zfar"):
            if key in rec:
                view[key] = rec[key]
        views.append(view)
    return {"convention": "OpenCV: X_cv = R X_world + t; u = fx X/Z + cx, v = fy Y/Z + cy, "
                          "(0, 0) the centre of the top-left pixel",
            "views": views}


def write_scene_files(folder: str, records: list, aovs) -> bool:
    """Write transforms.json and cameras.json of a scene whose tasks are all done, unless they
    hold these already. Returns whether anything was written."""
    a = write_json_if_changed(os.path.join(folder, "transforms.json"), transforms_json(records, aovs))
    b = write_json_if_changed(os.path.join(folder, "cameras.json"), cameras_json(records))
    return a or b


def write_errors(out: str, errors: list) -> None:
    """DIR/_errors.jsonl holding `errors` (dicts, one JSON line each), rewritten whole; removed
    when there are none (a rerun that fixed everything leaves no stale record)."""
    path = os.path.join(out, ERRORS_FILE)
    if not errors:
        try:
            os.unlink(path)
        except FileNotFoundError:
            pass
        return
    data = "".join(json.dumps(e, allow_nan=False) + "\n" for e in errors).encode("utf-8")
    write_bytes(path, data)
