"""The benchmark peer (docs/conventions.md#tests-and-benchmarks): our scenes drawn by Mesa's
llvmpipe through moderngl.

llvmpipe is a JIT-compiled, tile-based CPU OpenGL driver, so it is the like-for-like peer for
this renderer. `GLPeer` uploads a `renderer.Scene` once and draws it with a GLSL port of our
Blinn-Phong (docs/conventions.md#blinn-phong-shading) at Phong frequency, into a linear RGBA32F
colour buffer.

Threads: llvmpipe reads LP_NUM_THREADS once per process, when the first context creates its
screen and rasterizer threads; later contexts in the same process share that screen, whatever
LP_NUM_THREADS says by then (measured with Mesa 22.3: a 1-thread then a 2-thread context run at
the same speed with one `llvmpipe-0` thread, and the reverse order keeps two threads). So
benchmarks must use one thread count per process; `GLPeer.threads` reports the count in effect
and a mismatch with the one asked for warns. `available()` probes in a subprocess for that
reason: it must not fix the thread count of the caller.

`python bench/llvmpipe.py` renders Spot at 1920x1080 (trilinear) as a smoke test.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import functools
import glob
import os
import subprocess
import sys
import time
import warnings

import numpy as np

MAX_LIGHTS = 8
FILTERS = ("nearest", "bilinear", "trilinear", "anisotropic")

GL_TEXTURE_2D = 0x0DE1
GL_TEXTURE_WRAP_S = 0x2802
GL_TEXTURE_WRAP_T = 0x2803
GL_MIRRORED_REPEAT = 0x8370
GL_SRGB8 = 0x8C41
GL_SRGB8_ALPHA8 = 0x8C43
# Stored values given to GLPeer.set_scene: storage -> (moderngl dtype, GL internal format or None
# for moderngl's own: GL_RGB[A]8, GL_RGB[A]16, GL_RGB[A]32F); srgb8 picks GL_SRGB8[_ALPHA8].
SOURCE_FORMATS = {"srgb8": ("f1", None), "unorm8": ("f1", None), "unorm16": ("nu2", None),
                  "float32": ("f4", None)}

VERTEX_SHADER = """
#version 330
uniform mat4 view_proj;
in vec3 in_pos;     // world space
in vec3 in_normal;  // world space, unit (or zero)
in vec2 in_uv;
out vec3 v_pos;
out vec3 v_normal;
out vec2 v_uv;
void main() {
    v_pos = in_pos;
    v_normal = in_normal;
    v_uv = in_uv;
    gl_Position = view_proj * vec4(in_pos, 1.0);
}
"""

# Blinn-Phong as renderer/kernels/shade.py evaluates it: L = ka Ia + kd tex D + ks S with
# D = sum I/r² max(0, n.l) and S = sum I/r² max(0, n.h)^p (no r² for directional lights).
FRAGMENT_SHADER = """
#version 330
const int MAX_LIGHTS = %d;
uniform vec3 eye;
uniform vec3 ambient_light;               // Ia
uniform vec3 ka;
uniform vec3 kd;
uniform vec3 ks;
uniform float shininess;
uniform bool use_texture;
uniform sampler2D diffuse_map;
uniform int n_lights;
uniform vec4 light_vec[MAX_LIGHTS];       // xyz: point position, or unit vector towards a directional light
uniform vec4 light_rgb[MAX_LIGHTS];       // rgb: intensity; a: 0 point, 1 directional
in vec3 v_pos;
in vec3 v_normal;
in vec2 v_uv;
out vec4 f_color;
void main() {
    // Zero-length interpolated normals (opposite vertex normals) are not handled: the benchmark
    // scenes have none, and a face-normal fallback would cost every fragment derivatives.
    vec3 n = normalize(v_normal);
    vec3 v = normalize(eye - v_pos);
    vec3 D = vec3(0.0);
    vec3 S = vec3(0.0);
    for (int k = 0; k < n_lights; ++k) {
        vec3 l = light_vec[k].xyz;
        float att = 1.0;
        if (light_rgb[k].a == 0.0) {
            l -= v_pos;
            float r2 = max(dot(l, l), 1e-20);  // a light on the surface: huge but finite
            l *= inversesqrt(r2);
            att = 1.0 / r2;
        }
        D += light_rgb[k].rgb * (att * max(dot(n, l), 0.0));
        vec3 h = l + v;
        float c = clamp(dot(n, h) * inversesqrt(max(dot(h, h), 1e-30)), 0.0, 1.0);
        // GLSL leaves pow(0, 0) undefined; the model's max(0, n.h)^0 is 1.
        S += light_rgb[k].rgb * (att * (shininess > 0.0 ? pow(c, shininess) : 1.0));
    }
    vec3 diffuse = use_texture ? kd * texture(diffuse_map, v_uv).rgb : kd;
    f_color = vec4(ka * ambient_light + diffuse * D + ks * S, 1.0);  // linear: no sRGB encode
}
""" % MAX_LIGHTS

# Run by available() in a fresh interpreter: creating a context fixes llvmpipe's thread count
# for the process (and a broken driver may crash rather than raise).
_PROBE = """
import moderngl
ctx = moderngl.create_standalone_context(backend="egl", require=330)
print(ctx.info["GL_RENDERER"])
"""


def _set_env(threads: int) -> None:
    """Select surfaceless EGL and llvmpipe with `threads` rasterizer threads (read at driver load)."""
    os.environ["EGL_PLATFORM"] = "surfaceless"
    os.environ["GALLIUM_DRIVER"] = "llvmpipe"
    os.environ["LP_NUM_THREADS"] = str(int(threads))


@functools.lru_cache(maxsize=None)
def available() -> tuple[bool, str]:
    """(True, GL_RENDERER) when moderngl can create an EGL llvmpipe context, else (False, reason).

    Never raises. The probe runs in a subprocess (about a second, cached), so it leaves this
    process's llvmpipe thread count unset.
    """
    try:
        import moderngl  # noqa: F401
    except ImportError:
        return False, "moderngl not installed"
    except Exception as exc:  # a broken binary wheel
        return False, f"moderngl fails to import: {exc}"
    env = dict(os.environ, EGL_PLATFORM="surfaceless", GALLIUM_DRIVER="llvmpipe", LP_NUM_THREADS="1")
    try:
        out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                             text=True, timeout=120)
    except Exception as exc:
        return False, f"no EGL llvmpipe: {exc}"
    if out.returncode != 0:
        lines = (out.stderr or out.stdout).strip().splitlines()
        return False, f"no EGL llvmpipe: {lines[-1] if lines else f'exit status {out.returncode}'}"
    gl_renderer = out.stdout.strip()
    if "llvmpipe" not in gl_renderer:
        return False, f"no EGL llvmpipe: the EGL context is {gl_renderer!r}"
    return True, gl_renderer


def _llvmpipe_threads() -> int | None:
    """The number of llvmpipe rasterizer threads in this process (Linux /proc), or None."""
    try:
        names = [open(p).read().strip() for p in glob.glob(f"/proc/{os.getpid()}/task/*/comm")]
    except OSError:
        return None
    return sum(name.startswith("llvmpipe-") for name in names) if names else None


@functools.lru_cache(maxsize=None)
def _gl_tex_parameteri():
    """glTexParameteri of the current context, for what moderngl does not expose (mirrored repeat).
    libGL (glvnd) dispatches to the context that moderngl made current."""
    lib = ctypes.CDLL(ctypes.util.find_library("GL") or "libGL.so.1")
    fn = lib.glTexParameteri
    fn.argtypes = [ctypes.c_uint, ctypes.c_uint, ctypes.c_int]
    fn.restype = None
    return fn


def _world_geometry(mesh, pose: np.ndarray):
    """World-space (positions (n, 3), unit normals (n, 3), faces (m, 3)), float64 and int64.

    The same rules as renderer.flatten: normals by the inverse transpose; zero or missing normals
    from renderer.normals.vertex_normals; faces reversed under a mirroring pose so that computed
    normals keep pointing outwards.
    """
    from renderer.normals import vertex_normals

    positions = mesh.vertices @ pose[:3, :3].T + pose[:3, 3]
    faces = mesh.faces[:, [0, 2, 1]] if np.linalg.det(pose[:3, :3]) < 0 else mesh.faces
    if mesh.normals is None:
        return positions, vertex_normals(positions, faces, mesh.normal_weighting), faces
    n = mesh.normals @ np.linalg.inv(pose[:3, :3])  # rows: (M^-T n)^T = n^T M^-1
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
    missing = length[:, 0] == 0
    if missing.any():
        n[missing] = vertex_normals(positions, faces, mesh.normal_weighting)[missing]
    return positions, n, faces


def _source_rgba8(texture) -> np.ndarray | None:
    """The texture's 8-bit source as (H, W, 4) uint8 with row 0 at v = 0 (GL's bottom row), or None
    when it cannot be recovered exactly (no path, not 8-bit, or not what `.texels` was decoded from)."""
    from renderer.colorspace import srgb_to_linear

    if getattr(texture, "path", None) is None:
        return None
    try:
        import imageio.v3 as iio

        img = np.asarray(iio.imread(texture.path))
    except Exception:
        return None
    if img.dtype != np.uint8 or img.ndim not in (2, 3):
        return None
    img = img[:, :, None] if img.ndim == 2 else img
    rgb = np.repeat(img[:, :, :1], 3, axis=2) if img.shape[2] in (1, 2) else img[:, :, :3]
    codes = np.arange(256) / 255.0
    table = (srgb_to_linear(codes) if texture.colorspace == "srgb" else codes).astype(np.float32)
    rgb = rgb[::-1]
    if rgb.shape != texture.texels.shape or not np.allclose(table[rgb], texture.texels, rtol=0, atol=1e-6):
        return None  # the file changed, or Texture decodes differently: trust the texels
    rgba = np.full(rgb.shape[:2] + (4,), 255, np.uint8)
    rgba[:, :, :3] = rgb
    return rgba


def _in_own_context(method):
    """`method` run with its GLPeer's context made current: with more than one GLPeer in a
    process (one per frame size), GL calls otherwise go to whichever context was made last
    (measured: a 1080p peer drew into nothing once a 700x700 one existed). The context stays
    current afterwards, as a single peer's always was, for callers that use `ctx` directly
    (bench/accuracy.py's multisampled framebuffers)."""
    @functools.wraps(method)
    def run(self, *args, **kwargs):
        self.ctx.__enter__()  # makes it current; the matching __exit__ would undo that
        return method(self, *args, **kwargs)
    return run


class GLPeer:
    """An llvmpipe context with a width x height RGBA32F + depth framebuffer.

    threads sets LP_NUM_THREADS, which llvmpipe honours only for the first context of a process
    (see the module docstring); `threads` afterwards is the count in effect (None if unknown).
    Attributes: gl_renderer (str), anisotropy_supported (bool), max_anisotropy (float, 1 without
    the extension), texture_upload (list of (texture path or None, "srgb8" | "rgba8" | "rgba32f"))
    and anisotropy_used (float or None) for the current scene.
    """

    def __init__(self, width: int, height: int, threads: int = 2):
        import moderngl

        self.width, self.height = int(width), int(height)
        _set_env(threads)
        self.ctx = ctx = moderngl.create_standalone_context(backend="egl", require=330)
        self.gl_renderer = ctx.info["GL_RENDERER"]
        self.threads = _llvmpipe_threads()
        if self.threads is not None and self.threads != int(threads):
            warnings.warn(f"llvmpipe runs {self.threads} threads, not {threads}: LP_NUM_THREADS is "
                          "read once per process; use one thread count per process", stacklevel=2)
        self.anisotropy_supported = bool({"GL_EXT_texture_filter_anisotropic",
                                          "GL_ARB_texture_filter_anisotropic"} & ctx.extensions)
        self.max_anisotropy = float(ctx.max_anisotropy) if self.anisotropy_supported else 1.0
        self.program = ctx.program(vertex_shader=VERTEX_SHADER, fragment_shader=FRAGMENT_SHADER)
        self.program["diffuse_map"].value = 0
        self.fbo = ctx.framebuffer(
            color_attachments=[ctx.renderbuffer((self.width, self.height), 4, dtype="f4")],
            depth_attachment=ctx.depth_renderbuffer((self.width, self.height)))  # DEPTH_COMPONENT24
        self._textures: dict = {}  # id(Texture) -> (Texture, moderngl.Texture, upload kind)
        self._sources: dict = {}   # id(Texture) -> (stored values, kind) given to set_scene
        self._draws: list = []     # (vao, vbo, ibo, material uniforms, moderngl.Texture or None)
        self._background = (0.0, 0.0, 0.0)
        self.texture_upload: list = []
        self.anisotropy_used = None

    # -- scene -------------------------------------------------------------------------------
    def _upload_texture(self, texture):
        """A mipmapped GL texture for `texture`, created once per Texture object."""
        hit = self._textures.get(id(texture))
        if hit is not None:
            return hit[1]
        h, w = texture.texels.shape[:2]
        given = self._sources.get(id(texture))
        rgba8 = None if given is not None else _source_rgba8(texture)
        if given is not None:
            # The stored values the caller gave, in the GL format of their storage.
            source, kind = given
            kind_storage = kind.split("-")[0]
            dtype, internal = SOURCE_FORMATS[kind_storage]
            channels = source.shape[2]
            if kind_storage == "srgb8":
                internal = GL_SRGB8_ALPHA8 if channels == 4 else GL_SRGB8
            gltex = self.ctx.texture((w, h), channels, np.ascontiguousarray(source).tobytes(),
                                     dtype=dtype, internal_format=internal)
        elif rgba8 is not None:
            # 8-bit storage, as a GL application would upload the PNG; GL decodes sRGB before
            # filtering, and glGenerateMipmap averages in linear (checked: the level-1 texel of
            # codes 0 and 255 reads 0.496), as docs/conventions.md#colour-spaces asks.
            srgb = texture.colorspace == "srgb"
            kind = "srgb8" if srgb else "rgba8"
            gltex = self.ctx.texture((w, h), 4, rgba8.tobytes(), dtype="f1",
                                     internal_format=GL_SRGB8_ALPHA8 if srgb else None)
        else:
            kind = "rgba32f"
            rgba = np.ones((h, w, 4), np.float32)
            rgba[:, :, :3] = texture.texels
            gltex = self.ctx.texture((w, h), 4, rgba.tobytes(), dtype="f4")
        gltex.build_mipmaps()
        self._textures[id(texture)] = (texture, gltex, kind)
        return gltex

    def _configure_texture(self, gltex, texture, texture_filter, anisotropy):
        import moderngl

        mip = texture_filter in ("trilinear", "anisotropic")
        mag = moderngl.NEAREST if texture_filter == "nearest" else moderngl.LINEAR
        gltex.filter = (moderngl.LINEAR_MIPMAP_LINEAR if mip else mag, mag)
        if self.anisotropy_supported:
            # 1 switches anisotropic filtering off (trilinear keeps its own meaning).
            level = min(float(anisotropy), self.max_anisotropy) if texture_filter == "anisotropic" else 1.0
            gltex.anisotropy = level
            if texture_filter == "anisotropic":
                self.anisotropy_used = level
        wrap = texture.wrap
        wrap_s, wrap_t = (wrap, wrap) if isinstance(wrap, str) else wrap
        for axis, mode, pname in (("repeat_x", wrap_s, GL_TEXTURE_WRAP_S), ("repeat_y", wrap_t, GL_TEXTURE_WRAP_T)):
            if mode == "mirror":
                gltex.use(0)  # binds it to GL_TEXTURE_2D for the raw call
                _gl_tex_parameteri()(GL_TEXTURE_2D, pname, GL_MIRRORED_REPEAT)
            elif mode in ("repeat", "clamp"):
                setattr(gltex, axis, mode == "repeat")  # False: CLAMP_TO_EDGE
            else:
                raise ValueError(f"unknown texture wrap {mode!r}")

    @_in_own_context
    def set_scene(self, scene, camera, texture_filter: str = "trilinear", anisotropy: float = 16,
                  shading: str = "phong", sources=()) -> None:
        """Upload `scene` (a renderer.Scene) seen by `camera` (a renderer.Camera).

        Geometry goes to world space in float64 and is uploaded as float32 VBOs; each diffuse
        texture is uploaded once per GLPeer. texture_filter: "nearest" | "bilinear" (base level)
        | "trilinear" | "anisotropic" (trilinear plus up to `anisotropy` probes, when the driver
        has EXT_texture_filter_anisotropic; otherwise it stays trilinear and anisotropy_used is
        None). Only Phong shading is ported. sources: (Texture, array, kind) triples giving
        a texture's stored values to upload instead, (H, W, 3 or 4) with row 0 at v = 0, kind
        "STORAGE-rgb" or "STORAGE-rgba" with STORAGE one of SOURCE_FORMATS (bench/texture_cases.py).
        """
        self._sources = {id(tex): (array, kind) for tex, array, kind in sources}
        if shading != "phong":
            raise ValueError(f"GLPeer ports Phong shading only, not {shading!r}")
        if texture_filter not in FILTERS:
            raise ValueError(f"texture_filter must be one of {FILTERS}, got {texture_filter!r}")
        if len(scene.lights) > MAX_LIGHTS:
            raise ValueError(f"GLPeer supports up to {MAX_LIGHTS} lights, the scene has {len(scene.lights)}")
        for vao, vbo, ibo, _, _ in self._draws:
            vao.release(); vbo.release(); ibo.release()
        self._draws = []
        self.anisotropy_used = None
        prog = self.program

        view_proj = camera.projection_matrix(self.width / self.height) @ camera.view_matrix()
        prog["view_proj"].write(view_proj.T.astype(np.float32).tobytes())  # GLSL is column-major
        prog["eye"].value = tuple(camera.position)
        prog["ambient_light"].value = tuple(scene.ambient)
        light_vec = np.zeros((MAX_LIGHTS, 4), np.float32)
        light_rgb = np.zeros((MAX_LIGHTS, 4), np.float32)
        for k, light in enumerate(scene.lights):
            light_rgb[k, :3] = light.intensity
            if hasattr(light, "position"):
                light_vec[k, :3] = light.position
            else:  # a directional light travels along `direction`: l points back along it
                light_vec[k, :3] = -light.direction / np.linalg.norm(light.direction)
                light_rgb[k, 3] = 1.0
        prog["light_vec"].write(light_vec.tobytes())
        prog["light_rgb"].write(light_rgb.tobytes())
        prog["n_lights"].value = len(scene.lights)
        self._background = tuple(float(c) for c in scene.background)

        for mesh, pose in scene.meshes:
            if len(mesh.faces) == 0:
                continue
            positions, normals, faces = _world_geometry(mesh, np.asarray(pose, np.float64))
            uvs = mesh.uvs if mesh.uvs is not None else np.zeros((len(positions), 2))
            vertices = np.hstack([positions, normals, uvs]).astype(np.float32)  # (n, 8) interleaved
            vbo = self.ctx.buffer(vertices.tobytes())
            ibo = self.ctx.buffer(faces.astype(np.uint32).tobytes())
            vao = self.ctx.vertex_array(prog, [(vbo, "3f 3f 2f", "in_pos", "in_normal", "in_uv")],
                                        index_buffer=ibo, index_element_size=4)
            mat = mesh.material
            gltex = None
            if mat.diffuse_texture is not None and mesh.uvs is not None:
                gltex = self._upload_texture(mat.diffuse_texture)
                self._configure_texture(gltex, mat.diffuse_texture, texture_filter, anisotropy)
            uniforms = {"ka": tuple(mat.ambient), "kd": tuple(mat.diffuse), "ks": tuple(mat.specular),
                        "shininess": float(mat.shininess), "use_texture": gltex is not None}
            self._draws.append((vao, vbo, ibo, uniforms, gltex))
        # Keep only this scene's textures (the dict holds the Texture, so ids are not reused).
        used = {id(m.material.diffuse_texture) for m, _ in scene.meshes if m.uvs is not None}
        for key in [k for k in self._textures if k not in used]:
            self._textures.pop(key)[1].release()
        self.texture_upload = [(getattr(tex, "path", None), kind) for tex, _, kind in self._textures.values()]

    # -- frames ------------------------------------------------------------------------------
    @_in_own_context
    def _frame(self) -> np.ndarray:
        """Clear, draw, finish and read back: (H, W, 4) float32 read-only view, row 0 at the top."""
        import moderngl

        ctx = self.ctx
        self.fbo.use()
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.CULL_FACE)
        ctx.depth_func = "<"
        # Alpha 0 marks the background: fragments write alpha 1.
        self.fbo.clear(*self._background, 0.0, depth=1.0)
        for vao, _, _, uniforms, gltex in self._draws:
            for name, value in uniforms.items():
                self.program[name].value = value
            if gltex is not None:
                gltex.use(0)
            vao.render(moderngl.TRIANGLES)
        ctx.finish()
        # RGBA32F matches the attachment, so glReadPixels is a copy, not a format conversion.
        data = self.fbo.read(components=4, dtype="f4")
        return np.frombuffer(data, np.float32).reshape(self.height, self.width, 4)[::-1]

    def render_rgba(self) -> np.ndarray:
        """One frame, (H, W, 4) float32: linear RGB, and alpha 1 where a fragment was drawn, 0
        elsewhere; row 0 is the top of the image (GL's bottom-up rows flipped)."""
        return np.array(self._frame())

    def render(self) -> np.ndarray:
        """One frame, (H, W, 3) float32 linear RGB, row 0 at the top."""
        return np.ascontiguousarray(self._frame()[:, :, :3])

    def time_frames(self, n: int) -> np.ndarray:
        """Milliseconds of n frames, (n,) float64, after one warm-up frame (shader JIT, first
        texture use). A frame is clear + draw + glFinish + readback into a numpy array, as our
        renderer's frame ends with its numpy buffers."""
        self._frame()
        times = np.empty(int(n))
        for i in range(int(n)):
            start = time.perf_counter()
            self._frame()
            times[i] = (time.perf_counter() - start) * 1e3
        return times

    def release(self) -> None:
        """Free the GL objects and the context."""
        with self.ctx:  # the objects in their own context, then the context itself
            for vao, vbo, ibo, _, _ in self._draws:
                vao.release(); vbo.release(); ibo.release()
            for _, gltex, _ in self._textures.values():
                gltex.release()
            self._draws, self._textures = [], {}
            self.fbo.release()
            self.program.release()
        self.ctx.release()


if __name__ == "__main__":
    import pathlib

    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))
    from scenes import spot_scene

    from renderer.colorspace import linear_to_srgb

    ok, why = available()
    if not ok:
        sys.exit(f"llvmpipe peer unavailable: {why}")
    peer = GLPeer(1920, 1080, threads=2)
    peer.set_scene(*spot_scene(True), texture_filter="trilinear")
    print(f"GL_RENDERER: {peer.gl_renderer}")
    print(f"llvmpipe threads: {peer.threads} (LP_NUM_THREADS={os.environ['LP_NUM_THREADS']})")
    print(f"anisotropic filtering: {peer.anisotropy_supported}, max {peer.max_anisotropy:g}")
    print(f"texture upload: {peer.texture_upload}")
    ms = peer.time_frames(20)
    print(f"Spot 1920x1080 trilinear: median {np.median(ms):.2f} ms per frame "
          f"(min {ms.min():.2f}, max {ms.max():.2f}, 20 frames)")
    import imageio.v3 as iio

    image = peer.render()
    iio.imwrite("/tmp/llvmpipe_spot.png", np.round(linear_to_srgb(image) * 255).astype(np.uint8))
    print("wrote /tmp/llvmpipe_spot.png")
