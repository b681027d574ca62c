"""Time against error: every rendering mode that matters (shading frequency x texture filter x
antialiasing) on a fixed set of five scenes, each mode's ms per frame beside its error against
the scene's quality="reference" frame, with Mesa llvmpipe's points on the same axes where it can
draw the scene. Writes bench/results/accuracy.md (the table, the Pareto front of each scene and
a "which mode to pick" summary) and bench/results/accuracy.png (time against RMSE per scene).

    python bench/accuracy.py [--size WxH] [--frames N] [--scenes NAME [NAME ...]]
                             [--modes TEXT [TEXT ...]] [--no-llvmpipe] [--out-dir DIR]

--size defaults to 1920x1080, --frames to 10 (timed frames per mode, after one warm-up frame).
--scenes picks from spot, grazing, normal_plane, sphere330k, mirror_sphere (default: all);
--modes keeps the modes whose name (shading/filter/antialiasing, e.g. "phong/ewa/none",
"gouraud/-/msaa4") contains any of the given strings, for ours and llvmpipe alike.

- Scenes: bench/accuracy_scenes.ACCURACY_SCENES.
- Modes: MODES below, the one list of what is measured; PEER_MODES for llvmpipe. A texture
  filter only matters where the scene has textures (a diffuse or normal map: the filter applies
  to every texture of the frame), so untextured scenes draw each (shading, antialiasing) pair
  once, with "-" for the filter; environment lookups are trilinear whatever the filter.
- Time: ms per frame, median (and minimum) of N frames after a warm-up frame, threads=THREADS,
  aovs=() (colour only). The frames of all modes of a scene, llvmpipe's included, are taken in
  turns of BLOCK frames, so that the slow phases of this shared machine hit every mode alike.
- Truth: rd.render(..., shading="phong", quality="reference") at the same size: float64,
  8 x 8 jittered strata per pixel, EWA at 1/8-pixel footprints, box resolve. It is the Phong
  model evaluated per sample, so flat and Gouraud errors include their interpolation error.
  Cached in ~/.cache/renderer-bench, keyed by scene, size, REFERENCE_VERSION and a digest of
  the scene's data (about 64 frames' cost to make: 10-60 s per scene at 1080p).
- Errors, over all pixels (silhouettes included): RMSE of the linear colour over every pixel
  and channel; p99 = the 99th percentile of each pixel's largest channel error, linear; PSNR in
  dB of the sRGB-encoded images (both clipped to [0, 1], renderer.colorspace.linear_to_srgb),
  peak 1.
- llvmpipe (bench/llvmpipe.GLPeer, LP_NUM_THREADS=THREADS): Phong only, its four filters, and
  4x MSAA through a multisampled framebuffer resolved by a blit; it cannot draw normal maps or
  environments, so it has points on spot, grazing and sphere330k only.
"""
from __future__ import annotations

import argparse
import dataclasses
import hashlib
import importlib
import math
import os
import pathlib
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import renderer as rd  # noqa: E402
import llvmpipe  # noqa: E402
from accuracy_scenes import ACCURACY_SCENES  # noqa: E402
from renderer.colorspace import linear_to_srgb  # noqa: E402

# The driver module (renderer.render is the function): the reference's k and seed go into the
# cache key, so that a change of either never reads a stale truth.
render_module = importlib.import_module("renderer.render")

THREADS = 2
ANISOTROPY = 16
DEFAULT_FILTER = "trilinear"  # what texture_filter=None gives a texture without its own filter
BLOCK = 2                     # frames per mode per turn
REFERENCE_VERSION = "1"       # bump when the definition of the truth changes
CACHE = pathlib.Path.home() / ".cache" / "renderer-bench"
THRESHOLDS = (1e-2, 3e-3)     # RMSE targets of the "which mode to pick" summary


@dataclasses.dataclass(frozen=True)
class Mode:
    """One way to draw a frame: shading frequency, texture filter (None: the scene has no
    texture, so the filter does not matter), MSAA samples, SSAA factor and its resolve filter."""

    shading: str = "phong"
    texture_filter: str | None = DEFAULT_FILTER
    msaa: int = 1
    ssaa: int = 1
    ssaa_filter: str = "box"

    @property
    def aa(self) -> str:
        """The antialiasing part of the name: none, msaa4, ssaa2-box, ..."""
        if self.msaa > 1:
            return f"msaa{self.msaa}"
        if self.ssaa > 1:
            return f"ssaa{self.ssaa}-{self.ssaa_filter}"
        return "none"

    @property
    def name(self) -> str:
        """shading/filter/antialiasing, e.g. phong/trilinear/msaa4 or gouraud/-/none."""
        return f"{self.shading}/{self.texture_filter or '-'}/{self.aa}"

    @property
    def label(self) -> str:
        """A short name for the plot: P tri ss2b, G msaa4, ..."""
        short_filter = {"nearest": "near", "bilinear": "bil", "trilinear": "tri",
                        "anisotropic": f"an{ANISOTROPY}", "ewa": "ewa"}
        parts = [self.shading[0].upper()]
        if self.texture_filter is not None:
            parts.append(short_filter[self.texture_filter])
        if self.aa != "none":
            parts.append(self.aa.replace("ssaa", "ss").replace("-box", "b").replace("-tent", "t"))
        return " ".join(parts)

    def on(self, textured: bool) -> "Mode":
        """This mode as drawn on a scene with (True) or without textures: without, the filter
        is dropped, so modes that differ only by filter become one."""
        return self if textured else dataclasses.replace(self, texture_filter=None)

    def kwargs(self) -> dict:
        """rd.render's keyword arguments for this mode (colour only, THREADS threads)."""
        return dict(shading=self.shading, texture_filter=self.texture_filter,
                    anisotropy=ANISOTROPY, msaa=self.msaa, ssaa=self.ssaa,
                    ssaa_filter=self.ssaa_filter, threads=THREADS, aovs=())


# THE list of what is measured. Not the full cross product (3 x 5 x 5 = 75 modes, most of them
# uninformative), but each axis swept with the others held at the usual choice, and a few
# mixes that a user would plausibly pick.
MODES = (
    # every shading frequency, the default filter, no antialiasing
    Mode("flat"), Mode("gouraud"), Mode("phong"),
    # every texture filter, Phong, no antialiasing (textured scenes only)
    Mode("phong", "nearest"), Mode("phong", "bilinear"), Mode("phong", "anisotropic"),
    Mode("phong", "ewa"),
    # every antialiasing, Phong, trilinear
    Mode(msaa=4), Mode(ssaa=2), Mode(ssaa=2, ssaa_filter="tent"), Mode(ssaa=4),
    # mixes: the GPU-style choice, supersampling with a cheaper and a better filter, cheap
    # shading with cheap antialiasing
    Mode("phong", "anisotropic", msaa=4), Mode("phong", "anisotropic", ssaa=2),
    Mode("phong", "bilinear", ssaa=2), Mode("gouraud", msaa=4),
)
# llvmpipe's: GLPeer ports Phong only; its filters are nearest, bilinear, trilinear, anisotropic.
PEER_MODES = (
    Mode("phong", "nearest"), Mode("phong", "bilinear"), Mode("phong"),
    Mode("phong", "anisotropic"), Mode(msaa=4), Mode("phong", "anisotropic", msaa=4),
)


def parse_size(text: str) -> tuple[int, int]:
    """'WxH' -> (W, H)."""
    width, height = (int(v) for v in text.lower().split("x"))
    return width, height


def is_textured(scene) -> bool:
    """True when some mesh with UVs has a diffuse, normal or bump map: texture_filter then
    changes the frame."""
    return any(mesh.uvs is not None and any(getattr(mesh.material, field) is not None for field in
                                            ("diffuse_texture", "normal_texture", "bump_texture"))
               for mesh, _ in scene.meshes)


def peer_can_draw(scene) -> bool:
    """Whether GLPeer draws `scene` as we do: it has no normal, bump or displacement maps and no
    environment (it would silently leave them out), and at most llvmpipe.MAX_LIGHTS lights."""
    if scene.environment is not None or len(scene.lights) > llvmpipe.MAX_LIGHTS:
        return False
    return not any(getattr(mesh.material, field) is not None for mesh, _ in scene.meshes
                   for field in ("normal_texture", "bump_texture", "displacement_texture"))


def select(modes, textured: bool, patterns=None) -> list:
    """The distinct modes as drawn on a scene with or without textures (Mode.on), in order,
    keeping those whose name contains one of `patterns` (all when None)."""
    chosen = []
    for mode in modes:
        mode = mode.on(textured)
        if mode not in chosen and (not patterns or any(p in mode.name for p in patterns)):
            chosen.append(mode)
    return chosen


# -- the truth -------------------------------------------------------------------------------

def scene_digest(scene, camera) -> str:
    """A short hash of everything the reference depends on: geometry, materials and all their
    maps, lights, environment, camera and the reference's sample count and seed."""
    h = hashlib.sha1()

    def add(*values):
        for value in values:
            if value is None:
                h.update(b"none")
            elif isinstance(value, str):
                h.update(value.encode())
            else:
                h.update(np.ascontiguousarray(np.asarray(value, np.float64)).tobytes())

    for mesh, pose in scene.meshes:
        add(mesh.vertices, mesh.faces, pose, mesh.normals, mesh.uvs, mesh.tangents)
        mat = mesh.material
        add(mat.ambient, mat.diffuse, mat.specular, mat.shininess, mat.normal_scale,
            mat.bump_scale, mat.displacement_scale, mat.reflectivity)
        for field in ("diffuse_texture", "normal_texture", "bump_texture", "displacement_texture"):
            tex = getattr(mat, field)
            add(field, None if tex is None else tex.texels, None if tex is None else repr(tex.wrap))
    for light in scene.lights:
        add(type(light).__name__, getattr(light, "position", getattr(light, "direction", None)),
            light.intensity)
    env = scene.environment
    if env is not None:
        add(env.format, env.rotation, env.intensity, *(env.faces or (env.image,)))
    add(scene.ambient, scene.background, camera.pose, camera.yfov, camera.znear,
        -1.0 if camera.zfar is None else camera.zfar,
        render_module.REFERENCE_SAMPLES, render_module.REFERENCE_SEED)
    return h.hexdigest()[:12]


def reference(scene_name, scene, camera, width, height) -> tuple[np.ndarray, float]:
    """(colour (H, W, 3) float64, seconds it took to render) of rd.render(..., shading="phong",
    quality="reference"), from ~/.cache/renderer-bench when it holds it."""
    CACHE.mkdir(parents=True, exist_ok=True)
    path = CACHE / (f"accuracy-{scene_name}-{width}x{height}-v{REFERENCE_VERSION}-"
                    f"{scene_digest(scene, camera)}.npz")
    if path.exists():
        data = np.load(path)
        return data["color"], float(data["seconds"])
    start = time.perf_counter()
    color = rd.render(scene, camera, width, height, shading="phong", quality="reference",
                      threads=THREADS, aovs=()).color.astype(np.float64)
    seconds = time.perf_counter() - start
    # Written under a temporary name and renamed, so that an interrupted run leaves no
    # truncated file for the next one to trust.
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, color=color, seconds=seconds)
    os.replace(tmp, path)
    print(f"  reference rendered in {seconds:.1f} s, cached in {path}", flush=True)
    return color, seconds


def errors(image, truth) -> dict:
    """{"rmse", "p99", "psnr"} of `image` against `truth` (both linear (H, W, 3)) over all
    pixels: RMSE over pixels and channels, the 99th percentile of each pixel's largest channel
    error, and the PSNR (dB, peak 1) of the sRGB-encoded images clipped to [0, 1]."""
    image = np.asarray(image, np.float64)
    diff = np.abs(image - truth)
    mse_srgb = float(np.mean((linear_to_srgb(image) - linear_to_srgb(truth)) ** 2))
    return {"rmse": float(np.sqrt(np.mean(diff * diff))),
            "p99": float(np.percentile(diff.max(axis=2), 99)),
            "psnr": 10.0 * math.log10(1.0 / mse_srgb) if mse_srgb > 0 else math.inf}


# -- llvmpipe --------------------------------------------------------------------------------

class _ResolvingFramebuffer:
    """Stands in for GLPeer.fbo when drawing with MSAA: GLPeer._frame uses, clears and reads its
    `fbo`; here use and clear go to a multisampled framebuffer and read first resolves it into
    the peer's single-sample one (glBlitFramebuffer), since multisampled pixels cannot be read
    back. So GLPeer's draw loop is reused as it is, and the resolve is part of the timed frame,
    as a GL application's would be."""

    def __init__(self, ctx, width, height, samples, resolved):
        self.ctx, self.resolved = ctx, resolved
        self.multi = ctx.framebuffer(
            color_attachments=[ctx.renderbuffer((width, height), 4, samples=samples, dtype="f4")],
            depth_attachment=ctx.depth_renderbuffer((width, height), samples=samples))

    def use(self):
        self.multi.use()

    def clear(self, *args, **kwargs):
        self.multi.clear(*args, **kwargs)

    def read(self, **kwargs):
        self.ctx.copy_framebuffer(self.resolved, self.multi)
        return self.resolved.read(**kwargs)

    def release(self):
        self.multi.release()


class Peer(llvmpipe.GLPeer):
    """A GLPeer that draws a Mode: its filter (anisotropy ANISOTROPY) and, for msaa > 1, that
    many samples per pixel (when llvmpipe offers them: `max_samples`)."""

    def __init__(self, width, height, threads=THREADS):
        super().__init__(width, height, threads=threads)
        self.max_samples = int(self.ctx.max_samples)
        self._single = self.fbo
        self._multi: dict = {}

    def supports(self, mode: Mode) -> bool:
        """Whether this peer can draw `mode` (Phong, GLPeer's filters, at most max_samples)."""
        filter_ok = mode.texture_filter in (None,) + llvmpipe.FILTERS
        return (mode.shading == "phong" and mode.ssaa == 1 and filter_ok
                and mode.msaa <= self.max_samples
                and (mode.texture_filter != "anisotropic" or self.anisotropy_supported))

    def configure(self, scene, camera, mode: Mode) -> None:
        """Upload `scene` for `mode` (GLPeer.set_scene) and pick the framebuffer."""
        self.set_scene(scene, camera, texture_filter=mode.texture_filter or DEFAULT_FILTER,
                       anisotropy=ANISOTROPY, shading="phong")
        if mode.msaa == 1:
            self.fbo = self._single
        else:
            if mode.msaa not in self._multi:
                self._multi[mode.msaa] = _ResolvingFramebuffer(self.ctx, self.width, self.height,
                                                               mode.msaa, self._single)
            self.fbo = self._multi[mode.msaa]

    def release(self) -> None:
        """Free the multisampled framebuffers, then everything GLPeer holds."""
        for fbo in self._multi.values():
            fbo.release()
        self._multi = {}
        self.fbo = self._single
        super().release()


def make_peer(width, height):
    """(Peer or None, the reason when None)."""
    ok, reason = llvmpipe.available()
    if not ok:
        return None, reason
    try:
        return Peer(width, height), None
    except Exception as exc:  # a driver that probes fine but fails here: report ours only
        return None, f"GLPeer({width}, {height}) failed: {type(exc).__name__}: {exc}"


# -- measuring -------------------------------------------------------------------------------

@dataclasses.dataclass
class Runner:
    """One point's frame: `run` draws a frame (timed); `prepare`, if any, is called untimed before
    each turn (llvmpipe's modes share one context and must be configured in turn)."""

    run: object
    prepare: object = None


def take_turns(runners: dict, frames: int) -> dict:
    """{key: ms per frame (n,) float64} for runners {key: Runner}, each timed for at least
    `frames` frames in turns of BLOCK frames, every runner in each turn, so that a slow phase of
    this shared machine hits every runner alike."""
    times = {key: [] for key in runners}
    block = min(BLOCK, frames)
    for _ in range(math.ceil(frames / block)):
        for key, runner in runners.items():
            if runner.prepare is not None:
                runner.prepare()
            for _ in range(block):
                start = time.perf_counter()
                runner.run()
                times[key].append((time.perf_counter() - start) * 1e3)
    return {key: np.array(t) for key, t in times.items()}


def measure_scene(scene_name, width, height, frames, patterns, peer) -> tuple[list, dict]:
    """Rows {scene, renderer, mode, times, rmse, p99, psnr} of every mode of one scene, ours and
    llvmpipe's, and the scene's facts {triangles, textured, peer, reference_s}."""
    scene, camera = ACCURACY_SCENES[scene_name]()
    textured = is_textured(scene)
    print(f"{scene_name}: {width}x{height}, {scene.triangle_count:,} triangles, "
          f"{'textured' if textured else 'untextured'}", flush=True)
    truth, reference_s = reference(scene_name, scene, camera, width, height)
    facts = {"triangles": scene.triangle_count, "textured": textured, "reference_s": reference_s,
             "peer": None}

    rows, runners = [], {}
    for mode in select(MODES, textured, patterns):
        kwargs = mode.kwargs()
        t0 = time.perf_counter()
        frame = rd.render(scene, camera, width, height, **kwargs)  # warm-up: compiles, pyramids
        row = {"scene": scene_name, "renderer": "ours", "mode": mode, **errors(frame.color, truth)}
        print(f"  ours     {mode.name:28s} RMSE {row['rmse']:.2e}  p99 {row['p99']:.2e}  "
              f"PSNR {row['psnr']:5.1f} dB  (first frame {time.perf_counter() - t0:.1f} s)",
              flush=True)
        rows.append(row)
        runners["ours", mode] = Runner(
            lambda kwargs=kwargs: rd.render(scene, camera, width, height, **kwargs))

    if peer is None:
        facts["peer"] = "llvmpipe not measured"
    elif not peer_can_draw(scene):
        facts["peer"] = "llvmpipe cannot draw this scene (normal map or environment)"
    else:
        for mode in select(PEER_MODES, textured, patterns):
            if not peer.supports(mode):
                print(f"  llvmpipe {mode.name:28s} not supported, skipped")
                continue

            def prepare(mode=mode):
                peer.configure(scene, camera, mode)
                peer.render()  # untimed: the first frame after a reconfiguration

            prepare()
            row = {"scene": scene_name, "renderer": "llvmpipe", "mode": mode,
                   **errors(peer.render(), truth)}
            print(f"  llvmpipe {mode.name:28s} RMSE {row['rmse']:.2e}  p99 {row['p99']:.2e}  "
                  f"PSNR {row['psnr']:5.1f} dB", flush=True)
            rows.append(row)
            runners["llvmpipe", mode] = Runner(peer.render, prepare)

    times = take_turns(runners, frames)
    for row in rows:
        row["times"] = times[row["renderer"], row["mode"]]
    mark_pareto(rows)
    for row in rows:
        print(f"  {row['renderer']:8s} {row['mode'].name:28s} {np.median(row['times']):8.1f} ms "
              f"(min {row['times'].min():.1f})  RMSE {row['rmse']:.2e}  {row['pareto']}")
    return rows, facts


# -- analysis --------------------------------------------------------------------------------

def median_ms(row) -> float:
    """The row's median ms per frame."""
    return float(np.median(row["times"]))


RMSE_TIE = 1e-3  # RMSEs within 0.1 % of each other count as equal: the digits a table shows


def dominates(a, b) -> bool:
    """a is at least as fast and as accurate (RMSE, to RMSE_TIE) as b, and strictly better in
    one."""
    ta, tb = median_ms(a), median_ms(b)
    no_worse = a["rmse"] <= b["rmse"] * (1.0 + RMSE_TIE)
    better = a["rmse"] < b["rmse"] * (1.0 - RMSE_TIE)
    return ta <= tb and no_worse and (ta < tb or better)


def mark_pareto(rows) -> None:
    """Set row["pareto"]: for our modes "front" when no other of our modes dominates it (lower
    time and lower RMSE), else ""; for llvmpipe's, which of our modes dominate it, if any.
    The front is over our modes: it is the menu this renderer offers."""
    ours = [r for r in rows if r["renderer"] == "ours"]
    for row in rows:
        beaten_by = [o for o in ours if o is not row and dominates(o, row)]
        if row["renderer"] == "ours":
            row["pareto"] = "" if beaten_by else "front"
        elif beaten_by:
            fastest = min(beaten_by, key=median_ms)
            row["pareto"] = f"dominated by ours {fastest['mode'].name}"
        else:
            row["pareto"] = "not dominated by ours"


def pick_lines(rows, facts) -> list:
    """The "which mode to pick" summary: per scene and RMSE threshold the fastest of our modes
    below it, and across scenes the mode that is below it on every scene at the least total
    time (a mode's filter does not count on untextured scenes: Mode.on). facts: measure_scene's
    {scene: facts}, in the order of the report."""
    lines = []
    for scene_name in facts:
        ours = [r for r in rows if r["scene"] == scene_name and r["renderer"] == "ours"]
        if not ours:
            continue
        parts = []
        for threshold in THRESHOLDS:
            good = [r for r in ours if r["rmse"] < threshold]
            if good:
                best = min(good, key=median_ms)
                parts.append(f"RMSE < {threshold:g}: **{best['mode'].name}** "
                             f"({median_ms(best):.1f} ms, RMSE {best['rmse']:.2e})")
            else:
                parts.append(f"RMSE < {threshold:g}: none of the modes")
        fastest = min(ours, key=median_ms)
        best = min(ours, key=lambda r: r["rmse"])
        parts.append(f"fastest {fastest['mode'].name} ({median_ms(fastest):.1f} ms, RMSE "
                     f"{fastest['rmse']:.2e}); most accurate {best['mode'].name} "
                     f"({median_ms(best):.1f} ms, RMSE {best['rmse']:.2e})")
        lines.append(f"- {scene_name}: " + "; ".join(parts) + ".")

    measured = [s for s in facts if any(r["scene"] == s for r in rows)]
    if len(measured) > 1:
        by_scene = {s: {r["mode"]: r for r in rows if r["scene"] == s and r["renderer"] == "ours"}
                    for s in measured}
        for threshold in THRESHOLDS:
            candidates = []
            for mode in MODES:
                runs = [by_scene[s].get(mode.on(facts[s]["textured"])) for s in measured]
                if all(r is not None and r["rmse"] < threshold for r in runs):
                    candidates.append((sum(median_ms(r) for r in runs), mode))
            if candidates:
                total, mode = min(candidates, key=lambda c: c[0])
                lines.append(f"- every scene below RMSE {threshold:g}: **{mode.name}** "
                             f"({total:.0f} ms for one frame of each of the {len(measured)} scenes).")
            else:
                missing = [s for s in measured
                           if not any(r["rmse"] < threshold for r in by_scene[s].values())]
                lines.append(f"- no single mode is below RMSE {threshold:g} on every scene"
                             + (f" (none at all on {', '.join(missing)})" if missing else "") + ".")
    return lines


# -- output ----------------------------------------------------------------------------------

def write_markdown(path, args, width, height, rows, facts, peer, peer_reason, picks, seconds,
                   loads):
    """bench/results/accuracy.md: settings, the table, and the summary. loads: the 1-minute
    load average at the start and at the end of the run (the other users of the machine)."""
    command = f"python bench/accuracy.py --size {width}x{height} --frames {args.frames}"
    if args.scenes != list(ACCURACY_SCENES):
        command += " --scenes " + " ".join(args.scenes)
    if args.modes:
        command += " --modes " + " ".join(repr(p) for p in args.modes)
    if args.no_llvmpipe:
        command += " --no-llvmpipe"
    lines = [
        "# Time against error: every mode that matters, on five scenes", "",
        f"Command: `{command}` ({seconds / 60:.1f} min). Machine: {os.cpu_count()} cores, shared "
        f"and noisy (medians move by 10-30 % between runs); 1-minute load average {loads[0]:.1f} "
        f"at the start, {loads[1]:.1f} at the end, this run's own two threads included.", "",
        f"ms per frame: median (minimum in brackets) of {args.frames}+ frames after a warm-up "
        f"frame, {THREADS} threads, colour only (aovs=()); all modes of a scene, llvmpipe's "
        f"included, take turns of {BLOCK} frames. Errors against rd.render(shading=\"phong\", "
        "quality=\"reference\") at the same size (float64, 8 x 8 jittered strata, EWA), over all "
        "pixels: RMSE and p99 (99th percentile of a pixel's largest channel error) in linear "
        "colour, PSNR of the sRGB-encoded images, peak 1. Mode = shading/texture filter/"
        f"antialiasing; anisotropic and EWA at anisotropy {ANISOTROPY}; \"-\": the scene has no "
        "texture, so the filter does not matter. Pareto: \"front\" = no other of our modes is both "
        "faster and more accurate (RMSE); llvmpipe's rows say whether one of ours is.", "",
        "Scenes (bench/accuracy_scenes.py): spot = textured Spot (bench/scenes.py); grazing = "
        "the checkerboard plane at 80 degrees; normal_plane = a glossy plane at 62 degrees under "
        "a 512 x 512 egg-crate normal map (32 bumps per side, one bump per 1/32 unit; "
        "magnified at the bottom, several bumps per pixel at the top, a point light's highlight "
        "in the middle); sphere330k = the 327,680-triangle icosphere; mirror_sphere = the "
        "20,480-triangle icosphere with reflectivity 0.8 in a 256 x 256 cube map, drawn as the "
        "skybox too (bench/surface_detail.py's). Linear RMSE and p99 take HDR values as they "
        "are: on mirror_sphere a few pixels of the reflected sun (up to ~26 linear) dominate "
        "them, while PSNR, of the clipped sRGB images, weighs the whole frame.", "",
    ]
    if peer is not None:
        lines += [f"Peer: {peer.gl_renderer}, {peer.threads} rasterizer threads "
                  f"(LP_NUM_THREADS={THREADS}), max anisotropy {peer.max_anisotropy:g}, MSAA up to "
                  f"{peer.max_samples} samples (multisampled RGBA32F framebuffer resolved by a "
                  "blit, inside the timed frame). A frame: clear, draw, glFinish, read back.", ""]
    else:
        lines += [f"llvmpipe not measured: {peer_reason}", ""]
    lines += ["## Which mode to pick", ""] + picks + [""]
    lines += ["## All points", "",
              "| scene | renderer | mode | ms | RMSE | p99 | PSNR dB | Pareto |",
              "|---|---|---|---|---|---|---|---|"]
    for row in rows:
        t = row["times"]
        lines.append(f"| {row['scene']} | {row['renderer']} | {row['mode'].name} | "
                     f"{np.median(t):.1f} [{t.min():.1f}] | {row['rmse']:.2e} | {row['p99']:.2e} | "
                     f"{row['psnr']:.1f} | {row['pareto']} |")
    lines += ["", "## Scenes", "", "| scene | triangles | textured | reference (s) | llvmpipe |",
              "|---|---|---|---|---|"]
    for name, fact in facts.items():
        lines.append(f"| {name} | {fact['triangles']:,} | {'yes' if fact['textured'] else 'no'} | "
                     f"{fact['reference_s']:.0f} | {fact['peer'] or 'yes'} |")
    path.write_text("\n".join(lines) + "\n")
    print(f"wrote {path}")


def plot(path, rows, scene_names, width, height):
    """bench/results/accuracy.png: per scene, ms per frame (log) against RMSE (log), one
    labelled point per mode, our Pareto front as a staircase, llvmpipe's points as triangles."""
    import matplotlib

    matplotlib.use("Agg")  # no display on this machine; and no window wanted anyway
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    names = [s for s in scene_names if any(r["scene"] == s for r in rows)]
    cols = min(3, len(names))
    nrows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(6.2 * cols, 5.0 * nrows), squeeze=False)
    for ax in axes.flat[len(names):]:
        ax.set_visible(False)
    for ax, name in zip(axes.flat, names):
        ours = [r for r in rows if r["scene"] == name and r["renderer"] == "ours"]
        peer = [r for r in rows if r["scene"] == name and r["renderer"] == "llvmpipe"]
        front = sorted((r for r in ours if r["pareto"] == "front"), key=median_ms)
        if front:
            # A staircase: everything above and to the right of it is dominated.
            ax.plot([median_ms(r) for r in front], [r["rmse"] for r in front], drawstyle="steps-post",
                    color="tab:blue", alpha=0.5, lw=1.5, label="our Pareto front")
            ax.scatter([median_ms(r) for r in front], [r["rmse"] for r in front], s=60,
                       facecolors="none", edgecolors="black", lw=0.8, zorder=4)
        for group, marker, color, who in ((ours, "o", "tab:blue", "ours"),
                                          (peer, "^", "tab:red", "llvmpipe")):
            if not group:
                continue
            ax.scatter([median_ms(r) for r in group], [r["rmse"] for r in group], marker=marker,
                       s=30, color=color, label=who, zorder=3)
            for r in group:
                ax.annotate(r["mode"].label, (median_ms(r), r["rmse"]), fontsize=6.5,
                            xytext=(3, 3), textcoords="offset points", color=color)
        ax.set_xscale("log")
        ax.set_yscale("log")
        # Plain numbers on the time axis, and only 2x and 5x minor labels: a range within one
        # decade would otherwise have no label, or crowded 3x10^2-style ones.
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(FuncFormatter(
            lambda v, _: f"{v:g}" if round(v / 10 ** math.floor(math.log10(v))) in (2, 5) else ""))
        ax.set_title(name)
        ax.set_xlabel("ms per frame (median)")
        ax.set_ylabel("RMSE vs reference (linear)")
        ax.grid(True, which="both", alpha=0.25)
        ax.legend(fontsize=7, loc="best", title="circled: on the front", title_fontsize=7)
    fig.suptitle(f"Time against error, {width}x{height}, {THREADS} threads. Labels: shading "
                 "(F/G/P), filter, antialiasing (ss2b = ssaa 2 box, ss2t = tent)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    print(f"wrote {path}")


def main(argv=None) -> int:
    """Measure every scene and mode, print the summary, write the table and the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="1920x1080", help="WxH (default 1920x1080)")
    parser.add_argument("--frames", type=int, default=10, help="timed frames per mode")
    parser.add_argument("--scenes", nargs="+", default=list(ACCURACY_SCENES),
                        choices=list(ACCURACY_SCENES))
    parser.add_argument("--modes", nargs="+", default=None,
                        help="keep the modes whose name contains one of these strings")
    parser.add_argument("--no-llvmpipe", action="store_true", help="leave llvmpipe out")
    parser.add_argument("--out-dir", default=str(HERE / "results"))
    args = parser.parse_args(argv)
    width, height = parse_size(args.size)
    out_dir = pathlib.Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    start, load_start = time.perf_counter(), os.getloadavg()[0]
    peer, peer_reason = (None, "--no-llvmpipe") if args.no_llvmpipe else make_peer(width, height)
    if peer is None:
        print(f"llvmpipe points skipped: {peer_reason}")
    rows, facts = [], {}
    try:
        for name in args.scenes:
            scene_rows, facts[name] = measure_scene(name, width, height, args.frames, args.modes,
                                                    peer)
            rows += scene_rows
    finally:
        if peer is not None:
            peer.release()
    seconds = time.perf_counter() - start

    picks = pick_lines(rows, facts)
    print("\nWhich mode to pick (fastest of ours below each RMSE):")
    print("\n".join(picks))
    write_markdown(out_dir / "accuracy.md", args, width, height, rows, facts,
                   peer, peer_reason, picks, seconds, (load_start, os.getloadavg()[0]))
    plot(out_dir / "accuracy.png", rows, args.scenes, width, height)
    print(f"total {seconds / 60:.1f} min")
    return 0


if __name__ == "__main__":
    sys.exit(main())
