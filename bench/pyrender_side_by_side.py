"""The README's "Coming from pyrender" figures: the same pyrender script,
examples/pyrender_offscreen.py, run by pyrender 0.1.45 and by this renderer on this machine.
Writes bench/results/pyrender_side_by_side.md, .json beside it and .png (the two images).

- the machine: CPU model, cores, OS, and which GL libraries the loader finds
  (ctypes.util.find_library for EGL, OSMesa and GL; glvnd's EGL vendor files);
- this renderer, as whole processes: `python -m renderer.pyrender examples/pyrender_offscreen.py`
  with a warm kernel cache, and its first run with an empty NUMBA_CACHE_DIR (compiling);
- pyrender 0.1.45, in a virtual environment of its own (`--pyrender-python`, or the
  PYRENDER_PYTHON environment variable; without it pyrender is not measured), as a server
  without a usable EGL or OSMesa runs it: PYOPENGL_PLATFORM unset with no display (pyglet),
  PYOPENGL_PLATFORM=osmesa (no libOSMesa here), PYOPENGL_PLATFORM=egl with glvnd finding no
  vendor (__EGL_VENDOR_LIBRARY_DIRS=/nonexistent: libglvnd without Mesa's EGL driver), each
  error's last line recorded; and with Mesa's EGL llvmpipe (PYOPENGL_PLATFORM=egl
  EGL_PLATFORM=surfaceless), timed as whole processes too, in turns with this renderer's warm
  runs so that both meet the same phases of a shared machine;
- the two images: the pixels Spot covers in each (depth > 0), their overlap, and the
  differences of depth and colour where both cover.

pyrender's environment, as bench/pyrender_reference.py's docstring sets it up:

    python -m venv /tmp/pyrender-venv
    /tmp/pyrender-venv/bin/pip install "numpy<2" pyrender==0.1.45 trimesh imageio
    /tmp/pyrender-venv/bin/pip install -U PyOpenGL
    apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri      # Mesa's EGL llvmpipe

Usage: python bench/pyrender_side_by_side.py [--pyrender-python PATH] [--runs N] [--cold-runs N]
"""
from __future__ import annotations

import argparse
import ctypes.util
import datetime
import glob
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

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
OUT_MD = RESULTS / "pyrender_side_by_side.md"
OUT_JSON = RESULTS / "pyrender_side_by_side.json"
OUT_PNG = RESULTS / "pyrender_side_by_side.png"
EXAMPLE = ROOT / "examples" / "pyrender_offscreen.py"
EXAMPLE_REL = "examples/pyrender_offscreen.py"
OURS_CMD = "python -m renderer.pyrender examples/pyrender_offscreen.py"
# Variables that would steer GL or the display; every run starts without them.
GL_VARS = ("PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY", "EGL_PLATFORM", "EGL_DEVICE_ID",
           "__EGL_VENDOR_LIBRARY_DIRS", "__EGL_VENDOR_LIBRARY_FILENAMES", "MESA_LOADER_DRIVER_OVERRIDE",
           "LIBGL_ALWAYS_SOFTWARE", "GALLIUM_DRIVER")
# pyrender on a server without a usable EGL or OSMesa: (name, what it stands for, variables).
FAILING = (
    ("PYOPENGL_PLATFORM unset", "no display: pyrender's default, pyglet", {}),
    ("PYOPENGL_PLATFORM=osmesa", "OSMesa", {"PYOPENGL_PLATFORM": "osmesa"}),
    ("PYOPENGL_PLATFORM=egl, no EGL vendor", "libglvnd without Mesa's EGL driver "
     "(`__EGL_VENDOR_LIBRARY_DIRS=/nonexistent`)",
     {"PYOPENGL_PLATFORM": "egl", "__EGL_VENDOR_LIBRARY_DIRS": "/nonexistent"}),
)
LLVMPIPE = {"PYOPENGL_PLATFORM": "egl", "EGL_PLATFORM": "surfaceless"}
# Run in pyrender's environment: its versions and the GL renderer its EGL context gets.
PROBE = r"""
import json, os
from importlib.metadata import version
info = {name: version(name) for name in ("pyrender", "PyOpenGL", "numpy", "trimesh")}
try:
    import pyrender
    r = pyrender.OffscreenRenderer(8, 8)
    r._platform.make_current()
    from OpenGL.GL import GL_RENDERER, GL_VERSION, glGetString
    info["gl_renderer"] = glGetString(GL_RENDERER).decode()
    info["gl_version"] = glGetString(GL_VERSION).decode()
    r.delete()
except Exception as exc:
    info["gl_error"] = f"{type(exc).__name__}: {exc}"
print(json.dumps(info))
"""
# Run by this renderer's python: the example through the runner, then the GL libraries mapped.
MAPPED = r"""
import re, sys
from renderer.pyrender.__main__ import main
status = main(sys.argv[1:])
with open("/proc/self/maps", encoding="utf-8") as fh:
    maps = fh.read()
libs = sorted({m.group(0) for m in re.finditer(r"lib(EGL|GLX|GL|OpenGL|OSMesa|GLdispatch)\b[^/\s]*", maps)})
print("GL libraries mapped:", ", ".join(libs) or "none")
sys.exit(status)
"""


def base_env() -> dict:
    env = {k: v for k, v in os.environ.items() if k not in GL_VARS}
    env["RENDERER_QUIET"] = "1"
    return env


def ours_env(cache: Path, extra: dict | None = None) -> dict:
    env = base_env()
    env.update(extra or {})
    env["NUMBA_CACHE_DIR"] = str(cache)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def pyrender_env(extra: dict) -> dict:
    env = base_env()
    for name in ("PYTHONPATH", "NUMBA_CACHE_DIR", "RENDERER_QUIET"):  # nothing of this project
        env.pop(name, None)
    env.update(extra)
    return env


def timed(cmd: list, env: dict, cwd: Path) -> dict:
    """cmd as a whole process: wall seconds, the child's own CPU seconds and peak RSS (MB, from
    os.wait4 on its pid), exit status and output (through files: nothing blocks on a pipe)."""
    start = time.perf_counter()
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=out, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - start
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        return {"wall": wall, "returncode": proc.returncode, "cpu": usage.ru_utime + usage.ru_stime,
                "rss_mb": usage.ru_maxrss * 1024 / 1e6,
                "stdout": out.read().decode(errors="replace"), "stderr": err.read().decode(errors="replace")}


def last_line(text: str) -> str:
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return lines[-1] if lines else "(no output)"


def check(result: dict, what: str) -> dict:
    if result["returncode"] != 0:
        raise SystemExit(f"{what} failed (status {result['returncode']}): {last_line(result['stderr'])}")
    return result


def summary(results: list) -> dict:
    walls = [r["wall"] for r in results]
    return {"runs": len(walls), "wall": walls, "min": min(walls), "median": statistics.median(walls),
            "max": max(walls), "cpu_median": statistics.median(r["cpu"] for r in results),
            "rss_mb_max": max(r["rss_mb"] for r in results)}


def machine() -> dict:
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    os_name = platform.platform()
    try:
        with open("/etc/os-release", encoding="utf-8") as fh:
            fields = dict(line.rstrip("\n").split("=", 1) for line in fh if "=" in line)
        os_name = f"{fields.get('PRETTY_NAME', '').strip(chr(34))}, Linux {platform.release()}"
    except OSError:
        pass
    memory = None
    try:
        memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    except (ValueError, OSError, AttributeError):
        pass
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    libraries = {name: ctypes.util.find_library(name) for name in ("EGL", "OSMesa", "GL")}
    vendors = sorted(os.path.basename(p) for d in ("/usr/share/glvnd/egl_vendor.d", "/etc/glvnd/egl_vendor.d")
                     for p in glob.glob(os.path.join(d, "*.json")))
    return {"cpu": model, "cores": os.cpu_count(), "usable_cores": usable, "memory_gib": memory,
            "os": os_name, "python": platform.python_version(), "gl_libraries": libraries,
            "egl_vendor_files": vendors}


def compare(ours_dir: Path, theirs_dir: Path) -> dict:
    """Coverage (depth > 0) of each image, their overlap, and depth and colour differences
    where both cover."""
    from PIL import Image

    a = np.asarray(Image.open(ours_dir / "spot.png").convert("RGB"), np.float64)
    b = np.asarray(Image.open(theirs_dir / "spot.png").convert("RGB"), np.float64)
    da, db = np.load(ours_dir / "spot.depth.npy"), np.load(theirs_dir / "spot.depth.npy")
    ma, mb = da > 0, db > 0
    both = ma & mb
    rel = np.abs(da[both] - db[both]) / db[both]
    # Background: away from both silhouettes (a pixel next to one may be partly covered, and
    # antialiased, with no depth in its single depth sample).
    near = ma | mb
    for axis in (0, 1):
        for shift in (1, -1):
            near = near | np.roll(ma | mb, shift, axis=axis)
    Image.fromarray(np.concatenate([a, b], axis=1).astype(np.uint8)).save(OUT_PNG, optimize=True)
    return {"size": list(a.shape[:2]), "ours_covered": float(ma.mean()), "pyrender_covered": float(mb.mean()),
            "iou": float(both.sum() / (ma | mb).sum()), "disagree_pixels": int((ma ^ mb).sum()),
            "depth_rel_median": float(np.median(rel)), "depth_rel_p99": float(np.percentile(rel, 99)),
            "color_mad": float(np.abs(a - b)[both].mean()),
            "background_equal_share": float((a[~near] == b[~near]).all(axis=1).mean())}


def measure(args) -> dict:
    py = args.pyrender_python
    data = {"date": datetime.date.today().isoformat(), "machine": machine(), "example": EXAMPLE_REL,
            "ours": {}, "pyrender": None}
    import numba

    data["ours"]["versions"] = {"numba": numba.__version__, "numpy": np.__version__,
                                "python": platform.python_version()}
    with tempfile.TemporaryDirectory(prefix="pyside-") as tmp:
        tmp = Path(tmp)
        ours_out, theirs_out = tmp / "ours", tmp / "pyrender"
        ours_out.mkdir()
        theirs_out.mkdir()
        ours = [sys.executable, "-m", "renderer.pyrender", str(EXAMPLE), "spot.png"]

        cold = []
        for i in range(args.cold_runs):
            cache = tmp / f"cache-{i}"
            cache.mkdir()
            cold.append(check(timed(ours, ours_env(cache), ours_out), "this renderer, cold"))
            print(f"this renderer, empty cache: {cold[-1]['wall']:.2f} s", flush=True)
            if i + 1 < args.cold_runs:
                shutil.rmtree(cache)
        warm_cache = tmp / f"cache-{args.cold_runs - 1}"
        data["ours"]["cold"] = summary(cold)
        if os.path.exists("/proc/self/maps"):
            mapped = check(timed([sys.executable, "-c", MAPPED, str(EXAMPLE), "spot.png"],
                                 ours_env(warm_cache), ours_out), "this renderer, GL libraries")
            data["ours"]["gl_libraries_mapped"] = last_line(mapped["stdout"]).split(": ", 1)[1]
        data["ours"]["stdout"] = last_line(cold[-1]["stdout"])

        if py:
            probe = timed([py, "-c", PROBE], pyrender_env(LLVMPIPE), tmp)
            data["pyrender"] = {"python": py, **(json.loads(probe["stdout"]) if probe["returncode"] == 0
                                                else {"probe_error": last_line(probe["stderr"])})}
            failures = []
            osmesa = data["machine"]["gl_libraries"]["OSMesa"]
            for name, meaning, extra in FAILING:
                if extra.get("PYOPENGL_PLATFORM") == "osmesa":
                    meaning += (f" ({osmesa} is installed: not the missing-library case)" if osmesa
                                else ", with no libOSMesa installed")
                r = timed([py, str(EXAMPLE), "spot.png"], pyrender_env(extra), theirs_out)
                o = timed(ours, ours_env(warm_cache, extra), ours_out)  # the same setting, here
                failures.append({"name": name, "meaning": meaning, "env": extra,
                                 "returncode": r["returncode"],
                                 "ours_returncode": o["returncode"], "ours_wall": o["wall"],
                                 "wall": r["wall"], "last_line": last_line(r["stderr"] if r["returncode"]
                                                                           else r["stdout"])})
                print(f"pyrender, {name}: status {r['returncode']}: {failures[-1]['last_line']}", flush=True)
            data["pyrender"]["failures"] = failures

        # Warm: one untimed run of each first (file caches, pyc files), then turns.
        check(timed(ours, ours_env(warm_cache), ours_out), "this renderer, warm-up")
        theirs_cmd = [py, str(EXAMPLE), "spot.png"] if py else None
        if theirs_cmd:
            check(timed(theirs_cmd, pyrender_env(LLVMPIPE), theirs_out), "pyrender on EGL llvmpipe")
        warm, theirs = [], []
        for i in range(args.runs):
            warm.append(check(timed(ours, ours_env(warm_cache), ours_out), "this renderer, warm"))
            if theirs_cmd:
                theirs.append(check(timed(theirs_cmd, pyrender_env(LLVMPIPE), theirs_out), "pyrender, EGL"))
            print(f"turn {i + 1}: this renderer {warm[-1]['wall']:.2f} s"
                  + (f", pyrender {theirs[-1]['wall']:.2f} s" if theirs else ""), flush=True)
        data["ours"]["warm"] = summary(warm)
        if theirs_cmd:
            data["pyrender"]["llvmpipe"] = {"env": LLVMPIPE, **summary(theirs),
                                            "stdout": last_line(theirs[-1]["stdout"])}
            data["images"] = compare(ours_out, theirs_out)
    return data


def fmt(s: dict) -> str:
    return (f"{s['min']:.2f} s | {s['median']:.2f} s | {s['max']:.2f} s | {s['cpu_median']:.2f} s | "
            f"{s['rss_mb_max']:.0f} MB")


def markdown(data: dict, command: str) -> str:
    m = data["machine"]
    libs = ", ".join(f"{name}: `{path}`" if path else f"{name}: not found"
                     for name, path in m["gl_libraries"].items())
    vendors = ", ".join(f"`{v}`" for v in m["egl_vendor_files"]) or "none"
    memory = f", {m['memory_gib']:.0f} GiB" if m["memory_gib"] else ""
    ours, pr = data["ours"], data["pyrender"]
    v = ours["versions"]
    lines = [
        "# pyrender side by side",
        "",
        f"Written by `{command}` on {data['date']}. The script is "
        f"[`{data['example']}`](../../{data['example']}), an unchanged pyrender 0.1.45 script "
        f"(Spot, textured OBJ, one directional light, 512x512, `OffscreenRenderer.render` to a PNG "
        f"and a depth array), run by this renderer as `{OURS_CMD}` and by pyrender as "
        f"`python {data['example']}`.",
        "",
        "## The machine",
        "",
        f"- CPU: {m['cpu']}, {m['cores']} cores ({m['usable_cores']} usable){memory}",
        f"- OS: {m['os']}; Python {m['python']}",
        f"- GL libraries (`ctypes.util.find_library`): {libs}; glvnd EGL vendor files: {vendors}",
        f"- this renderer: numba {v['numba']}, numpy {v['numpy']}; no OpenGL, EGL or OSMesa used",
    ]
    if pr:
        gl = pr.get("gl_renderer", pr.get("gl_error", pr.get("probe_error", "?")))
        lines.append(f"- pyrender: {pr.get('pyrender', '?')}, PyOpenGL {pr.get('PyOpenGL', '?')}, "
                     f"numpy {pr.get('numpy', '?')}, trimesh {pr.get('trimesh', '?')} (`{pr['python']}`); "
                     f"its EGL context's GL_RENDERER: {gl}")
    lines += ["", "## pyrender on a server without a usable EGL or OSMesa", ""]
    if pr:
        lines += ["`python examples/pyrender_offscreen.py` under pyrender 0.1.45, as a server without a "
                  "display, libOSMesa or an EGL driver runs it; the last line of each error:",
                  "",
                  "| setting | stands for | pyrender's exit status | pyrender: last line of stderr | "
                  "this renderer, same setting |",
                  "|---|---|---|---|---|"]
        for f in pr["failures"]:
            lines.append(f"| {f['name']} | {f['meaning']} | {f['returncode']} | `{f['last_line']}` | "
                         f"exit status {f['ours_returncode']}, {f['ours_wall']:.2f} s |")
        lines += ["", f"This renderer runs the same script under each setting (`{OURS_CMD}`, warm "
                      f"kernel cache); it uses none of them: GL libraries in its process's memory map "
                      f"after the script: {ours.get('gl_libraries_mapped', 'not checked')}."]
    else:
        lines.append("pyrender was not measured: no `--pyrender-python` (or PYRENDER_PYTHON) was given.")
    lines += ["", "## Whole-process time", "",
              "From start to exit, wall time, the script's default 512x512 "
              f"({ours['warm']['runs']} warm runs"
              + (" of each, in turns," if pr and "llvmpipe" in pr else "")
              + " after one untimed run); CPU is the "
              "process's user + system time; peak RSS is the largest of its runs.", "",
              "| run | min | median | max | CPU (median) | peak RSS |", "|---|---|---|---|---|---|",
              f"| this renderer, warm kernel cache | {fmt(ours['warm'])} |",
              f"| this renderer, first run: empty `NUMBA_CACHE_DIR` ({ours['cold']['runs']} runs), "
              f"compiling its kernels | {fmt(ours['cold'])} |"]
    if pr and "llvmpipe" in pr:
        lines.append(f"| pyrender 0.1.45, Mesa EGL llvmpipe (`PYOPENGL_PLATFORM=egl "
                     f"EGL_PLATFORM=surfaceless`) | {fmt(pr['llvmpipe'])} |")
    images = data.get("images")
    if images:
        lines += ["", "## The two images", "",
                  f"[`pyrender_side_by_side.png`](pyrender_side_by_side.png): this renderer's "
                  f"(left) and pyrender's (right), {images['size'][1]}x{images['size'][0]}.", "",
                  f"- Spot covers {100 * images['ours_covered']:.2f} % of the pixels in this renderer's "
                  f"image and {100 * images['pyrender_covered']:.2f} % in pyrender's (depth > 0); the "
                  f"two masks overlap at {100 * images['iou']:.2f} % (intersection over union; "
                  f"{images['disagree_pixels']} silhouette pixels differ).",
                  f"- Depth where both cover: median relative difference {images['depth_rel_median']:.1e}, "
                  f"99th percentile {images['depth_rel_p99']:.1e}.",
                  f"- Colour where both cover: mean absolute difference {images['color_mad']:.1f} of 255. "
                  f"The shading models differ (Blinn-Phong here, PBR in pyrender; "
                  f"[docs/pyrender.md](../../docs/pyrender.md#differences-that-remain)): pyrender turns "
                  f"the OBJ's material into a metallicFactor = 1 material and draws it dark away from "
                  f"highlights, the facade maps it to kd = ks = the base colour.",
                  f"- Background (`bg_color` black), away from the silhouettes: "
                  f"{100 * images['background_equal_share']:.2f} % of its pixels equal."]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pyrender-python", default=os.environ.get("PYRENDER_PYTHON"),
                        help="the python of a virtual environment with pyrender 0.1.45 "
                             "(default: $PYRENDER_PYTHON; without it pyrender is not measured)")
    parser.add_argument("--runs", type=int, default=7, help="warm runs of each (default 7)")
    parser.add_argument("--cold-runs", type=int, default=3,
                        help="runs with an empty kernel cache (default 3)")
    args = parser.parse_args()
    if args.runs < 1 or args.cold_runs < 1:
        parser.error("--runs and --cold-runs must be at least 1")
    if args.pyrender_python and not shutil.which(args.pyrender_python):
        parser.error(f"no such python: {args.pyrender_python}")
    command = "python bench/pyrender_side_by_side.py" + (
        " --pyrender-python PYRENDER_VENV/bin/python" if args.pyrender_python else "")
    if args.runs != 7 or args.cold_runs != 3:
        command += f" --runs {args.runs} --cold-runs {args.cold_runs}"
    data = measure(args)
    RESULTS.mkdir(parents=True, exist_ok=True)
    OUT_JSON.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    OUT_MD.write_text(markdown(data, command), encoding="utf-8")
    print(f"wrote {OUT_MD.relative_to(ROOT)} and {OUT_JSON.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
