"""`renderer batch` on a real Dask LocalCluster (2 worker processes x 1 thread, started once for
the module): the files of a small batch, a rerun that writes nothing, a deleted frame rendered
again, a worker killed in the middle of a task, a bad scene recorded while the others render,
and transforms.json / cameras.json read back into cameras that put points on the same pixels
as the depth maps the batch wrote. The command line's own LocalCluster and its progress lines
are tested once at the end."""
from __future__ import annotations

import functools
import json
import os
import sys

import cloudpickle
import imageio.v3 as iio
import numpy as np
import pytest

import renderer as rd
from batch_scenes import BIG, SMALL, snapshot, write_manifest, write_two_cubes
from renderer.batch_manifest import read_manifest
from renderer.batch_output import ERRORS_FILE
from renderer.batch_run import run_batch
from renderer.batch_task import render_task
from renderer.camera import pose_from_cv
from renderer.cli import main

distributed = pytest.importorskip("distributed")

SIZE = [32, 32]
AOVS = ["depth", "normal", "instance"]  # the library's default variant: compiled by other tests
# The killing task below is defined here, so the workers get it by value (they cannot import
# this test module).
cloudpickle.register_pickle_by_value(sys.modules[__name__])


@pytest.fixture(scope="module")
def cluster():
    """A LocalCluster of 2 worker processes, 1 task thread and 1 renderer thread each; its
    workers inherit this process's environment (PYTHONPATH, NUMBA_CACHE_DIR)."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0", env={"NUMBA_NUM_THREADS": "1"},
                                  silence_logs=40) as lc:
        yield lc


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    return write_two_cubes(tmp_path_factory.mktemp("scenes"))


def _run(manifest, out, cluster, **kw):
    kw.setdefault("progress", False)
    return run_batch(read_manifest(manifest), out, scheduler=cluster.scheduler_address, **kw)


def _files(folder) -> set:
    return {os.path.relpath(os.path.join(r, f), folder) for r, _, fs in os.walk(folder) for f in fs}


def _expected(names, aovs=AOVS) -> set:
    suffix = {"depth": ".depth.npy", "normal": ".normal.png", "instance": ".instance.png"}
    out = set()
    for name in names:
        out |= {f"{name}.png"} | {name + suffix[a] for a in aovs}
    return out | {"transforms.json", "cameras.json"}


def test_a_small_batch_writes_every_file_and_a_rerun_writes_nothing(cluster, scenes, tmp_path):
    manifest = write_manifest(tmp_path / "m.jsonl", [
        {"scene": scenes, "id": "orbit", "views": {"orbit": {"n": 5, "elevation": 25}},
         "size": SIZE, "aovs": AOVS},
        {"scene": scenes, "id": "explicit", "size": SIZE, "aovs": AOVS, "background": [0.1, 0.1, 0.1],
         "views": [{"name": "front", "eye": [0.3, 0.2, 6.0]}, {"name": "top", "eye": [0.0, 6.0, 0.5]}]},
    ])
    out = tmp_path / "out"
    summary = _run(manifest, out, cluster, views_per_task=2)
    assert summary.ok and (summary.rendered, summary.skipped) == (7, 0)
    orbit = _files(out / "orbit")
    assert {f for f in orbit if not f.startswith("_done")} == _expected([f"{k:04d}" for k in range(5)])
    assert sorted(f for f in orbit if f.startswith("_done")) == [
        os.path.join("_done", n) for n in ("000000-000002.json", "000002-000004.json", "000004-000005.json")]
    assert not (out / ERRORS_FILE).exists()
    # the buffers are those of the frame: both cubes seen, instance ids 1 and 2 (0 = background)
    colour = iio.imread(out / "explicit" / "front.png")
    instance = iio.imread(out / "explicit" / "front.instance.png")
    depth = np.load(out / "explicit" / "front.depth.npy")
    assert colour.shape == (32, 32, 3) and instance.dtype == np.uint16 and depth.dtype == np.float32
    assert set(np.unique(instance)) == {0, 1, 2}
    assert np.all((depth > 0) == (instance > 0))
    assert np.all(colour[instance == 0] == round(255 * (1.055 * 0.1 ** (1 / 2.4) - 0.055)))

    before = snapshot(out)
    again = _run(manifest, out, cluster, views_per_task=2)
    assert (again.rendered, again.skipped) == (0, 7)
    assert snapshot(out) == before  # same inodes, mtimes and sizes: nothing written

    os.unlink(out / "orbit" / "0003.normal.png")
    third = _run(manifest, out, cluster, views_per_task=2)
    assert (third.rendered, third.skipped) == (1, 6)
    after = snapshot(out)
    changed = {f for f in after if after[f] != before.get(f)}
    assert changed == {os.path.join("orbit", n) for n in ("0003.png", "0003.depth.npy", "0003.normal.png",
                                                         "0003.instance.png")}

    forced = _run(manifest, out, cluster, views_per_task=2, force=True)
    assert forced.rendered == 7
    assert all(snapshot(out)[f][1] > after[f][1] for f in after if f.endswith(".png"))


def _kill_once(flag: str, spec):
    """The batch's task, except that the first task to get here writes its first view, leaves
    a half-written file behind as a killed write would, and kills its worker process."""
    def on_view(k):
        if k != spec["first"]:
            return
        try:
            os.close(os.open(flag, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            return  # killed once already
        name = spec["job"].names[k + 1]
        with open(os.path.join(spec["folder"], f".{name}.half0000.png"), "wb") as fh:
            fh.write(b"\x89PNG half")
        os._exit(1)

    return render_task(spec, on_view=on_view)


def test_a_killed_worker_loses_no_frame_and_writes_none_twice(cluster, scenes, tmp_path):
    manifest = write_manifest(tmp_path / "m.jsonl", [
        {"scene": scenes, "id": "cubes", "views": {"sphere": {"n": 6}}, "size": SIZE, "aovs": AOVS}])
    out = tmp_path / "out"
    flag = str(tmp_path / "killed")
    summary = _run(manifest, out, cluster, views_per_task=3, task=functools.partial(_kill_once, flag))
    assert os.path.exists(flag)  # a worker did die
    assert summary.ok and summary.rendered == 6
    names = [f"{k:04d}" for k in range(6)]
    files = _files(out / "cubes")
    assert {f for f in files if not f.startswith("_done")} == _expected(names)  # no leftovers
    assert len([f for f in files if f.startswith("_done")]) == 2
    cameras = json.loads((out / "cubes" / "cameras.json").read_text())["views"]
    assert [v["name"] for v in cameras] == names


def test_a_bad_scene_is_recorded_and_the_others_render(cluster, scenes, tmp_path):
    broken = tmp_path / "broken.obj"
    broken.write_text("v 0 0 0\nv 1 0 0\nf 1 2 7\n")
    manifest = write_manifest(tmp_path / "m.jsonl", [
        {"scene": scenes, "id": "good", "views": {"orbit": {"n": 2}}, "size": SIZE, "aovs": AOVS},
        {"scene": str(broken), "views": {"orbit": {"n": 2}}, "size": SIZE},
        {"scene": str(tmp_path / "missing.obj"), "views": {"orbit": {"n": 3}}, "size": SIZE},
        {"scene": scenes, "id": "good2", "views": {"random": {"n": 2, "seed": 3}}, "size": SIZE},
    ])
    out = tmp_path / "out"
    summary = _run(manifest, out, cluster)
    assert not summary.ok and summary.rendered == 4 and summary.failed_frames == 5
    records = [json.loads(line) for line in (out / ERRORS_FILE).read_text().splitlines()]
    assert sorted((r["line"], r["id"]) for r in records) == [(2, "broken"), (3, "missing")]
    for r in records:
        assert "\n" not in r["error"] and "Traceback" not in r["error"]
    by_id = {r["id"]: r for r in records}
    assert "out of range" in by_id["broken"]["error"] or "index" in by_id["broken"]["error"]
    assert by_id["missing"]["error"] == f"scene file not found: {tmp_path / 'missing.obj'}"
    assert by_id["missing"]["views"] == ["0000", "0002"]
    assert (out / "good" / "transforms.json").exists() and (out / "good2" / "0001.png").exists()
    assert not (out / "broken" / "transforms.json").exists()
    # the command line says so in its exit status, and names the failures in one line each
    assert main(["batch", manifest, "--out", str(out), "--scheduler", cluster.scheduler_address]) == 1


def _project(K, R, t, points):
    """(N, 2) OpenCV pixel coordinates and (N,) depths of world points (N, 3)."""
    cam = points @ np.asarray(R).T + np.asarray(t)
    uvw = cam @ np.asarray(K).T
    return uvw[:, :2] / uvw[:, 2:], cam[:, 2]


def test_the_camera_files_read_back_into_cameras_that_reproject_the_depth_maps(cluster, scenes, tmp_path):
    manifest = write_manifest(tmp_path / "m.jsonl", [
        {"scene": scenes, "id": "cubes", "views": {"orbit": {"n": 3, "elevation": 30, "azimuth": 20}},
         "size": [32, 24], "aovs": ["depth"]},
        {"scene": scenes, "id": "calibrated", "size": [32, 24], "aovs": ["depth"], "views": [
            {"K": [[30.0, 0, 17.25], [0, 26.0, 10.5], [0, 0, 1]], "eye": [1.0, 2.0, 6.5]}]},
    ])
    out = tmp_path / "out"
    assert _run(manifest, out, cluster).ok
    scene = rd.Scene.load(scenes)
    generated = rd.views.orbit(3, 30, azimuth=20, bounds=scene, aspect=32 / 24)
    for scene_id, truth in (("cubes", generated), ("calibrated", None)):
        folder = out / scene_id
        transforms = json.loads((folder / "transforms.json").read_text())
        views = json.loads((folder / "cameras.json").read_text())["views"]
        assert len(transforms["frames"]) == len(views)
        for k, (frame, view) in enumerate(zip(transforms["frames"], views)):
            fx, fy = frame.get("fl_x", transforms["fl_x"]), frame.get("fl_y", transforms["fl_y"])
            cx, cy = frame.get("cx", transforms["cx"]), frame.get("cy", transforms["cy"])
            from_nerf = rd.Camera.from_intrinsics(fx, fy, cx, cy, transforms["w"], transforms["h"],
                                                  pose=frame["transform_matrix"])
            K, R, t = view["K"], view["R"], view["t"]
            from_cv = rd.Camera.from_intrinsics(K[0][0], K[1][1], K[0][2], K[1][2], view["width"],
                                                view["height"], pose=pose_from_cv(R, t))
            assert np.allclose(from_nerf.pose, from_cv.pose, atol=1e-12)
            assert np.allclose(from_nerf.K(32, 24), K, atol=1e-12)
            if truth is not None:  # the very camera the batch rendered with
                assert np.allclose(truth[k].K(32, 24), K, atol=1e-12)
                assert np.allclose(truth[k].world_to_camera_cv(), np.concatenate(
                    [np.array(R), np.array(t)[:, None]], 1), atol=1e-12)
            else:
                assert K == [[30.0, 0, 17.25], [0, 26.0, 10.5], [0, 0, 1]]
            # Unproject every drawn pixel's centre with its depth through cameras.json, then
            # project the point with the camera read from transforms.json: the same pixel, and
            # the point lies on a cube's surface.
            depth = np.load(folder / frame["depth_file_path"])
            v, u = np.nonzero(depth)
            assert len(u) > 30
            d = depth[v, u].astype(np.float64)
            rays = np.stack([(u - K[0][2]) / K[0][0], (v - K[1][2]) / K[1][1], np.ones_like(d)], 1)
            world = (rays * d[:, None] - np.array(t)) @ np.array(R)
            Kn = from_nerf.K(32, 24)
            Rt = from_nerf.world_to_camera_cv()
            uv, z = _project(Kn, Rt[:, :3], Rt[:, 3], world)
            assert np.abs(uv - np.stack([u, v], 1)).max() < 1e-4
            assert np.allclose(z, d, rtol=1e-6)
            surface = np.minimum(*[np.abs(np.max(np.abs(world - c) / h, axis=1) - 1.0) for c, h in (BIG, SMALL)])
            assert np.quantile(surface, 0.95) < 1e-3, np.quantile(surface, 0.95)


def test_the_command_line_starts_its_own_local_cluster_and_reports_progress(scenes, tmp_path, capsys):
    manifest = write_manifest(tmp_path / "m.jsonl", [
        {"scene": scenes, "views": {"orbit": {"n": 10}}, "size": [16, 16]}])
    out = tmp_path / "out"
    assert main(["batch", manifest, "--out", str(out), "--workers", "1", "--threads-per-worker", "1",
                 "--views-per-task", "1"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("renderer: batch: 10 tasks, 10 frames to render; dashboard: http")
    steps = [line for line in err if " frames (" in line]
    assert [s.split()[2] for s in steps] == [f"{k}/10" for k in range(1, 11)]  # every 10 %
    assert err[-1].startswith("renderer: batch: 10 frames rendered in ") and err[-1].endswith(f"; output in {out}")
    assert len(_files(out / "two_cubes")) == 10 + 2 + 10  # colour, the json files, markers
    assert main(["batch", manifest, "--out", str(out)]) == 0  # done: no cluster at all
    assert capsys.readouterr().err.splitlines()[0] == (
        "renderer: batch: all 10 frames are done already (--force renders them again)")
