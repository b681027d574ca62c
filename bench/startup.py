"""Start-up figures, as whole processes: writes bench/results/startup.md.

- cold: the README's main command on Spot with an empty kernel cache (NUMBA_CACHE_DIR pointing
  at a new folder), as a new user, a new CI run or a new cluster worker meets it;
- warm: the same command, 700x700, once the cache holds its kernels;
- each further feature's first use: the main command with that feature, starting from a cache
  that holds the main command's kernels, against the same command with a cache that holds
  its kernels too;
- `renderer warmup --all` from an empty cache, and the cache's size on disk after it;
- `import renderer` alone;
- the install: a fresh virtual environment's site-packages after `pip install .`.

Usage: python bench/startup.py [--runs N] [--cold-runs N] [--no-install-size]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
SPOT = "scenes/spot/spot.obj"
MAIN = ["renderer", "render", SPOT, "--view", "145,20", "-o"]
# The features whose first use the issue bounds, as CLI options on Spot.
FEATURES = (
    ("environment map", ["--env", "scenes/sky/sky_latlong.hdr"]),
    ("environment reflections", ["--env", "scenes/sky/sky_latlong.hdr", "--reflectivity", "0.3"]),
    ("bump map", ["--bump-map", "scenes/spot/spot_rivets.png"]),
    ("normal map", ["--normal-map", "scenes/spot/spot_texture.png"]),
    ("displacement", ["--displacement-map", "scenes/spot/spot_rivets.png"]),
    ("msaa 4", ["--msaa", "4"]),
    ("ssaa 2", ["--ssaa", "2"]),
    ("anisotropic filtering", ["--filter", "anisotropic"]),
    ("EWA filtering", ["--filter", "ewa"]),
    ("flat shading", ["--shading", "flat"]),
    ("Gouraud shading", ["--shading", "gouraud"]),
    ("painter's algorithm", ["--visibility", "painter"]),
    ("quality reference (2x2)", ["--quality", "reference", "--ssaa", "2"]),
)


NUMBA_FLOOR = """import numba, numpy as np

@numba.njit(cache=True)
def total(x):
    return x.sum()

total(np.zeros(3))
"""


def _env(cache: Path) -> dict:
    env = dict(os.environ)
    env["NUMBA_CACHE_DIR"] = str(cache)
    env["RENDERER_QUIET"] = "1"
    return env


def timed(cmd: list, env: dict, cwd: Path = ROOT) -> dict:
    """Run cmd as a whole process: wall seconds, CPU seconds, peak RSS (MB) and the stderr."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    stderr = proc.stderr.read()
    proc.stderr.close()
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {stderr.strip()[-500:]}")
    return {"wall": wall, "cpu": usage.ru_utime + usage.ru_stime,
            "rss_mb": usage.ru_maxrss * 1024 / 1e6, "stderr": stderr}


def stat_ms(stderr: str, key: str) -> float:
    """A `--stats` figure in seconds from the CLI's stderr."""
    for line in stderr.splitlines():
        parts = line.split()
        if line.startswith("renderer: stats: ") and parts[2:3] == [key.split()[0]]:
            if key == " ".join(parts[2:2 + len(key.split())]):
                return float(parts[2 + len(key.split())]) / 1e3
    return float("nan")


def med(values):
    return statistics.median(values)


def cache_size_mb(folder: Path) -> float:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file()) / 1e6


def install_size_mb(work: Path) -> float:
    """site-packages of a fresh venv after a non-editable `pip install .` (no test extras)."""
    venv = work / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    pip = venv / "bin" / "pip"
    subprocess.run([str(pip), "install", "--quiet", str(ROOT)], check=True)
    site = next((venv / "lib").glob("python*/site-packages"))
    return cache_size_mb(site)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7, help="warm runs per command (default 7)")
    parser.add_argument("--cold-runs", type=int, default=3, help="cold runs (default 3)")
    parser.add_argument("--no-install-size", action="store_true")
    args = parser.parse_args(argv)
    # A user's warm run imports the package from bytecode: pip writes it at install, and a first
    # import writes it beside an editable checkout, unless PYTHONDONTWRITEBYTECODE is set (as
    # some sandboxes and CI images do), which would add compiling every module's source to
    # every timed run here. compileall writes it whatever that variable says.
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(ROOT / "renderer")], check=True)
    work = Path(tempfile.mkdtemp(prefix="renderer-startup-"))
    out_png = str(work / "out.png")
    rows = {}
    try:
        # Cold: a new, empty cache each time.
        cold = []
        for k in range(args.cold_runs):
            cache = work / f"cold{k}"
            run = timed(MAIN + [out_png, "--stats"], _env(cache))
            run["compile"] = stat_ms(run["stderr"], "compile")
            cold.append(run)
        base_cache = work / "cold0"  # holds the main command's kernels now
        warm = [timed(MAIN + [out_png, "--stats"], _env(base_cache)) for _ in range(args.runs)]
        rows["cold"] = cold
        rows["warm"] = warm
        imports = [timed([sys.executable, "-c", "import renderer"], _env(base_cache))
                   for _ in range(args.runs)]
        bare = [timed([sys.executable, "-c", "pass"], _env(base_cache)) for _ in range(args.runs)]
        # Numba's own floor: a process that imports it and calls one cached one-line kernel.
        floor_script = work / "numba_floor.py"
        floor_script.write_text(NUMBA_FLOOR)
        floor_cache = work / "floor-cache"
        timed([sys.executable, str(floor_script)], _env(floor_cache))  # fills its cache
        floor = [timed([sys.executable, str(floor_script)], _env(floor_cache))
                 for _ in range(args.runs)]
        # Each feature's first use: a copy of the main command's cache, then warm runs.
        features = []
        for name, options in FEATURES:
            cache = work / ("feature-" + name.replace(" ", "-").replace("'", ""))
            shutil.copytree(base_cache, cache)
            first = timed(MAIN + [out_png, "--stats"] + options, _env(cache))
            again = [timed(MAIN + [out_png, "--stats"] + options, _env(cache))
                     for _ in range(max(3, args.runs // 2))]
            features.append((name, options, first, again))
        # warmup --all from an empty cache.
        warm_all_cache = work / "warmup-all"
        warmup_all = timed(["renderer", "warmup", "--all"], _env(warm_all_cache))
        warmup_all_size = cache_size_mb(warm_all_cache)
        after_warmup = timed(MAIN + [out_png, "--stats"], _env(warm_all_cache))
        install = None if args.no_install_size else install_size_mb(work)
    finally:
        shutil.rmtree(work, ignore_errors=True)

    lines = [
        "# Start-up",
        "",
        f"Written by `python bench/startup.py` on {time.strftime('%Y-%m-%d')}: "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}. Whole processes, wall time; `compile` and `cache load` "
        "are the CLI's own `--stats` figures for the kernels. Command: "
        f"`{' '.join(MAIN)} OUT.png` (700x700). The package's bytecode is compiled first "
        "(`python -m compileall renderer`), as an install or a first import leaves it"
        + (" (this environment sets PYTHONDONTWRITEBYTECODE, which stops the latter)"
           if os.environ.get("PYTHONDONTWRITEBYTECODE") else "") + ".",
        "",
        "| run | wall s: median [min, max] | CPU s | compile s | cache load s | peak RSS MB |",
        "|---|---|---|---|---|---|",
    ]

    def row(label, runs):
        walls = [r["wall"] for r in runs]
        comp = [stat_ms(r["stderr"], "compile") for r in runs]
        load = [stat_ms(r["stderr"], "cache load") for r in runs]
        return (f"| {label} | {med(walls):.2f} [{min(walls):.2f}, {max(walls):.2f}] | "
                f"{med([r['cpu'] for r in runs]):.2f} | {med(comp):.2f} | {med(load):.3f} | "
                f"{max(r['rss_mb'] for r in runs):.0f} |")

    lines.append(row(f"cold: empty cache ({len(cold)} runs)", cold))
    lines.append(row(f"warm ({len(warm)} runs)", warm))
    lines.append(row("warm, after `renderer warmup --all`", [after_warmup]))
    lines += [
        "",
        f"- Numba's own floor, a process importing Numba and calling one cached one-line kernel: "
        f"{med([r['wall'] for r in floor]):.2f} s (median of {len(floor)}): no warm run of a "
        "Numba program is faster here.",
        f"- `import renderer` alone: {med([r['wall'] for r in imports]) - med([r['wall'] for r in bare]):.2f} s "
        f"(median of {len(imports)} processes, less an empty interpreter's "
        f"{med([r['wall'] for r in bare]):.2f} s).",
        f"- `renderer warmup --all` from an empty cache: {warmup_all['wall']:.1f} s; the cache then "
        f"holds {warmup_all_size:.0f} MB.",
    ]
    if install is not None:
        lines.append(f"- Install: {install:.0f} MB of site-packages in a fresh virtual environment "
                     "after `pip install .` (no test extras).")
    lines += [
        "",
        "## The first use of each further feature",
        "",
        "Spot with the main command's options plus the feature's, starting from a cache that "
        "holds the main command's kernels: the first run compiles the feature's variant; the "
        "later runs find it cached. `added` is the first run's wall time less the cached runs' "
        "median.",
        "",
        "| feature | options | first run s | cached runs s (median) | added s | compile s |",
        "|---|---|---|---|---|---|",
    ]
    for name, options, first, again in features:
        cached = med([r["wall"] for r in again])
        lines.append(f"| {name} | `{' '.join(options)}` | {first['wall']:.2f} | {cached:.2f} | "
                     f"{first['wall'] - cached:.2f} | {stat_ms(first['stderr'], 'compile'):.2f} |")
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "startup.md").write_text("\n".join(lines) + "\n")
    summary = {
        "cold_wall_median_s": med([r["wall"] for r in cold]),
        "warm_wall_median_s": med([r["wall"] for r in warm]),
        "import_s": med([r["wall"] for r in imports]) - med([r["wall"] for r in bare]),
        "numba_floor_s": med([r["wall"] for r in floor]),
        "warmup_all_s": warmup_all["wall"], "cache_mb": warmup_all_size, "install_mb": install,
        "features_added_s": {name: first["wall"] - med([r["wall"] for r in again])
                             for name, _, first, again in features},
    }
    (RESULTS / "startup.json").write_text(json.dumps(summary, indent=2) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
