"""Dataset throughput: frames per second of `renderer batch` against rendering in-process, and
the workers' memory over a long run. Writes bench/results/batch.md and the README's picture of
one view's outputs, bench/results/batch_view.png.

    python bench/batch.py [--frames N] [--long-scenes S] [--long-views V]

Frames: 256x256 colour + depth + instance views (orbits of N views, 16 per task) of Spot
(scenes/spot/spot.obj) and of a textured glTF (scenes/box_textured/BoxTextured.gltf), each
written to files as the batch writes them (PNG, .depth.npy, 16-bit .instance.png), in four
setups: in-process `rd.render_views` (2 renderer threads, and 1 for the efficiency's baseline),
a LocalCluster of 1 worker x 2 threads, one of 2 workers x 1 thread, and a scheduler started by
hand with `dask scheduler` and two `dask worker` processes (1 thread each) that the batch joins
with --scheduler. A batch's frames per second are its frames over the time from its first task
submitted to its last result in; the start-up (cluster up, workers warmed) is given apart.
Scaling efficiency = frames/s / (2 x the in-process 1-thread frames/s): 1.0 would be perfect
use of the machine's two cores.

The long run renders S copies of the two scenes (each copy its own file, so each is loaded,
flattened and cached anew), V views each, on 2 workers x 1 thread, and samples every worker's
RSS after each of its tasks.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import platform
import shutil
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("RENDERER_QUIET", "1")  # no compile messages between the figures

import renderer as rd  # noqa: E402
from renderer.batch_cameras import cameras_for  # noqa: E402
from renderer.batch_manifest import read_manifest  # noqa: E402
from renderer.batch_run import run_batch  # noqa: E402
from renderer.batch_task import RENDER_AOVS, _lit, _load, _write_view, render_task  # noqa: E402

SIZE = 256
AOVS = ["depth", "instance"]
SCENES = {"Spot": ROOT / "scenes" / "spot" / "spot.obj",
          "textured glTF (BoxTextured)": ROOT / "scenes" / "box_textured" / "BoxTextured.gltf"}
RESULTS = HERE / "results"
EXAMPLE = ('{"scene": "scenes/spot/spot.obj", "views": {"orbit": {"n": 8, "elevation": 20, '
           '"azimuth": 145}}, "size": [256, 256], "aovs": ["depth", "normal", "instance"]}')


def _manifest(path, entries) -> str:
    import json

    with open(path, "w") as fh:
        for e in entries:
            fh.write(json.dumps(e) + "\n")
    return str(path)


def _line(scene, n, scene_id=None, aovs=AOVS):
    entry = {"scene": str(scene), "views": {"orbit": {"n": n, "elevation": 20}}, "size": [SIZE, SIZE],
             "aovs": list(aovs)}
    if scene_id:
        entry["id"] = scene_id
    return entry


def in_process(manifest: str, out: str, threads: int) -> float:
    """Frames/s of rd.render_views over the manifest's one line, writing the batch's files."""
    (job,) = read_manifest(manifest)
    loaded = _load(job)
    cameras = cameras_for(job.views, loaded.bounds, job.width, job.height)
    aovs = tuple(RENDER_AOVS[a] for a in job.aovs)
    os.makedirs(out, exist_ok=True)
    for frame in rd.render_views(_lit(loaded, job, cameras[0]), cameras[:2], SIZE, SIZE, aovs=aovs,
                                 threads=threads):
        pass  # warm: kernels, caches
    start = time.perf_counter()
    # the headlight follows each camera: the scene is re-lit per view, as a batch task does
    for name, camera in zip(job.names, cameras):
        frame = next(rd.render_views(_lit(loaded, job, camera), [camera], SIZE, SIZE, aovs=aovs,
                                     threads=threads))
        _write_view(out, name, frame, job.aovs)
    return len(cameras) / (time.perf_counter() - start)


def batch(manifest: str, out: str, **kw):
    """(frames/s, start-up seconds) of a forced batch over the manifest."""
    summary = run_batch(read_manifest(manifest), out, force=True, progress=False, **kw)
    assert summary.ok, summary.errors
    return summary.rendered / summary.render_seconds, summary.startup_seconds


class HandStarted:
    """`dask scheduler` and two `dask worker` processes (1 task thread, NUMBA_NUM_THREADS=1
    each), started as a user would by hand, on a free port; stopped by their process ids."""

    def __enter__(self):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        self.address = f"tcp://127.0.0.1:{port}"
        env = dict(os.environ, NUMBA_NUM_THREADS="1")
        quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        self.procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host",
                                        "127.0.0.1", "--port", str(port), "--no-dashboard"], **quiet)]
        for _ in range(600):
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.1)
        for k in range(2):
            self.procs.append(subprocess.Popen([sys.executable, "-m", "dask", "worker", self.address,
                                                "--nthreads", "1", "--no-dashboard", "--name", f"w{k}"],
                                               **quiet))
        from distributed import Client

        with Client(self.address) as client:
            client.wait_for_workers(2, timeout=120)
        return self

    def __exit__(self, *exc):
        for p in self.procs[::-1]:
            p.terminate()
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
        return False


def rss_task(spec):
    """The batch's task, with the worker's resident memory after it (bytes) in its result."""
    import psutil

    result = render_task(spec)
    result["rss"] = psutil.Process().memory_info().rss
    return result


def long_run(tmp: str, copies: int, views: int):
    """RSS samples {pid: [(frames the worker had rendered, rss MiB)]} and the frames/s of a batch
    over `copies` copies of each scene (their own files), `views` views each."""
    entries = []
    for k in range(copies):
        for label, path in SCENES.items():
            folder = os.path.join(tmp, "copies", f"{path.stem}_{k:03d}")
            shutil.copytree(path.parent, folder)
            entries.append(_line(os.path.join(folder, path.name), views, f"{path.stem}_{k:03d}"))
    manifest = _manifest(os.path.join(tmp, "long.jsonl"), entries)
    samples: dict = {}
    frames: dict = {}

    def on_result(spec, result):
        pid = result.get("pid")
        frames[pid] = frames.get(pid, 0) + result.get("frames", 0)
        samples.setdefault(pid, []).append((frames[pid], result["rss"] / 2 ** 20))

    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    summary = run_batch(read_manifest(manifest), os.path.join(tmp, "long_out"), workers=2,
                        threads_per_worker=1, progress=False, task=rss_task, on_result=on_result)
    assert summary.ok, summary.errors
    return samples, summary.rendered, summary.rendered / summary.render_seconds


def view_picture(tmp: str) -> None:
    """bench/results/batch_view.png: view 0000 of the README's example manifest, its colour,
    depth (near bright, background black), normals and instance mask side by side."""
    from PIL import Image

    import imageio.v3 as iio

    manifest = os.path.join(tmp, "example.jsonl")
    with open(manifest, "w") as fh:
        fh.write(EXAMPLE + "\n")
    cwd = os.getcwd()
    os.chdir(ROOT)  # the example's scene path is relative to the clone's root
    try:
        summary = run_batch(read_manifest(manifest), os.path.join(tmp, "example_out"), workers=1,
                            progress=False, force=True)
    finally:
        os.chdir(cwd)
    assert summary.ok, summary.errors
    folder = os.path.join(tmp, "example_out", "spot")
    colour = iio.imread(os.path.join(folder, "0000.png"))
    depth = np.load(os.path.join(folder, "0000.depth.npy"))
    drawn = depth > 0
    grey = np.zeros(depth.shape)
    if drawn.any():
        lo, hi = depth[drawn].min(), depth[drawn].max()
        grey[drawn] = 1.0 - 0.8 * (depth[drawn] - lo) / max(hi - lo, 1e-9)
    depth_rgb = np.repeat((grey * 255).round().astype(np.uint8)[..., None], 3, axis=2)
    normal = iio.imread(os.path.join(folder, "0000.normal.png"))
    instance = iio.imread(os.path.join(folder, "0000.instance.png"))
    palette = np.array([[0, 0, 0], [255, 179, 71], [94, 156, 255], [120, 220, 120]], np.uint8)
    mask = palette[np.minimum(instance, len(palette) - 1)]
    gap = np.full((SIZE, 6, 3), 255, np.uint8)
    strip = np.concatenate([colour, gap, depth_rgb, gap, normal, gap, mask], axis=1)
    Image.fromarray(strip).save(RESULTS / "batch_view.png", optimize=True)


SETUPS = ("in-process `rd.render_views`, 1 thread", "in-process `rd.render_views`, 2 threads",
          "LocalCluster, 1 worker x 2 threads", "LocalCluster, 2 workers x 1 thread",
          "`dask scheduler` + 2 `dask worker` (1 thread each), `--scheduler`")


def setups(manifest: str, tmp: str):
    """(name, run) per setup; run() -> (frames/s, start-up seconds or None)."""
    def hand_started():
        with HandStarted() as hand:
            return batch(manifest, os.path.join(tmp, "sched"), scheduler=hand.address)

    runs = (lambda: (in_process(manifest, os.path.join(tmp, "inproc1"), threads=1), None),
            lambda: (in_process(manifest, os.path.join(tmp, "inproc2"), threads=2), None),
            lambda: batch(manifest, os.path.join(tmp, "w1t2"), workers=1, threads_per_worker=2),
            lambda: batch(manifest, os.path.join(tmp, "w2t1"), workers=2, threads_per_worker=1),
            hand_started)
    return zip(SETUPS, runs)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=160, help="views per scene and setup")
    parser.add_argument("--long-scenes", type=int, default=16, help="copies of each scene in the long run")
    parser.add_argument("--long-views", type=int, default=20, help="views per copy in the long run")
    parser.add_argument("--rounds", type=int, default=2, help="rounds of every setup; the best is kept")
    args = parser.parse_args(argv)
    RESULTS.mkdir(exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-batch-") as tmp:
        view_picture(tmp)
        for label, path in SCENES.items():
            manifest = _manifest(os.path.join(tmp, f"{path.stem}.jsonl"), [_line(path, args.frames)])
            best: dict = {}
            load = []
            for _ in range(args.rounds):  # setups in turn, so that other tenants slow them alike
                load.append(os.getloadavg()[0])
                for name, run in setups(manifest, tmp):
                    fps, startup = run()
                    if name not in best or fps > best[name][0]:
                        best[name] = (fps, startup)
            load.append(os.getloadavg()[0])
            rows.append((label, best, max(load)))
            print(label, best, file=sys.stderr)
        samples, long_frames, long_fps = long_run(tmp, args.long_scenes, args.long_views)
        long_load = os.getloadavg()[0]
    write_results(args, rows, samples, long_frames, long_fps, long_load)
    return 0


def write_results(args, rows, samples, long_frames, long_fps, long_load) -> None:
    lines = ["# Batch rendering: frames per second and memory", "",
             f"`python bench/batch.py --frames {args.frames} --long-scenes {args.long_scenes} "
             f"--long-views {args.long_views} --rounds {args.rounds}` on {os.cpu_count()} cores ({platform.processor() or platform.machine()}), "
             f"{SIZE}x{SIZE} colour + depth + instance views, {args.frames} per scene and setup (an orbit, "
             "16 views per task), every frame written to its files (PNG, .depth.npy, 16-bit .instance.png). "
             "A batch's frames/s counts from its first task submitted to its last result in; its start-up "
             "(the cluster up and every worker warmed, kernels loaded from the disk cache) is given apart. "
             "Scaling efficiency = frames/s / (2 x the in-process 1-thread frames/s), on this 2-core "
             "machine: 1.00 would use both cores perfectly. Every setup ran "
             f"{args.rounds} times, in turns; the best run is shown. The machine is shared with other "
             "tenants (their test suites and benchmarks): the last column is the highest 1-minute load "
             "average seen while the scene's setups ran (2.0 = both cores busy), and with other work "
             "running the figures are lower and swing by tens of per cent.", "",
             "| scene | setup | frames/s | start-up s | scaling efficiency | load average |",
             "|---|---|---|---|---|---|"]
    for label, best, load in rows:
        one = best[SETUPS[0]][0]
        for name in SETUPS:
            fps, startup = best[name]
            eff = "(baseline)" if name == SETUPS[0] else f"{fps / (2 * one):.2f}"
            up = "-" if startup is None else f"{startup:.1f}"
            lines.append(f"| {label} | {name} | {fps:.1f} | {up} | {eff} | {load:.1f} |")
    lines += ["", "## Memory over a long run", "",
              f"{long_frames} frames ({args.long_scenes} copies of each scene, each copy its own files, "
              f"{args.long_views} views each) on a LocalCluster of 2 workers x 1 thread, "
              f"{long_fps:.1f} frames/s (1-minute load average {long_load:.1f} at its end); each worker's "
              "resident memory (RSS, MiB) after its tasks:", "",
              "| worker | frames | RSS after its first task | after half its frames | at the end | largest | end - first |",
              "|---|---|---|---|---|---|---|"]
    for k, (pid, series) in enumerate(sorted(samples.items())):
        first, last = series[0][1], series[-1][1]
        half = next(r for f, r in series if f >= series[-1][0] / 2)
        largest = max(r for _, r in series)
        lines.append(f"| {k + 1} | {series[-1][0]} | {first:.0f} | {half:.0f} | {last:.0f} | "
                     f"{largest:.0f} | {last - first:+.0f} |")
    lines += ["", "The picture in the README's Datasets section (`batch_view.png`: colour, depth, "
              "normals, instance mask of view 0000 of the README's example manifest) is written by "
              "the same script.", ""]
    (RESULTS / "batch.md").write_text("\n".join(lines))


if __name__ == "__main__":
    sys.exit(main())
