"""Wavefront MTL material libraries, read by us, and the texture files they name.

OBJ / MTL materials (Blinn-Phong, mapped one to one)
    Ka -> ambient, Kd -> diffuse, Ks -> specular, Ke -> emission, Ns -> shininess, map_Kd ->
    diffuse_texture (sRGB). The exact floats are read (trimesh rounds its own colours to 8 bits,
    and drops every material of a library when one colour has a single value). Keys missing from
    the MTL take `Material`'s defaults (ka 0.1, kd 0.8, ks 0.3, Ns 32), except that Kd defaults to 1
    when map_Kd is given, so the texture shows as it is. A texture file that cannot be found gives
    a `SceneLoadWarning` naming the MTL file and the material, and the flat Kd colour is used; a
    texture file that exists but cannot be used (corrupt, empty, not an image, over 16384 texels on
    a side or more than 1 GiB decoded) is a `SceneLoadError` naming the texture file. Several
    ``mtllib`` libraries are all read; texture paths are looked up beside the MTL file, then beside
    the OBJ file. ``map_Bump`` / ``bump`` -> bump_texture (its ``-bm`` -> bump_scale), ``norm`` /
    ``map_Kn`` -> normal_texture, ``disp`` -> displacement_texture, all read as linear data;
    ``map_Ke`` -> emission_texture (sRGB); other texture options (``-s``, ``-o`` ...) are ignored.
    Dissolve: ``d`` (or, without it, ``Tr`` = 1 - d) below 1 -> alpha with alpha_mode "blend";
    ``map_d`` -> alpha_texture (linear; its alpha channel, or its first channel), also "blend"
    (as three.js and Blender's importer draw them).
"""
from __future__ import annotations

import os
from urllib.parse import unquote

from ..texture import Texture
from .errors import SceneLoadError, warn
from .file_access import RefusedFileError, check_referenced, read_referenced
from .textures import TextureCache, texture_reason


class MtlDef:
    """One `newmtl` block of an MTL file, read by us (trimesh rounds colours to 8 bits and drops
    every material of a library when one colour has a single value)."""

    def __init__(self, name, mtl_path, lineno):
        self.name = name
        self.mtl_path = mtl_path
        self.lineno = lineno
        self.values: dict = {}  # Material keyword -> value, only the keys the file gives
        self.map_kd: str | None = None
        self.maps: dict = {}  # "bump" | "normal" | "displacement" | "emission" | "alpha" -> the reference as written
        self.dissolve: float | None = None  # d (or 1 - Tr): the alpha, when given
        self.dissolve_from_tr = False


_MTL_COLOURS = {"ka": "ambient", "kd": "diffuse", "ks": "specular", "ke": "emission"}
# Maps beside map_Kd: data maps (linear) and the emission map (colour, sRGB).
_MTL_MAPS = {"map_bump": "bump", "bump": "bump", "norm": "normal", "map_kn": "normal",
             "disp": "displacement", "map_ke": "emission", "map_d": "alpha"}
#: The maps of `MtlDef.maps` that hold colours (sRGB); the others are linear data.
COLOUR_MAPS = ("emission",)


def decode_text(data: bytes) -> str:
    """An OBJ or MTL file's text: UTF-8 (with or without a BOM), else Latin-1."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def scan_mtl(mtl_path: str, text: str) -> dict:
    """name -> MtlDef: Ka/Kd/Ks (one or three numbers), Ns and the map_Kd reference as written.
    Non-numeric values raise SceneLoadError with the MTL file and line."""
    defs = {}
    current = None
    for lineno, line in enumerate(text.replace("\r\n", "\n").replace("\r", "\n").split("\n"), 1):
        parts = line.split()
        if len(parts) < 2 or parts[0].startswith("#"):
            continue
        key = parts[0].lower()
        if key == "newmtl":
            current = MtlDef(" ".join(parts[1:]), mtl_path, lineno)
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
                warn(f"{mtl_path}: line {lineno}: material {current.name!r}: {parts[0]} "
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
        elif key in ("d", "tr"):
            try:
                value = float(parts[1])
            except ValueError:
                raise SceneLoadError(f"{mtl_path}: line {lineno}: material {current.name!r}: "
                                     f"{parts[0]} must be a number, got {parts[1]!r}") from None
            if not 0.0 <= value <= 1.0:  # usable once clamped: a warning, not an error
                warn(f"{mtl_path}: line {lineno}: material {current.name!r}: {parts[0]} "
                     f"{parts[1]} is outside [0, 1]; clamped")
                value = min(max(value, 0.0), 1.0) if value == value else 1.0
            if key == "d":
                current.dissolve = value
            elif current.dissolve is None or current.dissolve_from_tr:
                current.dissolve = 1.0 - value  # Tr is 1 - d; d wins when both are given
                current.dissolve_from_tr = True
        elif key == "ns":
            try:
                current.values["shininess"] = float(parts[1])
            except ValueError:
                raise SceneLoadError(f"{mtl_path}: line {lineno}: material {current.name!r}: "
                                     f"Ns must be a number, got {parts[1]!r}") from None
    return defs


def read_material_libraries(path: str, folder: str, mtllibs: list,
                            allow_outside: bool = False) -> tuple[dict, list, int]:
    """Every `mtllib` library, read by us (name -> MtlDef), the library names and how many
    could be read; a missing, unreadable or refused (`renderer.loading.file_access`) library is
    a warning."""
    mtl_defs: dict = {}
    libraries_read = 0
    libraries = []
    for rest in mtllibs:  # "a.mtl b.mtl", or one name with spaces
        whole = os.path.isfile(os.path.join(folder, unquote(rest)))
        libraries.extend([rest] if whole else rest.split())
    for lib in libraries:
        lib_path = os.path.join(folder, unquote(lib))
        try:
            mtl_text = decode_text(read_referenced(lib_path, folder, allow_outside))
        except FileNotFoundError:
            warn(f"{path}: material library {lib!r} not found; its materials use the default material")
            continue
        except RefusedFileError as exc:
            warn(f"{path}: material library {lib!r} not read: {exc}; using the default material")
            continue
        mtl_defs.update(scan_mtl(lib_path, mtl_text))
        libraries_read += 1
    return mtl_defs, libraries, libraries_read


def mtl_texture(textures: TextureCache, d: MtlDef, ref: str, obj_folder: str,
                kind: str = "diffuse", colorspace: str = "srgb", *,
                allow_outside: bool = False) -> Texture | None:
    """The texture `ref` (as written after map_Kd, bump, norm or disp) of material `d`, or None
    with a warning naming the MTL and the material when the file is not found or is refused
    (outside `obj_folder`, not a regular file, too large: `renderer.loading.file_access`);
    SceneLoadError naming the file when it cannot be used. Data maps (bump, normal,
    displacement) are linear."""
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
                    return textures.from_path(file_path, colorspace=colorspace)
                except (ValueError, OSError) as exc:
                    raise SceneLoadError(f"{d.mtl_path}: material {d.name!r}: texture {file_path}: "
                                         f"{texture_reason(exc, file_path)}") from None
    if refused is not None:
        what = "texture" if kind == "diffuse" else f"{kind} map"
        warn(f"{d.mtl_path}: material {d.name!r}: {what} {ref!r} not read: {refused}; "
             + ("using the flat diffuse colour" if kind == "diffuse" else "rendering without it"))
    elif kind == "diffuse":
        warn(f"{d.mtl_path}: material {d.name!r}: texture {ref!r} not found; using the flat diffuse colour")
    else:
        warn(f"{d.mtl_path}: material {d.name!r}: {kind} map {ref!r} not found; rendering without it")
    return None
