"""The driver of `renderer batch`: plan the tasks, run them on Dask distributed, gather what
they return into the dataset's files (renderer/batch_output.py).

A task is one scene x a range of its views (`views_per_task`). Before anything starts, every
task whose done-marker matches and whose files are all present is skipped (all of them: a
rerun of a finished batch starts no cluster and writes nothing). The others are submitted with
`retries`, at most `in_flight` at a time (as_completed over a window), so that a manifest of a
million views never sits in the scheduler's memory. A worker that dies takes its task with it;
the scheduler runs it again on another worker (distributed.scheduler.allowed-failures times).
A task that fails for good is one record of DIR/_errors.jsonl, and the batch goes on.

The cluster: a LocalCluster of `workers` processes with one task thread each and
NUMBA_NUM_THREADS = `threads_per_worker` (the renderer's own threads per frame), or the
scheduler at `scheduler`, where workers started by `dask worker` join; they must see the
scene files and DIR at the same paths. Every worker runs renderer.batch_worker.WarmupPlugin
before its first task.
"""
from __future__ import annotations

import dataclasses
import logging
import os
import sys
import time
import uuid

from . import batch_output as bo
from .batch_manifest import chunks
from .batch_progress import Progress
from .batch_task import render_task

PROG = "renderer"
DEFAULT_VIEWS_PER_TASK = 16
DEFAULT_RETRIES = 2


@dataclasses.dataclass
class Summary:
    """What a batch did: frames rendered and skipped (done before), tasks that failed, and
    the records written to DIR/_errors.jsonl."""

    rendered: int = 0
    skipped: int = 0
    failed_frames: int = 0
    errors: list = dataclasses.field(default_factory=list)
    startup_seconds: float = 0.0  # the cluster up and every worker warmed
    render_seconds: float = 0.0  # the first task submitted to the last result in

    @property
    def ok(self) -> bool:
        return not self.errors


class _Scene:
    """The driver's view of one manifest line: its tasks, and which of them are done."""

    def __init__(self, job, folder, ranges):
        self.job, self.folder = job, folder
        self.ranges = ranges  # [(first, stop)]: every view in one of them, in order
        self.pending = set()  # the ranges whose task has not succeeded yet
        self.failed = False


def _plan(jobs, out: str, views_per_task: int, force: bool):
    """(scenes, specs to run, frames skipped).

    A scene's views are covered by the done-markers already in its folder whose hash is that of
    their own range (whatever --views-per-task made them): such a range is done when its files
    are all there, and otherwise redoes only the views with a file missing. The views no valid
    marker covers (all of them with `force`) are cut into tasks of `views_per_task`."""
    scenes, specs, skipped = [], [], 0
    for job in jobs:
        folder = bo.scene_folder(out, job.id)
        scene = _Scene(job, folder, [])
        scenes.append(scene)
        covered = set()
        for first, stop in ([] if force else bo.marker_ranges(folder)):
            if stop > job.n_views or covered & set(range(first, stop)):
                continue
            digest = bo.task_hash(job, first, stop)
            missing = bo.missing_views(folder, job, first, stop, digest)
            if len(missing) == stop - first:  # another spec's marker: not done
                continue
            covered |= set(range(first, stop))
            scene.ranges.append((first, stop))
            skipped += stop - first - len(missing)
            if missing:  # some files deleted: those views again, under the same marker
                scene.pending.add((first, stop))
                specs.append((scene, {"job": job, "first": first, "stop": stop, "folder": folder,
                                      "hash": digest, "redo": missing}))
        for first, stop in chunks(job.n_views, views_per_task, covered):
            scene.ranges.append((first, stop))
            scene.pending.add((first, stop))
            specs.append((scene, {"job": job, "first": first, "stop": stop, "folder": folder,
                                  "hash": bo.task_hash(job, first, stop)}))
        scene.ranges.sort()
    return scenes, specs, skipped


def _finish_scene(scene: _Scene) -> None:
    """transforms.json and cameras.json of a scene whose tasks are all done, from their markers
    (the same records whether a task ran now or in an earlier run)."""
    records = []
    for first, stop in scene.ranges:
        marker = bo.read_marker(bo.marker_path(scene.folder, first, stop)) or {}
        records += marker.get("cameras", [])
    if len(records) == scene.job.n_views:
        bo.write_scene_files(scene.folder, records, scene.job.aovs)


def _error_record(scene: _Scene, first: int, stop: int, message: str) -> dict:
    job = scene.job
    return {"line": job.line, "scene": job.scene, "id": job.id,
            "views": [job.names[first], job.names[stop - 1]], "error": message}


def run_batch(jobs, out, *, scheduler: str | None = None, workers: int | None = None,
              threads_per_worker: int = 1, force: bool = False,
              views_per_task: int = DEFAULT_VIEWS_PER_TASK, retries: int = DEFAULT_RETRIES,
              in_flight: int | None = None, task=render_task, progress: bool = True,
              stream=None, quiet_logs: bool = True, on_result=None) -> Summary:
    """Render `jobs` (renderer.batch_manifest.Job, from `read_manifest`) into folder `out`.

    scheduler: a Dask scheduler's address ("tcp://host:8786"), or None for a LocalCluster of
    `workers` processes (default: the machine's cores / threads_per_worker) with
    threads_per_worker renderer threads each. force: render every task, done or not.
    views_per_task: views per task. retries: Dask's, for a task that raised. in_flight: tasks
    submitted at a time (default: twice the workers' task threads, at least 4). task: the task
    function (renderer.batch_task.render_task; tests wrap it). progress: the frame counter on
    `stream` (default stderr), with the dashboard's address. quiet_logs: Dask's own log lines
    below ERROR are dropped (a restarted worker is expected here, not news). on_result(spec,
    result): called with each task's result dict as it comes in (benchmarks read it).
    Returns a `Summary`."""
    stream = sys.stderr if stream is None else stream
    out = os.path.abspath(os.fspath(out))
    os.makedirs(out, exist_ok=True)
    scenes, specs, skipped = _plan(jobs, out, views_per_task, force)
    summary = Summary(skipped=skipped)
    total = sum(job.n_views for job in jobs)
    if not specs:  # all done: no cluster, and nothing written unless a scene's files are missing
        for scene in scenes:
            _finish_scene(scene)
        bo.write_errors(out, [])
        if progress:
            print(f"{PROG}: batch: all {total} frames are done already (--force renders them again)",
                  file=stream)
        return summary

    started = time.perf_counter()
    with _cluster(scheduler, workers, threads_per_worker, quiet_logs) as client:
        if progress:
            print(f"{PROG}: batch: {len(specs)} tasks, {total - skipped} frames to render"
                  f"{f' ({skipped} done before)' if skipped else ''}; dashboard: "
                  f"{_dashboard(client)}", file=stream, flush=True)
        if progress and scheduler is not None and not _task_threads(client):
            print(f"{PROG}: batch: no workers at {scheduler} yet; the tasks wait for "
                  "`dask worker` processes to join", file=stream, flush=True)
        from .batch_worker import WarmupPlugin, warm_jobs

        client.register_plugin(WarmupPlugin(warm_jobs(spec["job"] for _, spec in specs)))
        window = in_flight or max(4, 2 * _task_threads(client))
        bar = Progress(total, skipped, stream, enabled=progress)
        rendering = time.perf_counter()
        summary.startup_seconds = rendering - started
        try:
            _run(client, specs, window, retries, task, bar, summary, out, on_result)
        finally:
            bar.close()
            summary.render_seconds = time.perf_counter() - rendering
    for scene in scenes:
        if not scene.pending and not scene.failed:
            _finish_scene(scene)
    bo.write_errors(out, summary.errors)
    return summary


def _run(client, specs, window, retries, task, bar, summary, out, on_result) -> None:
    from distributed import as_completed

    token = uuid.uuid4().hex[:8]
    todo = iter(specs)
    owner = {}
    reported = set()

    def submit():
        item = next(todo, None)
        if item is None:
            return None
        scene, spec = item
        key = f"render-{spec['job'].id}-{spec['first']:06d}-{token}"
        future = client.submit(task, spec, key=key, retries=retries, pure=False)
        owner[future.key] = (scene, spec)
        return future

    running = as_completed([f for f in (submit() for _ in range(window)) if f is not None])
    for future in running:
        scene, spec = owner.pop(future.key)
        first, stop = spec["first"], spec["stop"]
        try:
            result = future.result()
        except Exception as exc:  # raised after its retries, or its workers kept dying
            result = {"ok": False, "error": _task_failure(exc)}
        finally:
            future.release()
        if on_result is not None:
            on_result(spec, result)
        for message in result.get("warnings", []):
            if (scene.job.id, message) not in reported:
                reported.add((scene.job.id, message))
                print(f"{PROG}: warning: {scene.job.id}: {message}", file=bar.stream)
        if result.get("ok"):
            scene.pending.discard((first, stop))
            summary.rendered += result["frames"]
            bar.update(result["frames"])
        else:
            scene.failed = True
            frames = _frames(spec)
            summary.failed_frames += frames
            summary.errors.append(_error_record(scene, first, stop, result["error"]))
            bo.write_errors(out, summary.errors)  # now: a driver killed later keeps the record
            bar.update(frames, failed=True)
        following = submit()
        if following is not None:
            running.add(following)


def _frames(spec) -> int:
    """The frames a task renders: its views, or those of them it redoes."""
    return len(spec["redo"]) if "redo" in spec else spec["stop"] - spec["first"]


def _task_failure(exc: BaseException) -> str:
    from distributed import KilledWorker

    from .batch_task import one_line

    if isinstance(exc, KilledWorker):
        return "its workers died every time it ran (out of memory, or a crash in native code)"
    return f"internal error: {type(exc).__name__}: {one_line(exc)}"


def _task_threads(client) -> int:
    try:
        return sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values())
    except Exception:
        return 0


def _dashboard(client) -> str:
    try:
        import bokeh  # noqa: F401  (the dashboard's pages need it)
    except ImportError:
        return "none (install bokeh for Dask's dashboard)"
    try:
        return client.dashboard_link
    except Exception:
        return "none"


class _cluster:
    """A Dask client: of a new LocalCluster, or connected to `scheduler`; closed on exit."""

    def __init__(self, scheduler, workers, threads_per_worker, quiet_logs):
        self.scheduler, self.workers, self.threads = scheduler, workers, threads_per_worker
        self.quiet_logs = quiet_logs
        self.cluster = self.client = None

    def __enter__(self):
        from distributed import Client, LocalCluster

        level = logging.ERROR if self.quiet_logs else logging.WARNING
        logging.getLogger("distributed").setLevel(level)
        if self.scheduler is not None:
            self.client = Client(self.scheduler, timeout="30s")
            return self.client
        workers = self.workers or max(1, (os.cpu_count() or 1) // self.threads)
        # One task at a time per worker process; the frame's own threads (NUMBA_NUM_THREADS,
        # read when the worker imports Numba) do the parallel work.
        env = {"NUMBA_NUM_THREADS": str(self.threads)}
        self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                    dashboard_address=":0", env=env, silence_logs=level)
        self.client = Client(self.cluster)
        return self.client

    def __exit__(self, *exc):
        for thing in (self.client, self.cluster):
            if thing is not None:
                try:
                    thing.close()
                except Exception:
                    pass
        return False
