"""`renderer batch --scheduler`: a real `dask scheduler` and a `dask worker` started as their own
processes (on free ports), and the command line joining them as a client. The worker sees the
scene and the output folder at the same paths, as workers on a shared file system do."""
from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time

import pytest

from batch_scenes import write_manifest, write_two_cubes

pytest.importorskip("distributed")
TIMEOUT = 300  # seconds: a cold kernel cache compiles first


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_port(port: int, proc, seconds: float = 60.0) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"dask scheduler exited with {proc.returncode}")
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise RuntimeError(f"no scheduler on port {port} after {seconds} s")


@pytest.fixture
def dask_cluster(tmp_path):
    """tcp://127.0.0.1:PORT of a `dask scheduler` with one `dask worker` (1 thread, one
    renderer thread) joined; both stopped afterwards, by their process ids."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    log = open(tmp_path / "dask.log", "w")
    procs = []
    try:
        # --idle-timeout / --death-timeout: neither outlives a test run that died
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", str(port),
             "--no-dashboard", "--idle-timeout", "600s"], env=env, stdout=log, stderr=log))
        _wait_for_port(port, procs[0])
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "dask", "worker", address, "--nthreads", "1", "--nworkers", "1",
             "--no-dashboard", "--death-timeout", "60s", "--local-directory", str(tmp_path / "w")],
            env=env, stdout=log, stderr=log))
        yield address
    finally:
        for proc in reversed(procs):
            proc.terminate()
        for proc in reversed(procs):
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        log.close()


def test_a_batch_runs_on_workers_started_by_dask_worker(dask_cluster, tmp_path):
    scene = write_two_cubes(tmp_path / "scenes")
    manifest = write_manifest(tmp_path / "m.jsonl", [
        {"scene": scene, "id": "cubes", "views": {"orbit": {"n": 3}}, "size": [16, 16],
         "aovs": ["depth", "normal", "instance"]}])
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "renderer", "batch", manifest, "--out", str(out),
                           "--scheduler", dask_cluster], capture_output=True, text=True,
                          timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr.splitlines()[-1].startswith("renderer: batch: 3 frames rendered in ")
    names = sorted(os.listdir(out / "cubes"))
    assert names == sorted(["_done", "cameras.json", "transforms.json"] +
                           [f"{k:04d}{s}" for k in range(3)
                            for s in (".png", ".depth.npy", ".normal.png", ".instance.png")])
    transforms = json.loads((out / "cubes" / "transforms.json").read_text())
    assert [f["file_path"] for f in transforms["frames"]] == ["0000.png", "0001.png", "0002.png"]
    # the workers' options are theirs: the local cluster's are refused with --scheduler
    proc = subprocess.run([sys.executable, "-m", "renderer", "batch", manifest, "--out", str(out),
                           "--scheduler", dask_cluster, "--workers", "2"], capture_output=True,
                          text=True, timeout=TIMEOUT)
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1
