"""The test suite's size and time from a fresh clone: writes bench/results/suite.md.

Clones the repository's committed HEAD into a temporary folder and runs `python -m pytest -q`
there twice, as a new checkout meets it: first with an empty kernel cache (every kernel variant
the suite uses is compiled), then again with the cache that run left (the cost of the tests
themselves). The installed package must be the one under test (`pip install -e .` of this
checkout): the clone's own files are put first on the path.

Usage: python bench/suite_time.py
"""
from __future__ import annotations

import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"


def run_suite(clone: Path, cache: Path) -> tuple[float, str]:
    """(wall seconds, pytest's closing summary line) of one run of the suite in `clone`."""
    env = dict(os.environ)
    env["NUMBA_CACHE_DIR"] = str(cache)
    env["PYTHONPATH"] = str(clone)
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider"],
                          cwd=clone, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    lines = [line for line in proc.stdout.splitlines() if re.search(r"\d+ (passed|failed)", line)]
    summary = lines[-1].strip("= ") if lines else f"exit status {proc.returncode}"
    if proc.returncode != 0:
        print(proc.stdout[-3000:], file=sys.stderr)
    return wall, summary


def speed_probe() -> float:
    """Seconds of a fixed pure-Python loop, best of three: this shared machine's speed drifts
    between runs (by half at times), and the suite's times move with it."""
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        total = 0
        for i in range(3_000_000):
            total += i * i
        best = min(best, time.perf_counter() - start)
    return best


def main() -> int:
    probes = [speed_probe()]
    with tempfile.TemporaryDirectory(prefix="renderer-suite-") as tmp:
        clone = Path(tmp) / "clone"
        subprocess.run(["git", "clone", "--quiet", str(ROOT), str(clone)], check=True)
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=clone,
                                capture_output=True, text=True, check=True).stdout.strip()
        cache = Path(tmp) / "cache"
        cold = run_suite(clone, cache)
        probes.append(speed_probe())
        warm = run_suite(clone, cache)
        probes.append(speed_probe())
    lines = [
        "# The test suite",
        "",
        f"Written by `python bench/suite_time.py` on {time.strftime('%Y-%m-%d')}: a fresh clone "
        f"of commit {commit}, {os.cpu_count()} cores ({platform.machine()}), Python "
        f"{platform.python_version()}, `python -m pytest -q`, whole process, wall time.",
        "",
        "| kernel cache | wall time | result |",
        "|---|---|---|",
        f"| empty (a fresh clone: every variant the suite uses compiles) | {cold[0] / 60:.1f} min "
        f"({cold[0]:.0f} s) | {cold[1]} |",
        f"| warm (the same clone again) | {warm[0] / 60:.1f} min ({warm[0]:.0f} s) | {warm[1]} |",
        "",
        "The machine's speed, as the seconds of a fixed pure-Python loop (best of three) before "
        "the cold run, between the runs and after the warm one: "
        + ", ".join(f"{p:.3f} s" for p in probes) + ". The suite's times scale with it.",
    ]
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "suite.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0 if "failed" not in cold[1] and "error" not in cold[1] else 1


if __name__ == "__main__":
    sys.exit(main())
