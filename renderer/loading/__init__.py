"""Loading scenes from files: Wavefront OBJ (with MTL), read by `renderer.loading.obj_reader`; glTF 2.0
(.gltf + .bin) and GLB, and the geometry formats PLY, STL and OFF, through trimesh.

`load_scene(path)` reads a glTF with ``trimesh.load(..., force="scene", process=False,
maintain_order=True)`` and turns every mesh of the trimesh scene graph into
``scene.add(Mesh(...), pose=T)`` with its node's world transform T. Nothing is merged, welded
or reordered.

Geometry
    Vertex normals are passed on only when the file has them (trimesh leaves file normals in
    ``mesh._cache.cache["vertex_normals"]``); otherwise ``normals=None`` and the renderer computes
    them. UVs are passed on when present, with (0, 0) the bottom-left of the image (trimesh
    flips glTF's V on load). An OBJ file gives one Mesh per ``usemtl`` material, in the order
    the materials are first used, triangles in the file's order within a material, and a vertex
    for each distinct (v, vt, vn) corner; UVs and normals are kept for a mesh when all its
    corners have them. A mesh is named after the file when it is the only one, else after its
    material.

OBJ / MTL materials (Blinn-Phong, mapped one to one)
    Ka -> ambient, Kd -> diffuse, Ks -> specular, Ns -> shininess, map_Kd -> diffuse_texture
    (sRGB). The exact floats are read (trimesh rounds its own colours to 8 bits). Keys missing from
    the MTL take `Material`'s defaults (ka 0.1, kd 0.8, ks 0.3, Ns 32), except that Kd defaults to 1
    when map_Kd is given, so the texture shows as it is. Faces without a material (no MTL, no
    ``usemtl``, or a name the MTL does not define) get ``DEFAULT_MATERIAL``'s values, with a
    warning when a library or a material is missing. A texture file that cannot be found gives a
    `SceneLoadWarning` naming the MTL file and the material, and the flat Kd colour is used; a
    texture file that exists but cannot be used (corrupt, empty, not an image, over 16384 texels on
    a side or more than 1 GiB decoded) is a `SceneLoadError` naming the texture file. Several
    ``mtllib`` libraries are all read; texture paths are looked up beside the MTL file, then beside
    the OBJ file. ``map_Bump`` / ``bump`` -> bump_texture (its ``-bm`` -> bump_scale), ``norm`` /
    ``map_Kn`` -> normal_texture, ``disp`` -> displacement_texture, all read as linear data;
    other texture options (``-s``, ``-o`` ...) are ignored.

glTF PBR materials -> Blinn-Phong (a documented approximation, not a PBR renderer)
    base = baseColorFactor RGB (linear floats, default 1); m = metallicFactor (default 1);
    r = roughnessFactor (default 1)::

        diffuse   kd = base                  (the baseColorTexture, sRGB, multiplies kd)
        specular  ks = 0.04 (1 - m) + base m (F0 of the metallic workflow: 4 % for dielectrics)
        shininess p  = clamp(2 / alpha² - 2, 1, 1e4) with alpha = r²
                       (the Blinn-Phong exponent whose lobe matches a Beckmann lobe of roughness
                       alpha, Walter et al. 2007)
        ambient   ka = base                  (ambient light lights the base colour, as in three.js)

    kd is not darkened by metalness, so that a textured metal keeps its texture (the renderer
    has no reflections for a metal's colour to show in). The texture's sampler (read from the JSON:
    trimesh drops samplers) gives the wrap modes, one per axis, passed on as the pair
    (wrap_s, wrap_t): REPEAT (10497, the default) -> "repeat", MIRRORED_REPEAT (33648) -> "mirror",
    CLAMP_TO_EDGE (33071) -> "clamp". Its filters give the texture's own `filter`, used when
    `render` is not given one: minFilter NEAREST (9728) -> "nearest", LINEAR (9729) ->
    "bilinear", any *_MIPMAP_* (9984-9987) -> "trilinear"; a non-mipmap minFilter with magFilter
    NEAREST (9728) -> "nearest"; no minFilter -> None (the renderer's default, trilinear).
    Invalid sampler values (not integers, unknown codes, a sampler that does not exist) take these
    defaults with a `SceneLoadWarning`. A missing image file is a warning and the flat base colour
    is used; an image that exists but cannot be used (corrupt, not an image, too large) is a
    `SceneLoadError` naming the image file (or the scene file and image index when embedded);
    an image in a format trimesh does not read (image/ktx2 ...) is skipped with a warning.
    normalTexture -> normal_texture (linear data, with its sampler) and its scale -> normal_scale.
    Ignored: alpha (baseColorFactor[3], alphaMode), emissive factor and texture,
    metallicRoughnessTexture, occlusion texture, texCoord sets other than 0,
    KHR_texture_transform.

glTF tangents
    trimesh drops the TANGENT attribute, so it is read from the file's own accessors (float VEC4,
    or normalized signed byte / short as KHR_mesh_quantization allows; any byteStride; buffers
    from external files, data URIs or the GLB BIN chunk) and set on the loaded mesh as
    ``mesh.tangents``, (n, 4) float32 in the vertex order of ``mesh.vertices``: xyz as stored,
    w snapped to +1 / -1 (w < 0 -> -1), bitangent = cross(normal, xyz) * w. UVs are flipped by
    trimesh but tangents need no change: glTF's bitangent already points up the image, along
    trimesh's v. Meshes without TANGENT have ``mesh.tangents = None`` (the renderer generates
    them, `renderer.tangents`). The tangents are attached only when the mesh's vertices are
    exactly the primitive's POSITION values in file order (trimesh, with process=False and
    maintain_order=True, keeps them); otherwise, and for a primitive without NORMAL (glTF says
    its tangents must then be ignored), a TANGENT accessor that cannot be read (sparse, no
    bufferView, out of its buffer, wrong type or count, NaN or Inf), they are dropped with a
    `SceneLoadWarning`.

glTF cameras and lights
    All perspective and orthographic cameras are read from the file's JSON (trimesh exposes one camera only), each
    placed by the world transform of every node that uses it, composed down the node hierarchy
    (matrix or TRS) of the file's default scene; ``scene.cameras`` is ordered by camera index, then
    by node order, so with one node per camera ``scene.cameras[i]`` is the file's camera i.
    yfov and znear are taken as they are, a missing zfar is an infinite far plane, aspectRatio is
    ignored (the render size decides). Orthographic cameras become `Camera.orthographic` with
    their xmag, ymag, znear and zfar (all required, as glTF says).
    KHR_lights_punctual lights are read too: "point" -> PointLight at the node's origin,
    "directional" -> DirectionalLight along the node's -Z, "spot" -> SpotLight at the node's
    origin along its -Z with innerConeAngle (default 0) and outerConeAngle (default pi / 4);
    intensity = color * intensity taken one to one (docs/conventions.md, "Lights from glTF":
    candela for point and spot lights, so I / r² is the irradiance in lux, and lux for
    directional lights), range ignored.

Referenced files (renderer/loading/file_access.py)
    Textures, material libraries and buffers are read only when they lie, after symlinks, in the
    scene file's folder (or below it), are regular files (no FIFO, device or folder) and are at
    most 1 GiB; ``allow_outside=True`` lifts the folder rule. A refused texture or library is a
    warning and is dropped; a refused buffer is an error. glTF documents are checked and
    flattened before trimesh reads them (renderer/loading/gltf_prepare.py): required extensions, the
    node tree (any depth, each node once), references and byte ranges, triangle fans. World
    coordinates beyond ±1e18 are refused (renderer/scene_range.py).

The loaded Scene has ambient 0 and a black background: files carry no ambient intensity; the
command line supplies a small one (DEFAULT_AMBIENT in renderer/cli.py), so that an MTL's
`Ka 1 1 1`, as Blender and photogrammetry tools write it, is a dim ambient term and not white.
Meshes without a material get DEFAULT_MATERIAL, whose ka = kd for the same reason.

Errors
    `SceneFileNotFoundError` (a FileNotFoundError) for a missing scene file or a missing glTF buffer;
    `SceneLoadError` (a ValueError) for an unsupported extension, an empty or malformed file, a
    file without triangles, face indices out of range, NaN or Inf coordinates and invalid material
    or camera values, and texture images that exist but cannot be used. Each message is one line
    and names the file; for OBJ files, also the line (`renderer.loading.obj_reader` lists what is
    accepted, what is skipped with a warning and what is an error).
"""
from __future__ import annotations

import io
import json
import math
import os
import struct
import warnings
from urllib.parse import unquote

import numpy as np

from ..camera import Camera
from ..colorspace import srgb_to_linear
from .file_access import RefusedFileError, check_referenced, read_referenced, reference_path, scene_resolver
from ..scene import DirectionalLight, Material, Mesh, PointLight, Scene, SpotLight
from ..texture import Texture

SUPPORTED_EXTENSIONS = (".obj", ".gltf", ".glb", ".ply", ".stl", ".off")
_TRIMESH_FORMATS = {".ply": "ply", ".stl": "stl", ".off": "off"}  # geometry only, read by trimesh

#: Values for faces that have no material.
DEFAULT_MATERIAL = dict(ambient=(0.8, 0.8, 0.8), diffuse=(0.8, 0.8, 0.8), specular=(0.3, 0.3, 0.3),
                        shininess=32.0)

_GL_WRAP = {10497: "repeat", 33648: "mirror", 33071: "clamp"}
_GL_MIN_FILTER = {9728: "nearest", 9729: "bilinear", 9984: "trilinear", 9985: "trilinear",
                  9986: "trilinear", 9987: "trilinear"}
_GL_MAG_FILTER = {9728: "nearest", 9729: "bilinear"}
_GL_NEAREST = 9728


class SceneLoadError(ValueError):
    """A scene file that cannot be used: unsupported, empty, malformed or with invalid data."""


class SceneFileNotFoundError(FileNotFoundError):
    """A scene file, or a file it needs (a glTF buffer), does not exist."""

    def __str__(self):  # plain one-line message, not FileNotFoundError's "[Errno ...]" form
        return str(self.args[0]) if self.args else ""


class SceneLoadWarning(UserWarning):
    """Something in a scene file was skipped (a missing texture, an unsupported camera ...)."""


def _warn(message: str) -> None:
    warnings.warn(message, SceneLoadWarning, stacklevel=3)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if text else type(exc).__name__


def _wrap_key(wrap):
    """"repeat" or ("repeat", "clamp") -> a hashable (wrap_s, wrap_t) pair."""
    if isinstance(wrap, str):
        return (wrap, wrap)
    return tuple(wrap)


def _check_pil_size(image) -> None:
    """Reject an absurd PIL image from its header, before it is decoded (Texture checks arrays
    only once they are decoded)."""
    from ..texture import MAX_DECODED_BYTES, MAX_SIDE

    size = getattr(image, "size", None)
    if not (hasattr(image, "convert") and isinstance(size, tuple) and len(size) == 2):
        return
    width, height = size
    if width == 0 or height == 0:
        raise ValueError(f"empty image ({width}x{height})")
    if max(width, height) > MAX_SIDE:
        raise ValueError(f"{width}x{height} exceeds {MAX_SIDE} texels on a side")
    mode = str(getattr(image, "mode", ""))
    bands = len(image.getbands()) if hasattr(image, "getbands") else 4
    itemsize = 4 if mode in ("I", "F") else 2 if "16" in mode else 1
    if width * height * max(bands, 1) * itemsize > MAX_DECODED_BYTES:
        raise ValueError(f"{width}x{height} decodes to more than 1 GiB")


def _texture_reason(exc: BaseException, file_path: str) -> str:
    """Texture's error message without the file name (the caller names the file once)."""
    if isinstance(exc, OSError) and exc.strerror and not isinstance(exc, FileNotFoundError):
        return exc.strerror[:1].lower() + exc.strerror[1:]  # "permission denied", not "[Errno 13] ..."
    text = _one_line(exc)
    for name in (os.path.abspath(file_path), file_path):
        for prefix in (f"cannot read image {name}: ", f"{name}: "):
            if text.startswith(prefix):
                text = text[len(prefix):]
    if "Could not find a backend" in text:  # imageio's long "pip install ..." advice
        text = "not a readable image (unknown or unsupported format)"
    return text or type(exc).__name__


# --------------------------------------------------------------------------------------------
# entry points


def load_scene(path, *, default_material: Material | None = None, lights: bool = True,
               allow_outside: bool = False) -> Scene:
    """Load an OBJ (with MTL), glTF or GLB file into a `Scene`: meshes with their node transforms,
    materials, textures, and (glTF) cameras and KHR_lights_punctual lights.

    `default_material` replaces `DEFAULT_MATERIAL` for faces without a material; `lights=False`
    skips the file's lights. Files the scene references (textures, material libraries, buffers)
    are read only from the scene file's folder, only when they are regular files of at most
    `renderer.file_access.MAX_REFERENCED_BYTES`; `allow_outside=True` lets them lie anywhere.
    Raises `SceneFileNotFoundError` or `SceneLoadError` (see the module docstring); issues
    `SceneLoadWarning` for missing or refused textures and other skipped content.
    """
    try:
        path = os.fspath(path)
    except TypeError:
        raise TypeError(f"scene path must be a str or os.PathLike, got {type(path).__name__}") from None
    if os.path.isdir(path):
        raise SceneLoadError(f"{path}: is a folder, not a scene file")
    if not os.path.isfile(path):
        raise SceneFileNotFoundError(f"scene file not found: {path}")
    ext = os.path.splitext(path)[1].lower()
    if ext not in SUPPORTED_EXTENSIONS:
        raise SceneLoadError(f"{path}: unsupported file type {ext or '(no extension)'!r}; "
                             f"supported: {', '.join(SUPPORTED_EXTENSIONS)}")
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise SceneLoadError(f"{path}: cannot read: {exc.strerror or _one_line(exc)}") from None
    if not data or data.isspace():  # (not data.strip(): no copy of a big file)
        raise SceneLoadError(f"{path}: file is empty")
    # Values out of range are checked and reported in words (renderer/scene_range.py), so numpy's
    # overflow warnings, with their source paths, would only come before the one-line error.
    with np.errstate(all="ignore"):
        if ext == ".obj":
            source = [data]
            del data  # _load_obj takes the bytes out of `source`, so it can drop them when decoded
            scene = _load_obj(path, source, default_material, allow_outside)
        elif ext in _TRIMESH_FORMATS:
            scene = _load_geometry_file(path, data, _TRIMESH_FORMATS[ext], default_material)
        else:
            scene = _load_gltf(path, data, default_material, lights, ext == ".glb", allow_outside)
    from ..scene_range import check_scene_range

    try:  # coordinates the renderer cannot draw (v 1e300 0 0, a 1e300 node scale)
        check_scene_range(scene, path)
    except ValueError as exc:
        raise SceneLoadError(str(exc)) from None
    return scene


def _load_geometry_file(path: str, data: bytes, file_type: str,
                        default_material: Material | None) -> Scene:
    """PLY (ASCII and binary), STL (ASCII and binary) and OFF, through trimesh: triangles (its
    polygons triangulated by trimesh), file normals when PLY has them, the default material.
    A file of points or lines only is a SceneLoadError saying so."""
    import trimesh

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            loaded = trimesh.load(io.BytesIO(data), file_type=file_type, process=False,
                                  maintain_order=True)
    except Exception as exc:  # trimesh raises many types on malformed data
        raise SceneLoadError(f"{path}: malformed {file_type.upper()}: {_one_line(exc)}") from None
    if isinstance(loaded, trimesh.Trimesh):
        tscene = trimesh.Scene()
        tscene.add_geometry(loaded, geom_name=os.path.basename(path))
    elif isinstance(loaded, trimesh.Scene):
        tscene = loaded
    else:  # a PointCloud or Path
        raise SceneLoadError(f"{path}: no triangles found (points or lines only)")
    for geom in tscene.geometry.values():
        if isinstance(geom, trimesh.Trimesh) and len(geom.vertices) and \
                not np.all(np.isfinite(np.asarray(geom.vertices))):
            raise SceneLoadError(f"{path}: vertex coordinates include NaN or Inf")
        if isinstance(geom, trimesh.Trimesh) and len(geom.faces) and \
                (geom.faces.min() < 0 or geom.faces.max() >= len(geom.vertices)):
            raise SceneLoadError(f"{path}: face indices out of range")
    converter = _Converter(path, default_material)
    return converter.build(tscene, tscene.graph.nodes_geometry)


def scene_from_trimesh(obj, *, source: str | None = None,
                       default_material: Material | None = None) -> Scene:
    """Build a Scene from a trimesh.Trimesh or trimesh.Scene (meshes with their node transforms,
    materials as in `load_scene`, and the trimesh scene's camera if it has one). `source` names
    the object in error messages."""
    import trimesh

    label = source or "trimesh object"
    if isinstance(obj, trimesh.Trimesh):
        tscene = trimesh.Scene()
        tscene.add_geometry(obj, geom_name=obj.metadata.get("name") or "mesh")
        obj_scene = tscene
    elif isinstance(obj, trimesh.Scene):
        obj_scene = obj
    else:
        raise TypeError(f"scene_from_trimesh needs a trimesh.Trimesh or trimesh.Scene, "
                        f"got {type(obj).__name__}")
    converter = _Converter(label, default_material)
    scene = converter.build(obj_scene, obj_scene.graph.nodes_geometry)
    if isinstance(obj, trimesh.Scene) and getattr(obj, "has_camera", False):
        try:
            cam = obj.camera
            yfov = math.radians(float(cam.fov[1]))
            zfar = cam.z_far if cam.z_far and math.isfinite(cam.z_far) else None
            scene.cameras.append(Camera(np.asarray(obj.camera_transform, dtype=np.float64), yfov,
                                        float(cam.z_near), zfar, name=str(cam.name or "camera")))
        except (ValueError, TypeError, AttributeError) as exc:
            _warn(f"{label}: camera skipped: {_one_line(exc)}")
    return scene


# --------------------------------------------------------------------------------------------
# turning a trimesh scene into ours


class _Converter:
    """Shared by every format: trimesh geometry + material objects -> Mesh / Material."""

    def __init__(self, label: str, default_material: Material | None, material_hook=None,
                 trimesh_colors: bool = True):
        self.label = label
        # False for glTF, whose COLOR_0 is read exactly from its accessor (_attach_gltf_attributes)
        # rather than from trimesh's 8-bit copy
        self.trimesh_colors = trimesh_colors
        self.default = default_material
        self.material_hook = material_hook  # callable(trimesh material, geometry name) -> Material | None
        self._materials: dict = {}
        self._textures: dict = {}
        self._keep: list = []

    # textures -------------------------------------------------------------------------------

    def texture_from_path(self, file_path: str, wrap="repeat", filter: str | None = None,
                          colorspace: str = "srgb") -> Texture:
        """The texture of an image file, shared by every material that uses it with the same
        wrap modes, filter and colour space. Raises ValueError or OSError for a file that cannot
        be used."""
        wrap = _wrap_key(wrap)
        key = (os.path.abspath(file_path), wrap, filter, colorspace)
        tex = self._textures.get(key)
        if tex is None:
            if os.path.isfile(file_path) and os.path.getsize(file_path) == 0:
                raise ValueError(f"{file_path}: empty file (0 bytes)")
            tex = Texture(file_path, colorspace=colorspace, wrap=wrap, filter=filter)
            self._textures[key] = tex
        return tex

    def texture_from_image(self, image, wrap="repeat", filter: str | None = None,
                           colorspace: str = "srgb") -> Texture:
        """The texture of a decoded (PIL) image, e.g. one embedded in a GLB."""
        wrap = _wrap_key(wrap)
        key = (id(image), wrap, filter, colorspace)
        tex = self._textures.get(key)
        if tex is None:
            _check_pil_size(image)
            if getattr(image, "mode", "").startswith("I;16"):
                image = np.asarray(image).astype(np.uint16)
            tex = Texture(image, colorspace=colorspace, wrap=wrap, filter=filter)
            self._textures[key] = tex
            self._keep.append(image)  # keeps id(image) unique while this converter lives
        return tex

    # materials ------------------------------------------------------------------------------

    def default_material(self) -> Material:
        if self.default is not None:
            return self.default
        mat = self._materials.get("__default__")
        if mat is None:
            mat = Material(name="default", **DEFAULT_MATERIAL)
            self._materials["__default__"] = mat
        return mat

    def material(self, tmat, gname: str) -> Material:
        if tmat is None:
            return self.default_material()
        key = id(tmat)
        if key in self._materials:
            return self._materials[key][0]
        mat = None
        if self.material_hook is not None:
            mat = self.material_hook(tmat, gname)
        if mat is None:
            mat = self._generic_material(tmat)
        self._materials[key] = (mat, tmat)
        return mat

    def _generic_material(self, tmat) -> Material:
        """A trimesh material without file context (scene_from_trimesh)."""
        from trimesh.visual.material import PBRMaterial, SimpleMaterial

        name = str(getattr(tmat, "name", None) or "material")
        try:
            if isinstance(tmat, PBRMaterial):
                factor = tmat.baseColorFactor
                base = (np.asarray(factor[:3], dtype=np.float64) / 255.0) if factor is not None else np.ones(3)
                tex = None
                if tmat.baseColorTexture is not None:
                    tex = self.texture_from_image(tmat.baseColorTexture)
                return pbr_to_blinn_phong(base, tmat.metallicFactor, tmat.roughnessFactor, tex, name)
            if isinstance(tmat, SimpleMaterial):
                values = _simple_material_values(tmat)
                tex = None
                if getattr(tmat, "image", None) is not None:
                    tex = self.texture_from_image(tmat.image)
                    values.setdefault("diffuse", (1.0, 1.0, 1.0))
                return Material(**{**DEFAULT_MATERIAL, **values}, diffuse_texture=tex, name=name)
        except ValueError as exc:
            raise SceneLoadError(f"{self.label}: material {name!r}: {_one_line(exc)}") from None
        return self.default_material()

    # geometry -------------------------------------------------------------------------------

    def build(self, tscene, nodes) -> Scene:
        import trimesh

        scene = Scene()
        meshes: dict = {}
        skipped = 0
        for node in nodes:
            transform, gname = tscene.graph[node]
            geom = tscene.geometry[gname]
            if not isinstance(geom, trimesh.Trimesh):
                skipped += 1
                continue
            if len(geom.faces) == 0:
                continue
            mesh = meshes.get(gname)
            if mesh is None:
                mesh = self.mesh(geom, gname)
                meshes[gname] = mesh
            try:
                scene.add(mesh, pose=np.asarray(transform, dtype=np.float64))
            except ValueError as exc:
                raise SceneLoadError(f"{self.label}: node {node!r}: {_one_line(exc)}") from None
        if scene.triangle_count == 0:
            what = f" ({skipped} point or line geometries only)" if skipped else ""
            raise SceneLoadError(f"{self.label}: no triangles found{what}")
        if skipped:
            _warn(f"{self.label}: {skipped} point or line geometries skipped (triangles only)")
        return scene

    def mesh(self, geom, gname: str) -> Mesh:
        cache = geom._cache.cache
        vertices = np.asarray(geom.vertices, dtype=np.float64)
        normals = None
        if "vertex_normals" in cache:
            n = np.asarray(cache["vertex_normals"], dtype=np.float64)
            if n.shape == vertices.shape:
                normals = n
        visual = getattr(geom, "visual", None)
        uvs = None
        tmat = None
        if visual is not None and getattr(visual, "kind", None) == "texture":
            uv = getattr(visual, "uv", None)
            if uv is not None and len(uv) == len(vertices) and np.ndim(uv) == 2 and np.shape(uv)[1] >= 2:
                uvs = np.asarray(uv, dtype=np.float64)[:, :2]
            tmat = getattr(visual, "material", None)
        material = self.material(tmat, gname)
        if uvs is None and material.diffuse_texture is not None:
            _warn(f"{self.label}: mesh {gname!r} has a textured material {material.name!r} "
                  "but no texture coordinates; the flat colour is used")
        faces = np.asarray(geom.faces)
        colors = None
        kind = getattr(visual, "kind", None) if self.trimesh_colors else None
        if kind == "vertex":
            colors = _rgba8_to_linear(visual.vertex_colors, len(vertices))
        elif kind == "face":
            # a colour per face: each face gets corners of its own, so that colours do not blend
            face_colors = _rgba8_to_linear(visual.face_colors, len(faces))
            if face_colors is not None:
                corners = faces.reshape(-1)
                vertices = vertices[corners]
                normals = normals[corners] if normals is not None else None
                uvs = uvs[corners] if uvs is not None else None
                colors = np.repeat(face_colors, 3, axis=0)
                faces = np.arange(len(corners)).reshape(-1, 3)
        try:
            return Mesh(vertices, faces, normals=normals, uvs=uvs,
                        material=material, name=str(gname), colors=colors)
        except ValueError as exc:
            raise SceneLoadError(f"{self.label}: mesh {gname!r}: {_one_line(exc)}") from None


def _rgba8_to_linear(rgba, n: int) -> np.ndarray | None:
    """trimesh's (n, 4) uint8 sRGB colours -> (n, 4) float64 linear RGBA (alpha stays linear),
    or None when they do not have that shape."""
    a = np.asarray(rgba)
    if a.ndim != 2 or a.shape[0] != n or a.shape[1] not in (3, 4):
        return None
    out = np.ones((n, 4))
    out[:, :3] = srgb_to_linear(a[:, :3] / 255.0)
    if a.shape[1] == 4:
        out[:, 3] = a[:, 3] / 255.0
    return out


def pbr_to_blinn_phong(base, metallic=None, roughness=None, texture: Texture | None = None,
                       name: str = "") -> Material:
    """The glTF metallic-roughness -> Blinn-Phong mapping of the module docstring."""
    base = np.asarray(base, dtype=np.float64).reshape(-1)[:3]
    m = 1.0 if metallic is None else float(metallic)
    r = 1.0 if roughness is None else float(roughness)
    if not (math.isfinite(m) and math.isfinite(r)):
        raise ValueError("metallicFactor and roughnessFactor must be finite")
    m = min(max(m, 0.0), 1.0)
    r = min(max(r, 0.0), 1.0)
    specular = 0.04 * (1.0 - m) + base * m
    alpha = r * r
    shininess = 1e4 if alpha == 0.0 else 2.0 / (alpha * alpha) - 2.0
    shininess = min(max(shininess, 1.0), 1e4)
    return Material(ambient=base, diffuse=base, specular=specular, shininess=shininess,
                    diffuse_texture=texture, name=name)


def _simple_material_values(tmat) -> dict:
    """Exact Ka/Kd/Ks/Ns from a trimesh SimpleMaterial's kwargs (only the keys present)."""
    kw = getattr(tmat, "kwargs", None) or {}
    out = {}
    for key, name in (("ka", "ambient"), ("kd", "diffuse"), ("ks", "specular")):
        if key in kw and kw[key] is not None:
            value = np.asarray(kw[key], dtype=np.float64).reshape(-1)
            if value.size == 1:
                value = np.repeat(value, 3)
            elif value.size > 3:  # "Kd r g b" with extra values
                value = value[:3]
            out[name] = value
    if "ns" in kw and kw["ns"] is not None:
        out["shininess"] = float(np.asarray(kw["ns"], dtype=np.float64).reshape(-1)[0])
    return out


# --------------------------------------------------------------------------------------------
# OBJ


def _count(n: int, what: str) -> str:
    plural = {"vertex": "vertices"}.get(what, what + "s")
    return f"{n} {what if n == 1 else plural}"


class _MtlDef:
    """One `newmtl` block of an MTL file, read by us (trimesh rounds colours to 8 bits and drops
    every material of a library when one colour has a single value)."""

    def __init__(self, name, mtl_path, lineno):
        self.name = name
        self.mtl_path = mtl_path
        self.lineno = lineno
        self.values: dict = {}  # Material keyword -> value, only the keys the file gives
        self.map_kd: str | None = None
        self.maps: dict = {}  # "bump" | "normal" | "displacement" | "emission" -> the reference as written


_MTL_COLOURS = {"ka": "ambient", "kd": "diffuse", "ks": "specular", "ke": "emission"}
# Maps beside map_Kd: data maps (linear) and the emission map (colour, sRGB).
_MTL_MAPS = {"map_bump": "bump", "bump": "bump", "norm": "normal", "map_kn": "normal",
             "disp": "displacement", "map_ke": "emission"}
_MTL_COLOUR_MAPS = ("emission",)


def _scan_mtl(mtl_path: str, text: str) -> dict:
    """name -> _MtlDef: Ka/Kd/Ks (one or three numbers), Ns and the map_Kd reference as written.
    Non-numeric values raise SceneLoadError with the MTL file and line."""
    defs = {}
    current = None
    for lineno, line in enumerate(text.replace("\r\n", "\n").replace("\r", "\n").split("\n"), 1):
        parts = line.split()
        if len(parts) < 2 or parts[0].startswith("#"):
            continue
        key = parts[0].lower()
        if key == "newmtl":
            current = _MtlDef(" ".join(parts[1:]), mtl_path, lineno)
            defs[current.name] = current
        elif current is None:
            continue
        elif key == "map_kd":
            current.map_kd = line.split(None, 1)[1].strip()
        elif key in _MTL_MAPS:
            ref = line.split(None, 1)[1].strip()
            current.maps[_MTL_MAPS[key]] = ref
            tokens = ref.split()
            if _MTL_MAPS[key] == "bump" and "-bm" in tokens[:-1]:
                try:
                    current.values["bump_scale"] = float(tokens[tokens.index("-bm") + 1])
                except (ValueError, IndexError):
                    raise SceneLoadError(f"{mtl_path}: line {lineno}: material {current.name!r}: "
                                         f"-bm needs a number, got {ref!r}") from None
        elif key in _MTL_COLOURS:
            if parts[1].lower() in ("spectral", "xyz"):
                _warn(f"{mtl_path}: line {lineno}: material {current.name!r}: {parts[0]} "
                      f"{parts[1]} is not supported; the default is used")
                continue
            try:
                rgb = [float(x) for x in parts[1:4]]
            except ValueError:
                raise SceneLoadError(f"{mtl_path}: line {lineno}: material {current.name!r}: "
                                     f"{parts[0]} must be numbers, got {' '.join(parts[1:])!r}") from None
            if len(rgb) == 2:
                raise SceneLoadError(f"{mtl_path}: line {lineno}: material {current.name!r}: "
                                     f"{parts[0]} needs one or three numbers")
            current.values[_MTL_COLOURS[key]] = rgb * 3 if len(rgb) == 1 else rgb
        elif key == "ns":
            try:
                current.values["shininess"] = float(parts[1])
            except ValueError:
                raise SceneLoadError(f"{mtl_path}: line {lineno}: material {current.name!r}: "
                                     f"Ns must be a number, got {parts[1]!r}") from None
    return defs


def _decode_text(data: bytes) -> str:
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def _load_obj(path: str, source: list, default_material: Material | None,
              allow_outside: bool = False) -> Scene:
    """The scene of the OBJ file at `path`, whose bytes are the one item of `source`. The item
    is taken out, so that no copy of a big file's text outlives its use."""
    from .obj_reader import ObjError, parse_obj

    data = source.pop()
    if b"\x00" in data:
        raise SceneLoadError(f"{path}: binary data, not a text OBJ file")
    text = _decode_text(data)
    del data
    text = text.replace("\r\n", "\n").replace("\r", "\n").replace("\\\n", "").replace("\t", " ")
    lines = text.split("\n")
    del text
    for i, line in enumerate(lines):  # in place: a line with nothing to strip stays the same object
        lines[i] = line.strip()
    try:
        obj = parse_obj(lines, warn=lambda message: _warn(f"{path}: {message}"))
    except ObjError as exc:
        raise SceneLoadError(f"{path}: {exc}") from None
    del lines
    if obj.triangle_count == 0:
        if obj.skipped_lines:
            raise SceneLoadError(f"{path}: no triangles found (points or lines only)")
        raise SceneLoadError(f"{path}: no triangles found (no 'f' faces)")

    folder = os.path.dirname(os.path.abspath(path))
    mtl_defs, libraries, libraries_read = _read_material_libraries(path, folder, obj.mtllibs,
                                                                   allow_outside)
    used = [g.material for g in obj.groups if g.material is not None]
    undefined = [name for name in used if name not in mtl_defs]
    if undefined and libraries_read:
        _warn(f"{path}: material(s) {', '.join(map(repr, undefined))} not defined in "
              f"{', '.join(libraries)}; the default material is used")
    elif undefined and not obj.mtllibs:
        _warn(f"{path}: 'usemtl' without a material library ('mtllib'); the default material is used")

    converter = _Converter(path, default_material)
    materials: dict = {}

    def obj_material(name):
        d = mtl_defs.get(name) if name is not None else None
        if d is None:
            return converter.default_material()
        if name in materials:
            return materials[name]
        values = dict(d.values)
        tex = _obj_texture(converter, d, d.map_kd, folder, allow_outside=allow_outside) if d.map_kd else None
        if d.map_kd:
            values.setdefault("diffuse", (1.0, 1.0, 1.0))
        if "emission" in d.maps:  # as Kd under map_Kd: the map alone means Ke = 1
            values.setdefault("emission", (1.0, 1.0, 1.0))
        for kind, ref in d.maps.items():
            space = "srgb" if kind in _MTL_COLOUR_MAPS else "linear"
            values[f"{kind}_texture"] = _obj_texture(converter, d, ref, folder, kind, space,
                                                     allow_outside=allow_outside)
        try:
            mat = Material(**{**DEFAULT_MATERIAL, **values}, diffuse_texture=tex, name=name)
        except ValueError as exc:
            raise SceneLoadError(f"{d.mtl_path}: material {name!r}: {_one_line(exc)}") from None
        materials[name] = mat
        return mat

    scene = Scene()
    for group in obj.groups:
        material = obj_material(group.material)
        mesh = _obj_mesh(path, obj, group, material)
        scene.add(mesh)
    return scene


def _obj_mesh(path: str, obj, group, material: Material) -> Mesh:
    """The Mesh of one material group: a vertex per distinct (position, texcoord, normal)
    corner, in the order of the file's indices. UVs (normals) are kept when every corner of
    the group has one."""
    tri = group.triangles
    used = np.unique(tri)
    corners = group.corners[used]
    has_uv = bool(len(obj.texcoords)) and bool((corners[:, 1] >= 0).all())
    has_n = bool(len(obj.normals)) and bool((corners[:, 2] >= 0).all())
    slots = [0] + ([1] if has_uv else []) + ([2] if has_n else [])
    sizes = [len(obj.positions), len(obj.texcoords), len(obj.normals)]
    if math.prod(sizes[k] for k in slots) < 2 ** 62:  # one int64 key per corner: the fast way
        key = corners[:, 0].copy()
        for slot in slots[1:]:
            key = key * sizes[slot] + corners[:, slot]
        _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    else:  # the key would overflow: rows of indices
        _, first, inverse = np.unique(corners[:, slots], axis=0, return_index=True,
                                      return_inverse=True)
    remap = np.empty(len(group.corners), dtype=np.int64)
    remap[used] = inverse.reshape(-1)
    vert = corners[first]
    # one mesh: named after the file, as trimesh and Blender's importer do; several: after their materials
    name = os.path.basename(path) if len(obj.groups) == 1 else (group.material or "default")
    # `v x y z r g b` colours are display (sRGB-encoded) values, as MeshLab and Blender write them
    colors = srgb_to_linear(np.clip(obj.colors[vert[:, 0]], 0.0, 1.0)) if obj.colors is not None else None
    try:
        return Mesh(obj.positions[vert[:, 0]], remap[tri],
                    normals=obj.normals[vert[:, 2]] if has_n else None,
                    uvs=obj.texcoords[vert[:, 1]] if has_uv else None,
                    material=material, name=name, colors=colors)
    except ValueError as exc:
        raise SceneLoadError(f"{path}: mesh {name!r}: {_one_line(exc)}") from None


def _read_material_libraries(path: str, folder: str, mtllibs: list,
                             allow_outside: bool = False) -> tuple[dict, list, int]:
    """Every `mtllib` library, read by us (name -> _MtlDef), the library names and how many
    could be read; a missing, unreadable or refused (`renderer.file_access`) library is a
    warning."""
    mtl_defs: dict = {}
    libraries_read = 0
    libraries = []
    for rest in mtllibs:  # "a.mtl b.mtl", or one name with spaces
        whole = os.path.isfile(os.path.join(folder, unquote(rest)))
        libraries.extend([rest] if whole else rest.split())
    for lib in libraries:
        lib_path = os.path.join(folder, unquote(lib))
        try:
            mtl_text = _decode_text(read_referenced(lib_path, folder, allow_outside))
        except FileNotFoundError:
            _warn(f"{path}: material library {lib!r} not found; its materials use the default material")
            continue
        except RefusedFileError as exc:
            _warn(f"{path}: material library {lib!r} not read: {exc}; using the default material")
            continue
        mtl_defs.update(_scan_mtl(lib_path, mtl_text))
        libraries_read += 1
    return mtl_defs, libraries, libraries_read


def _obj_texture(converter: _Converter, d: _MtlDef, ref: str, obj_folder: str,
                 kind: str = "diffuse", colorspace: str = "srgb", *,
                 allow_outside: bool = False) -> Texture | None:
    """The texture `ref` (as written after map_Kd, bump, norm or disp) of material `d`, or None
    with a warning naming the MTL and the material when the file is not found or is refused
    (outside `obj_folder`, not a regular file, too large: `renderer.file_access`); SceneLoadError
    naming the file when it cannot be used. Data maps (bump, normal, displacement) are linear."""
    tokens = ref.split()
    candidates = [ref]
    if tokens and tokens[-1] != ref:
        candidates.append(tokens[-1])  # after options such as "-s 1 1 1"
    mtl_folder = os.path.dirname(d.mtl_path)
    refused = None
    for cand in candidates:
        cand = unquote(cand).replace("\\", "/")
        for folder in (mtl_folder, obj_folder):
            file_path = os.path.join(folder, cand)
            if os.path.lexists(file_path):
                try:
                    check_referenced(file_path, obj_folder, allow_outside)
                except FileNotFoundError:  # a dangling symlink
                    continue
                except RefusedFileError as exc:
                    refused = refused or str(exc)
                    continue
                try:
                    return converter.texture_from_path(file_path, colorspace=colorspace)
                except (ValueError, OSError) as exc:
                    raise SceneLoadError(f"{d.mtl_path}: material {d.name!r}: texture {file_path}: "
                                         f"{_texture_reason(exc, file_path)}") from None
    if refused is not None:
        what = "texture" if kind == "diffuse" else f"{kind} map"
        _warn(f"{d.mtl_path}: material {d.name!r}: {what} {ref!r} not read: {refused}; "
              + ("using the flat diffuse colour" if kind == "diffuse" else "rendering without it"))
    elif kind == "diffuse":
        _warn(f"{d.mtl_path}: material {d.name!r}: texture {ref!r} not found; using the flat diffuse colour")
    else:
        _warn(f"{d.mtl_path}: material {d.name!r}: {kind} map {ref!r} not found; rendering without it")
    return None


# --------------------------------------------------------------------------------------------
# glTF / GLB


def _parse_glb(path: str, data: bytes) -> dict:
    if len(data) < 20 or data[:4] != b"glTF":
        raise SceneLoadError(f"{path}: not a GLB file (bad header)")
    version, length = struct.unpack_from("<II", data, 4)
    if version != 2:
        raise SceneLoadError(f"{path}: glTF version {version} is not supported (only 2.0)")
    if length > len(data):
        raise SceneLoadError(f"{path}: truncated GLB file ({len(data)} of {length} bytes)")
    chunk_len, chunk_type = struct.unpack_from("<II", data, 12)
    if chunk_type != 0x4E4F534A:
        raise SceneLoadError(f"{path}: malformed GLB: the first chunk is not JSON")
    if 20 + chunk_len > len(data):
        raise SceneLoadError(f"{path}: truncated GLB file (JSON chunk)")
    return _parse_json(path, data[20:20 + chunk_len])


def _parse_json(path: str, raw: bytes) -> dict:
    try:
        header = json.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError:
        raise SceneLoadError(f"{path}: malformed glTF: JSON is not UTF-8 text") from None
    except json.JSONDecodeError as exc:
        raise SceneLoadError(f"{path}: malformed glTF JSON: {exc.msg} at line {exc.lineno} "
                             f"column {exc.colno}") from None
    except ValueError:  # Python's cap on the digits of an integer literal
        raise SceneLoadError(f"{path}: malformed glTF JSON: a number with thousands of "
                             "digits") from None
    except RecursionError:
        raise SceneLoadError(f"{path}: malformed glTF JSON: nested too deeply") from None
    if not isinstance(header, dict):
        raise SceneLoadError(f"{path}: malformed glTF: the JSON is not an object")
    asset = header.get("asset")
    if not isinstance(asset, dict) or "version" not in asset:
        raise SceneLoadError(f"{path}: malformed glTF: no 'asset' with a 'version'")
    if not str(asset["version"]).startswith("2"):
        raise SceneLoadError(f"{path}: glTF version {asset['version']} is not supported (only 2.0)")
    for key in ("nodes", "meshes", "accessors", "bufferViews", "buffers", "materials", "cameras",
                "scenes", "images", "textures", "samplers"):
        if key in header and not isinstance(header[key], list):
            raise SceneLoadError(f"{path}: malformed glTF: {key!r} is not a list")
    return header


def _world_transforms(path: str, header: dict) -> list[tuple[int, np.ndarray]]:
    """(node index, world matrix) for every node of the default scene, depth first in file order
    (walked iteratively by `renderer.gltf_prepare.node_transforms`)."""
    from .gltf_prepare import node_transforms

    try:
        return node_transforms(header)
    except ValueError as exc:
        raise SceneLoadError(f"{path}: {exc}") from None


def _gltf_cameras_and_lights(path: str, header: dict, want_lights: bool, transforms=None):
    cameras = header.get("cameras", [])
    ext = header.get("extensions", {}) if isinstance(header.get("extensions"), dict) else {}
    light_defs = (ext.get("KHR_lights_punctual") or {}).get("lights", []) if want_lights else []
    placed_cameras = []
    lights = []
    if transforms is None:
        transforms = _world_transforms(path, header)
    for order, (i, world) in enumerate(transforms):
        node = header["nodes"][i]
        if "camera" in node:
            ci = node["camera"]
            if not isinstance(ci, int) or not 0 <= ci < len(cameras) or not isinstance(cameras[ci], dict):
                raise SceneLoadError(f"{path}: node {i}: camera {ci!r} does not exist")
            cam = cameras[ci]
            name = str(cam.get("name") or node.get("name") or f"camera {ci}")
            kind = cam.get("type")
            if kind not in ("perspective", "orthographic"):
                _warn(f"{path}: camera {ci} ({name}) is {kind!r}; only perspective and "
                      "orthographic cameras are supported, skipped")
            else:
                p = cam.get(kind)
                try:
                    if not isinstance(p, dict):
                        raise ValueError(f"no {kind!r} object")
                    zfar = p.get("zfar")
                    if kind == "orthographic":
                        camera = Camera.orthographic(float(p["xmag"]), float(p["ymag"]), world,
                                                     znear=float(p["znear"]), zfar=float(p["zfar"]),
                                                     name=name)
                    else:
                        camera = Camera(world, yfov=float(p["yfov"]), znear=float(p["znear"]),
                                        zfar=None if zfar is None else float(zfar), name=name)
                except KeyError as exc:
                    raise SceneLoadError(f"{path}: camera {ci}: missing {exc.args[0]!r}") from None
                except (ValueError, TypeError) as exc:
                    raise SceneLoadError(f"{path}: camera {ci}: {_one_line(exc)}") from None
                placed_cameras.append((ci, order, camera))
        node_ext = node.get("extensions", {})
        if want_lights and isinstance(node_ext, dict) and "KHR_lights_punctual" in node_ext:
            li = node_ext["KHR_lights_punctual"]
            li = li.get("light") if isinstance(li, dict) else li
            if not isinstance(li, int) or not 0 <= li < len(light_defs):
                raise SceneLoadError(f"{path}: node {i}: light {li!r} does not exist")
            light = light_defs[li]
            try:
                color = np.asarray(light.get("color", (1.0, 1.0, 1.0)), dtype=np.float64)
                intensity = color * float(light.get("intensity", 1.0))
                kind = light.get("type")
                if kind == "directional":
                    direction = world[:3, :3] @ np.array([0.0, 0.0, -1.0])
                    lights.append(DirectionalLight(direction, intensity))
                elif kind == "point":
                    lights.append(PointLight(world[:3, 3], intensity))
                elif kind == "spot":
                    spot = light.get("spot", {})
                    if not isinstance(spot, dict):
                        raise ValueError("'spot' must be an object")
                    direction = world[:3, :3] @ np.array([0.0, 0.0, -1.0])
                    lights.append(SpotLight(world[:3, 3], direction, intensity,
                                            float(spot.get("innerConeAngle", 0.0)),
                                            float(spot.get("outerConeAngle", math.pi / 4.0))))
                else:
                    _warn(f"{path}: light {li} has unknown type {kind!r}, skipped")
            except (ValueError, TypeError, AttributeError) as exc:
                raise SceneLoadError(f"{path}: light {li}: {_one_line(exc)}") from None
    placed_cameras.sort(key=lambda t: (t[0], t[1]))
    return [c for _, _, c in placed_cameras], lights


def _gltf_primitive_materials(header: dict) -> dict:
    """trimesh geometry name -> glTF material index, reproducing trimesh's naming of primitives."""
    from trimesh.util import unique_name

    names: dict = {}
    counts: dict = {}
    for m in header.get("meshes", []):
        if not isinstance(m, dict):
            continue
        for p in m.get("primitives", []):
            name = unique_name(m.get("name", "GLTF"), names, counts=counts)
            names[name] = p.get("material") if isinstance(p, dict) else None
    return names


def _is_index(value, items) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and 0 <= value < len(items)


def _gl_code(sampler: dict, key: str, table: dict, where: str, warn) -> int | None:
    """sampler[key] if it is one of `table`'s GL codes; None (with a warning) otherwise."""
    if key not in sampler:
        return None
    value = sampler[key]
    if isinstance(value, bool) or not isinstance(value, int) or value not in table:
        warn(f"{where}: {key} {value!r} is not a valid GL code ({', '.join(map(str, table))}); "
             "using the default")
        return None
    return value


def _gltf_sampler(sampler: dict, where: str, warn) -> tuple:
    """((wrap_s, wrap_t), filter) of a glTF sampler, as the module docstring maps them."""
    ws = _gl_code(sampler, "wrapS", _GL_WRAP, where, warn)
    wt = _gl_code(sampler, "wrapT", _GL_WRAP, where, warn)
    wrap = (_GL_WRAP.get(ws, "repeat"), _GL_WRAP.get(wt, "repeat"))
    mag = _gl_code(sampler, "magFilter", _GL_MAG_FILTER, where, warn)
    minf = _gl_code(sampler, "minFilter", _GL_MIN_FILTER, where, warn)
    if minf is None:
        return wrap, None
    filt = _GL_MIN_FILTER[minf]
    if filt != "trilinear" and mag == _GL_NEAREST:
        filt = "nearest"
    return wrap, filt


def _glb_binary_chunk(data: bytes) -> bytes | None:
    """The BIN chunk of a GLB file, or None."""
    try:
        json_len = struct.unpack_from("<I", data, 12)[0]
        offset = 20 + json_len + (-json_len % 4)
        length, kind = struct.unpack_from("<II", data, offset)
        if kind != 0x004E4942:
            return None
        return data[offset + 8:offset + 8 + length]
    except struct.error:
        return None


def _uri_bytes(uri: str, folder: str) -> bytes:
    if uri.startswith("data:"):
        import base64

        return base64.b64decode(uri.split(",", 1)[1])
    # the scene's folder rule was applied before trimesh read the file; a regular file, capped
    return read_referenced(reference_path(folder, uri), folder, allow_outside=True)


def _gltf_buffer_size(header: dict, index: int, data: bytes, is_glb: bool, folder: str) -> int:
    """The length in bytes of buffer `index`: its file's size (checked by `_load_gltf`), its data
    URI decoded, or the GLB BIN chunk's; 0 when it has no data."""
    buf = header["buffers"][index]
    uri = buf.get("uri")
    if isinstance(uri, str) and not uri.startswith("data:"):
        return os.path.getsize(reference_path(folder, uri))
    if isinstance(uri, str):
        try:
            return len(_uri_bytes(uri, folder))
        except (ValueError, IndexError):
            raise ValueError(f"buffer {index} has a data URI that is not base64") from None
    if is_glb and index == 0:
        chunk = _glb_binary_chunk(data)
        return 0 if chunk is None else len(chunk)
    return 0


def _embedded_image_problem(header: dict, data: bytes, is_glb: bool, folder: str, index: int) -> str:
    """Why an embedded glTF image (bufferView or data URI) that trimesh could not decode cannot
    be used, in a few words."""
    try:
        img = header["images"][index]
        if isinstance(img.get("uri"), str):
            blob = _uri_bytes(img["uri"], folder)
        else:
            view = header["bufferViews"][img["bufferView"]]
            buf = header["buffers"][view.get("buffer", 0)]
            if "uri" in buf:
                raw = _uri_bytes(buf["uri"], folder)
            else:
                raw = _glb_binary_chunk(data) if is_glb else None
            if raw is None:
                return "its buffer data cannot be found"
            start = int(view.get("byteOffset", 0))
            blob = raw[start:start + int(view["byteLength"])]
    except Exception as exc:  # malformed references: say so, in one line
        return f"its data cannot be located ({_one_line(exc)})"
    if not blob:
        return "empty image data (0 bytes)"
    try:
        import PIL.Image

        with PIL.Image.open(io.BytesIO(blob)) as im:
            _check_pil_size(im)
    except PIL.Image.UnidentifiedImageError:
        return "not a readable image (unknown or unsupported format)"
    except Exception as exc:
        return _one_line(exc)
    return "the image data cannot be decoded"


# glTF accessors (trimesh does not pass TANGENT on) ------------------------------------------

# componentType -> (numpy dtype, divisor of a normalized integer: the glTF 2.0 rules
# max(c / (2^(b-1) - 1), -1) for signed and c / (2^b - 1) for unsigned types)
_GLTF_COMPONENTS = {5120: ("<i1", 127.0), 5121: ("<u1", 255.0), 5122: ("<i2", 32767.0),
                    5123: ("<u2", 65535.0), 5125: ("<u4", None), 5126: ("<f4", None)}
_GLTF_TYPE_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
# the primitive modes trimesh turns into geometry (POINTS, LINES, TRIANGLES, TRIANGLE_STRIP); it
# names the others too but skips them
_TRIMESH_MODES = (0, 1, 4, 5)


class _GltfBuffers:
    """The bytes of a glTF file's buffers, read once each: external files, data URIs, GLB BIN."""

    def __init__(self, header: dict, data: bytes, is_glb: bool, folder: str):
        self.header, self.data, self.is_glb, self.folder = header, data, is_glb, folder
        self._cache: dict = {}

    def buffer(self, index) -> bytes:
        buffers = self.header.get("buffers", [])
        if not _is_index(index, buffers) or not isinstance(buffers[index], dict):
            raise ValueError(f"buffer {index!r} does not exist")
        if index not in self._cache:
            uri = buffers[index].get("uri")
            if isinstance(uri, str):
                raw = _uri_bytes(uri, self.folder)
            elif self.is_glb and index == 0:  # the GLB BIN chunk is buffer 0 without a uri
                raw = _glb_binary_chunk(self.data)
                if raw is None:
                    raise ValueError("the GLB file has no BIN chunk")
            else:
                raise ValueError(f"buffer {index} has no data")
            self._cache[index] = raw
        return self._cache[index]

    def accessor(self, index, width: int, normalize: bool, kinds=tuple(_GLTF_COMPONENTS)) -> np.ndarray:
        """Accessor `index` as a (count, width) float64 array, checked against its bufferView and
        buffer. With `normalize`, integer components must be ``normalized`` and are mapped to
        [-1, 1] / [0, 1]; without it they are taken as they are (as trimesh takes them).
        `kinds` are the componentTypes allowed. Raises ValueError, in a few words, for what
        cannot be read."""
        accessors = self.header.get("accessors", [])
        if not _is_index(index, accessors) or not isinstance(accessors[index], dict):
            raise ValueError(f"accessor {index!r} does not exist")
        acc = accessors[index]
        if "sparse" in acc:
            raise ValueError(f"accessor {index} is sparse (not supported)")
        if _GLTF_TYPE_WIDTH.get(acc.get("type")) != width:
            raise ValueError(f"accessor {index} is {acc.get('type')!r}, not a {width}-component type")
        kind = acc.get("componentType")
        if isinstance(kind, bool) or kind not in _GLTF_COMPONENTS or kind not in kinds:
            raise ValueError(f"accessor {index} has componentType {kind!r} "
                             f"(allowed: {', '.join(map(str, kinds))})")
        dtype, divisor = _GLTF_COMPONENTS[kind]
        if normalize and divisor is not None and acc.get("normalized") is not True:
            raise ValueError(f"accessor {index} holds integers that are not normalized")
        count = acc.get("count")
        views = self.header.get("bufferViews", [])
        view_index = acc.get("bufferView")
        if not _is_index(view_index, views) or not isinstance(views[view_index], dict):
            raise ValueError(f"accessor {index} has no bufferView (data from an extension?)")
        view = views[view_index]
        numbers = (count, acc.get("byteOffset", 0), view.get("byteOffset", 0), view.get("byteLength"))
        if not all(isinstance(x, int) and not isinstance(x, bool) and x >= 0 for x in numbers):
            raise ValueError(f"accessor {index} or bufferView {view_index} has an invalid count, "
                             "byteOffset or byteLength")
        item = np.dtype(dtype).itemsize
        element = item * width
        stride = view.get("byteStride", element)  # absent: tightly packed
        if isinstance(stride, bool) or not isinstance(stride, int) or stride < element:
            raise ValueError(f"bufferView {view_index} has byteStride {stride!r} "
                             f"(an element is {element} bytes)")
        raw = self.buffer(view.get("buffer"))
        view_start, view_length = view.get("byteOffset", 0), view["byteLength"]
        if view_start + view_length > len(raw):
            raise ValueError(f"bufferView {view_index} runs past the end of its buffer")
        start = view_start + acc.get("byteOffset", 0)
        if count and start + stride * (count - 1) + element > view_start + view_length:
            raise ValueError(f"accessor {index} runs past the end of bufferView {view_index}")
        if count == 0:
            return np.zeros((0, width))
        # a strided view over the bytes (numpy copes with unaligned data), copied to float64
        values = np.ndarray((count, width), dtype=dtype, buffer=raw, offset=start,
                            strides=(stride, item)).astype(np.float64)
        if divisor is not None and normalize:
            values = np.maximum(values / divisor, -1.0)
        return values


def _gltf_primitives_by_name(header: dict) -> dict:
    """trimesh geometry name -> the glTF primitive (dict) it was made from, reproducing trimesh's
    naming of primitives (one geometry per primitive, names made unique in file order)."""
    from trimesh.util import unique_name

    names: dict = {}
    counts: dict = {}
    for m in header.get("meshes", []):
        if not isinstance(m, dict) or not isinstance(m.get("primitives"), list):
            continue
        for p in m["primitives"]:
            if not isinstance(p, dict):
                continue
            name = unique_name(m.get("name", "GLTF"), names, counts=counts)
            if p.get("mode", 4) in _TRIMESH_MODES:
                names[name] = p
    return names


def _gltf_tangents(path: str, mesh: Mesh, primitive: dict, buffers: _GltfBuffers) -> np.ndarray | None:
    """The primitive's TANGENT as (n, 4) float32 aligned with mesh.vertices, or None (with a
    SceneLoadWarning saying why) when it cannot be used; None without a warning when it has none."""
    attributes = primitive.get("attributes")
    if not isinstance(attributes, dict) or "TANGENT" not in attributes:
        return None
    where = f"{path}: mesh {mesh.name!r}: TANGENT ignored"
    if "NORMAL" not in attributes or mesh.normals is None:
        _warn(f"{where}: the primitive has no NORMAL (glTF: tangents are then ignored)")
        return None
    try:
        # the tangents are per file vertex: usable only if trimesh kept the file's vertices in order
        positions = buffers.accessor(attributes.get("POSITION"), 3, normalize=False)
        if positions.shape != mesh.vertices.shape or not np.array_equal(positions, mesh.vertices):
            _warn(f"{where}: the loaded vertices are not the file's POSITION values in file order")
            return None
        # float, or normalized signed byte / short (KHR_mesh_quantization)
        tangents = buffers.accessor(attributes["TANGENT"], 4, normalize=True, kinds=(5126, 5120, 5122))
    except (ValueError, TypeError, OSError) as exc:  # OSError: a buffer file that cannot be read
        _warn(f"{where}: {_one_line(exc)}")
        return None
    if len(tangents) != len(mesh.vertices):
        _warn(f"{where}: {len(tangents)} tangents for {len(mesh.vertices)} vertices")
        return None
    if not np.all(np.isfinite(tangents)):
        _warn(f"{where}: NaN or Inf values")
        return None
    tangents = tangents.astype(np.float32)
    # glTF's w is +1 or -1; a file's near-misses (0.999 ...) keep their sign
    tangents[:, 3] = np.where(tangents[:, 3] < 0, -1.0, 1.0)
    tangents.setflags(write=False)  # frozen, like the mesh's other arrays
    return tangents


def _attach_gltf_tangents(path: str, header: dict, buffers: _GltfBuffers, scene: Scene) -> None:
    """Set ``mesh.tangents`` on every mesh of `scene` from its glTF primitive's TANGENT, or None."""
    primitives = _gltf_primitives_by_name(header)
    seen = set()
    for mesh, _ in scene.meshes:
        if id(mesh) in seen:  # one Mesh per geometry, placed by several nodes
            continue
        seen.add(id(mesh))
        primitive = primitives.get(mesh.name)
        mesh.tangents = _gltf_tangents(path, mesh, primitive, buffers) if primitive is not None else None


def _gltf_colors(path: str, mesh: Mesh, primitive: dict, buffers: _GltfBuffers) -> np.ndarray | None:
    """The primitive's COLOR_0 as (n, 4) float64 linear RGBA aligned with mesh.vertices (VEC3:
    alpha 1; normalized unsigned bytes and shorts decoded as glTF says, c / 255 and c / 65535), or
    None (with a SceneLoadWarning saying why) when it cannot be used; None without a warning when
    it has none."""
    attributes = primitive.get("attributes")
    if not isinstance(attributes, dict) or "COLOR_0" not in attributes:
        return None
    where = f"{path}: mesh {mesh.name!r}: COLOR_0 ignored"
    try:
        index = attributes["COLOR_0"]
        accessors = buffers.header.get("accessors", [])
        kind = accessors[index].get("type") if _is_index(index, accessors) and \
            isinstance(accessors[index], dict) else None
        width = {"VEC3": 3, "VEC4": 4}.get(kind)
        if width is None:
            raise ValueError(f"accessor {index!r} is {kind!r}, not VEC3 or VEC4")
        positions = buffers.accessor(attributes.get("POSITION"), 3, normalize=False)
        if positions.shape != mesh.vertices.shape or not np.array_equal(positions, mesh.vertices):
            raise ValueError("the loaded vertices are not the file's POSITION values in file order")
        colors = buffers.accessor(index, width, normalize=True, kinds=(5126, 5121, 5123))
    except (ValueError, TypeError, OSError) as exc:  # OSError: a buffer file that cannot be read
        _warn(f"{where}: {_one_line(exc)}")
        return None
    if len(colors) != len(mesh.vertices) or not np.all(np.isfinite(colors)):
        _warn(f"{where}: {len(colors)} colours for {len(mesh.vertices)} vertices, or NaN / Inf values")
        return None
    out = np.ones((len(colors), 4))
    out[:, :width] = np.clip(colors, 0.0, 1.0)  # glTF: colour components lie in [0, 1]
    return out


def _attach_gltf_colors(path: str, header: dict, buffers: _GltfBuffers, scene: Scene) -> None:
    """Set ``mesh.colors`` on every mesh of `scene` from its glTF primitive's COLOR_0, or None."""
    from ..scene import vertex_colors

    primitives = _gltf_primitives_by_name(header)
    seen = set()
    for mesh, _ in scene.meshes:
        if id(mesh) in seen:
            continue
        seen.add(id(mesh))
        primitive = primitives.get(mesh.name)
        colors = _gltf_colors(path, mesh, primitive, buffers) if primitive is not None else None
        if colors is not None:
            colors = vertex_colors(colors, len(mesh.vertices))
            colors.setflags(write=False)  # frozen, like the mesh's other arrays
        mesh.colors = colors


def _load_gltf(path: str, data: bytes, default_material: Material | None, want_lights: bool,
               glb_name: bool, allow_outside: bool = False) -> Scene:
    import trimesh

    # the content decides (a .gltf may hold GLB bytes and the reverse), else the extension
    is_glb = data[:4] == b"glTF" or (glb_name and data.lstrip()[:1] != b"{")
    header = _parse_glb(path, data) if is_glb else _parse_json(path, data)
    if not header.get("meshes"):
        raise SceneLoadError(f"{path}: no triangles found (the file has no meshes)")
    folder = os.path.dirname(os.path.abspath(path))
    from . import gltf_prepare

    def external(uri):
        return isinstance(uri, str) and not uri.startswith("data:")

    # Referenced files, checked before trimesh is given them (renderer/loading/file_access.py): a buffer
    # that may not be read is an error, an image a warning (the texture is dropped).
    for i, buf in enumerate(header.get("buffers", [])):
        uri = buf.get("uri") if isinstance(buf, dict) else None
        if external(uri):
            try:
                check_referenced(reference_path(folder, uri), folder, allow_outside)
            except FileNotFoundError:
                raise SceneFileNotFoundError(f"{path}: buffer file not found: {uri}") from None
            except RefusedFileError as exc:
                raise SceneLoadError(f"{path}: buffer {i} ({uri!r}) not read: {exc}") from None
    missing_images = set()
    refused_images: dict = {}  # image index -> why it is not read
    for i, img in enumerate(header.get("images", [])):
        uri = img.get("uri") if isinstance(img, dict) else None
        if external(uri):
            try:
                check_referenced(reference_path(folder, uri), folder, allow_outside)
            except FileNotFoundError:
                missing_images.add(i)
            except RefusedFileError as exc:
                refused_images[i] = str(exc)

    # Checked and flattened before trimesh sees it (renderer/loading/gltf_prepare.py): required
    # extensions, node trees of any depth, triangle fans.
    transforms = _world_transforms(path, header)
    try:
        gltf_prepare.check_extensions(header)
        file_buffers = _GltfBuffers(header, data, is_glb, folder)
        gltf_prepare.check_structure(header, lambda i: _gltf_buffer_size(header, i, data, is_glb, folder))
        tri_header = gltf_prepare.for_trimesh(
            header, transforms, lambda i: file_buffers.accessor(i, 1, normalize=False))
    except RefusedFileError as exc:
        raise SceneLoadError(f"{path}: {exc}") from None
    except (ValueError, TypeError, OSError) as exc:
        raise SceneLoadError(f"{path}: {_one_line(exc)}") from None
    tri_data = gltf_prepare.encode(tri_header, is_glb, _glb_binary_chunk(data) if is_glb else None)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tscene = trimesh.load(io.BytesIO(tri_data), file_type="glb" if is_glb else "gltf",
                                  resolver=scene_resolver(path, allow_outside),
                                  force="scene", process=False, maintain_order=True)
    except (SceneLoadError, SceneFileNotFoundError):
        raise
    except RefusedFileError as exc:
        raise SceneLoadError(f"{path}: {exc}") from None
    except FileNotFoundError as exc:
        raise SceneFileNotFoundError(f"{path}: referenced file not found: {_one_line(exc)}") from None
    except Exception as exc:
        raise SceneLoadError(f"{path}: malformed glTF: {gltf_prepare.trimesh_failure(exc)}") from None

    del tri_data
    prim_material = _gltf_primitive_materials(tri_header)
    json_materials = header.get("materials", [])
    textures = header.get("textures", [])
    images = header.get("images", [])
    samplers = header.get("samplers", [])

    warned: set = set()

    def warn_once(message):
        if message not in warned:
            warned.add(message)
            _warn(message)

    def texture_info(mat_json, name, slot="baseColorTexture"):
        """(image index, (wrap_s, wrap_t), filter) of a material's baseColorTexture (or its
        normalTexture); image index None when it has none."""
        default = (None, ("repeat", "repeat"), None)
        if slot == "baseColorTexture":
            pbr = mat_json.get("pbrMetallicRoughness")
            info = pbr.get("baseColorTexture") if isinstance(pbr, dict) else None
        else:
            info = mat_json.get(slot)
        if info is None:
            return default
        tex_index = info.get("index") if isinstance(info, dict) else None
        if not _is_index(tex_index, textures) or not isinstance(textures[tex_index], dict):
            warn_once(f"{path}: material {name!r}: baseColorTexture refers to texture {tex_index!r}, "
                      "which does not exist; using the flat base colour")
            return default
        tex = textures[tex_index]
        image_index = tex.get("source")
        if image_index is not None and not _is_index(image_index, images):
            warn_once(f"{path}: texture {tex_index}: image {image_index!r} does not exist; "
                      "using the flat base colour")
            return default
        if "sampler" not in tex:
            return image_index, ("repeat", "repeat"), None
        si = tex["sampler"]
        if not _is_index(si, samplers) or not isinstance(samplers[si], dict):
            warn_once(f"{path}: texture {tex_index}: sampler {si!r} does not exist; "
                      "using the default sampler (repeat, trilinear)")
            return image_index, ("repeat", "repeat"), None
        return (image_index,) + _gltf_sampler(samplers[si], f"{path}: sampler {si}", warn_once)

    def gltf_material(tmat, gname):
        from trimesh.visual.material import PBRMaterial

        if not isinstance(tmat, PBRMaterial):
            return None
        name = str(tmat.name or gname)
        index = prim_material.get(gname)
        mat_json = None
        if isinstance(index, int) and 0 <= index < len(json_materials) and isinstance(json_materials[index], dict):
            mat_json = json_materials[index]
            factor = (mat_json.get("pbrMetallicRoughness") or {}).get("baseColorFactor")
            if mat_json.get("name") is not None and mat_json.get("name") != tmat.name:
                mat_json = None  # our reproduction of trimesh's naming did not match
            elif factor is not None and tmat.baseColorFactor is not None:
                try:
                    rounded = np.round(np.clip(np.asarray(factor, dtype=np.float64), 0, 1) * 255)
                    if not np.array_equal(rounded[:3], np.asarray(tmat.baseColorFactor[:3], dtype=np.float64)):
                        mat_json = None
                except (ValueError, TypeError):
                    mat_json = None
        if mat_json is not None:
            pbr = mat_json.get("pbrMetallicRoughness") or {}
            base = pbr.get("baseColorFactor", (1.0, 1.0, 1.0, 1.0))
            metallic = pbr.get("metallicFactor", 1.0)
            roughness = pbr.get("roughnessFactor", 1.0)
            name = str(mat_json.get("name") or f"material {index}")
            image_index, wrap, filt = texture_info(mat_json, name)
        else:
            factor = tmat.baseColorFactor
            base = np.asarray(factor[:3], dtype=np.float64) / 255.0 if factor is not None else (1.0, 1.0, 1.0)
            metallic, roughness = tmat.metallicFactor, tmat.roughnessFactor
            image_index, wrap, filt = None, ("repeat", "repeat"), None
        tex = None
        img_json = images[image_index] if isinstance(image_index, int) else None
        uri = img_json.get("uri") if isinstance(img_json, dict) else None
        if image_index in missing_images:
            _warn(f"{path}: material {name!r}: texture {uri!r} not found; using the flat base colour")
        elif image_index in refused_images:
            warn_once(f"{path}: texture {uri!r} not read: {refused_images[image_index]}; "
                      "using the flat base colour")
        elif external(uri):
            # our own reading of the file, whether trimesh could decode it or not
            file_path = os.path.join(folder, unquote(uri))
            try:
                tex = converter.texture_from_path(file_path, wrap, filt)
            except (ValueError, OSError) as exc:
                raise SceneLoadError(f"{path}: material {name!r}: texture {file_path}: "
                                     f"{_texture_reason(exc, file_path)}") from None
        elif tmat.baseColorTexture is not None:
            where = f"embedded image {image_index}" if image_index is not None else "base colour texture"
            try:
                tex = converter.texture_from_image(tmat.baseColorTexture, wrap, filt)
            except (ValueError, OSError, AttributeError) as exc:
                raise SceneLoadError(f"{path}: material {name!r}: {where}: "
                                     f"{_one_line(exc)}") from None
        elif image_index is not None:
            mime = img_json.get("mimeType") if isinstance(img_json, dict) else None
            if mime not in (None, "image/png", "image/jpeg"):
                _warn(f"{path}: material {name!r}: image {image_index} is {mime!r}, which is not "
                      "supported; using the flat base colour")
            else:
                reason = _embedded_image_problem(header, data, is_glb, folder, image_index)
                raise SceneLoadError(f"{path}: material {name!r}: embedded image {image_index} "
                                     f"cannot be used: {reason}")
        try:
            base = np.asarray(base, dtype=np.float64).reshape(-1)
            if base.size < 3:
                raise ValueError("baseColorFactor must hold 4 numbers")
            material = pbr_to_blinn_phong(base[:3], metallic, roughness, tex, name)
        except (ValueError, TypeError) as exc:
            raise SceneLoadError(f"{path}: material {name!r}: {_one_line(exc)}") from None
        if mat_json is not None and isinstance(mat_json.get("normalTexture"), dict):
            normal_map(material, mat_json["normalTexture"], tmat)
        if mat_json is not None:
            emission(material, mat_json, tmat)
            extensions = mat_json.get("extensions")
            material.unlit = isinstance(extensions, dict) and "KHR_materials_unlit" in extensions
            material.double_sided = mat_json.get("doubleSided", False) is True
        return material

    def emission(material, mat_json, tmat):
        """glTF emissiveFactor (default 0) x KHR_materials_emissive_strength, and
        emissiveTexture (sRGB colour), onto `material`."""
        name = material.name
        factor = mat_json.get("emissiveFactor", (0.0, 0.0, 0.0))
        extensions = mat_json.get("extensions") if isinstance(mat_json.get("extensions"), dict) else {}
        strength = (extensions.get("KHR_materials_emissive_strength") or {})
        strength = strength.get("emissiveStrength", 1.0) if isinstance(strength, dict) else 1.0
        try:
            rgb = np.asarray(factor, dtype=np.float64).reshape(-1)
            if rgb.shape != (3,) or isinstance(strength, bool) or not np.isfinite(float(strength)) \
                    or float(strength) < 0 or not np.all(np.isfinite(rgb)) or (rgb < 0).any():
                raise ValueError
        except (ValueError, TypeError):
            raise SceneLoadError(f"{path}: material {name!r}: emissiveFactor must be 3 numbers >= 0 "
                                 f"and emissiveStrength a number >= 0, got {factor!r}, {strength!r}") from None
        material.emission = rgb * float(strength)
        info = mat_json.get("emissiveTexture")
        if isinstance(info, dict) and material.emission.any():
            material.emission_texture = map_texture(name, info, "emissiveTexture", "emissive texture",
                                                    "using the factor alone", tmat, "srgb")

    def normal_map(material, info, tmat):
        """glTF normalTexture (linear data) with its scale onto `material`."""
        name = material.name
        scale = info.get("scale", 1.0)
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not np.isfinite(scale):
            warn_once(f"{path}: material {name!r}: normalTexture scale {scale!r} is not a number; using 1")
            scale = 1.0
        tex = map_texture(name, info, "normalTexture", "normal map", "rendering without the normal map",
                          tmat, "linear")
        if tex is not None:
            material.normal_texture = tex
            material.normal_scale = float(scale)

    def map_texture(name, info, slot, what, fallback, tmat, colorspace):
        """The Texture of a material's texture slot other than the base colour (glTF `slot`,
        e.g. "normalTexture", its textureInfo `info`), or None with a warning ending in
        `fallback` where the image is missing, refused or cannot be decoded; an image that is
        there but unusable is a SceneLoadError naming `what`."""
        image_index, wrap, filt = texture_info({slot: info}, name, slot)
        if image_index is None:
            return None
        img_json = images[image_index] if isinstance(images[image_index], dict) else {}
        uri = img_json.get("uri")
        if image_index in missing_images:
            _warn(f"{path}: material {name!r}: {what} {uri!r} not found; {fallback}")
            return None
        if image_index in refused_images:
            warn_once(f"{path}: texture {uri!r} not read: {refused_images[image_index]}; "
                      f"{fallback}")
            return None
        try:
            if external(uri):
                return converter.texture_from_path(reference_path(folder, uri), wrap, filt,
                                                   colorspace=colorspace)
            image = getattr(tmat, slot, None)  # trimesh's decoded image of an embedded one
            if image is not None:
                return converter.texture_from_image(image, wrap, filt, colorspace=colorspace)
            _warn(f"{path}: material {name!r}: {what} image {image_index} could not be "
                  f"decoded; {fallback}")
            return None
        except (ValueError, OSError, AttributeError) as exc:
            raise SceneLoadError(f"{path}: material {name!r}: {what}: {_one_line(exc)}") from None

    converter = _Converter(path, default_material, gltf_material, trimesh_colors=False)
    scene = converter.build(tscene, tscene.graph.nodes_geometry)
    buffers = _GltfBuffers(tri_header, data, is_glb, folder)  # each buffer read once for both
    _attach_gltf_tangents(path, tri_header, buffers, scene)
    _attach_gltf_colors(path, tri_header, buffers, scene)
    cameras, lights = _gltf_cameras_and_lights(path, header, want_lights, transforms)
    scene.cameras.extend(cameras)
    scene.lights.extend(lights)
    return scene
