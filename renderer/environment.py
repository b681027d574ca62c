"""Environment maps: a lat-long map, a sphere map or a cube map (one cross image or six face
images), decoded once into linear float32 texels, with a box-filtered mip pyramid per image or
face, and packed into flat arrays for renderer/kernels/environment_sample.py.

    env = Environment("sky.hdr", format="latlong", rotation=0.0, intensity=1.0)
    env = Environment(["px.png", "nx.png", "py.png", "ny.png", "pz.png", "nz.png"], format="faces")

Formats and their orientation (docs/conventions.md#environment-maps; images are described as
stored, top row first):

- "latlong": an equirectangular map. Column u = 0.5 + atan2(d.x, -d.z) / 2π, so the image centre
  looks down -Z, +X is three quarters of the way across and -X one quarter; the top row is
  straight up (+Y), the bottom row straight down. Any size (2:1 is the usual).
- "spheremap": the classic OpenGL sphere map, a mirror ball photographed looking down -Z with
  +Y up: +Z (the view reflected straight back) is the centre, +X to the right, +Y up, and -Z
  the rim of the disc.
- "faces": six square images of one size, in the order +X, -X, +Y, -Y, +Z, -Z (GL's
  TEXTURE_CUBE_MAP_POSITIVE_X ...). Each is taken as GL takes a face image handed to
  glTexImage2D top row first: s runs left to right and t top to bottom, with GL's major-axis
  table (renderer/kernels/environment_sample.py) giving (face, s, t) for a direction. For example the
  +Z face has +X on its right and +Y at its top; the -Z face has -X on its right and +Y at its
  top; the +Y face has +X on its right and -Z at its top; the -Y face has +X on its right and
  +Z at its top; the +X face has -Z on its right, the -X face +Z, both with +Y at their top.
  Note that GL's table is left-handed: seen from inside the cube in this right-handed world
  the faces appear mirrored left to right (three.js negates x before a cube lookup to undo
  this; this renderer follows GL and does not).
- "cross": one image of the six faces unfolded, its size dividing into square cells of side N:
    horizontal, 4N x 3N:          vertical, 3N x 4N:
        .   +Y   .   .                .   +Y   .
        -X  +Z   +X  -Z               -X  +Z   +X
        .   -Y   .   .                .   -Y   .
                                      .   -Z*  .
  Every cell holds its face upright, exactly as the "faces" format would take that image,
  except -Z* of the vertical cross, which is turned by 180 degrees (its top row is the face's
  bottom row, mirrored), so that it meets -Y along their shared edge. This is the usual
  layout of cross images (the vertical one as in HDRShop-style light-probe crosses): with the
  table above, cells that touch in the image share that edge on the cube, the horizontal
  cross's middle row wrapping around. Unused cells are ignored.

Pixels: 8- and 16-bit images (PNG, JPEG via imageio) are sRGB-decoded (colorspace="linear"
takes them as linear instead); float arrays and HDR files are linear already. Radiance .hdr
files are decoded by renderer/image_decode.py itself, OpenEXR files with the OpenEXR package,
imported only when such a file is read. Non-finite values become 0.

rotation (degrees) turns the environment about +Y, counter-clockwise seen from above (the
right-hand rule about +Y): a lookup along d reads the map at R_y(-rotation) d, so with
rotation=90 what the map has at -Z appears at -X. intensity multiplies every lookup.
"""
from __future__ import annotations

import math
import os
from typing import NamedTuple

import numpy as np

from .kernels import layout as _ks  # the packed layout's codes (no kernel is imported)

from .image_decode import read_image, to_linear
from .texture_pyramid import build_pyramid, level_count

FORMATS = ("latlong", "spheremap", "cross", "faces")
FACE_NAMES = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")
FILTERS = {"nearest": _ks.ENV_FILTER_NEAREST, "bilinear": _ks.ENV_FILTER_BILINEAR,
           "trilinear": _ks.ENV_FILTER_TRILINEAR}

# Cross layouts: (columns, rows) of cells, and per face (in FACE_NAMES order) its cell
# (column, row), rows counted from the top, and whether the cell holds the face turned 180°.
CROSS_LAYOUTS = {
    "horizontal": ((4, 3), ((2, 1, False), (0, 1, False), (1, 0, False),
                            (1, 2, False), (1, 1, False), (3, 1, False))),
    "vertical": ((3, 4), ((2, 1, False), (0, 1, False), (1, 0, False),
                          (1, 2, False), (1, 1, False), (1, 3, True))),
}

class PackedEnvironment(NamedTuple):
    """The arrays that renderer/kernels/environment_sample.sample_environment takes (layout in its
    module docstring)."""
    texels: np.ndarray  # (T, 3) float32
    levels: np.ndarray  # (L, 3) int64: offset, width, height
    info: np.ndarray    # (ENV_INFO_FIELDS,) int64: format, levels per image
    params: np.ndarray  # (ENV_PARAM_FIELDS,) float64: cos, sin of the rotation, intensity


# --- reading -------------------------------------------------------------------------------

def _load(source, what: str, colorspace: str) -> tuple[np.ndarray, str]:
    """One image (path, PIL image or array) -> ((H, W, 3) float32 linear, top row first, and
    its name for messages)."""
    if isinstance(source, (str, os.PathLike)):
        path = os.path.abspath(os.fspath(source))
        img = read_image(path, missing="environment image")
        return to_linear(img, colorspace, path)[0], path
    img = source
    if hasattr(img, "convert") and hasattr(img, "mode"):  # a PIL image
        img = np.asarray(img.convert("RGB") if img.mode not in ("I;16", "I;16B", "I;16L", "F")
                         else img)
    if isinstance(img, (list, tuple)):
        img = np.asarray(img)
    if not isinstance(img, np.ndarray):
        raise TypeError(f"{what}: expected a path, a PIL image or an array, "
                        f"got {type(source).__name__}")
    return to_linear(img, colorspace, what)[0], what


def _split_cross(img: np.ndarray, what: str) -> tuple[list, str]:
    """The six faces of a horizontal or vertical cross (CROSS_LAYOUTS), top row first."""
    h, w = img.shape[:2]
    for layout, ((cols, rows), cells) in CROSS_LAYOUTS.items():
        if w % cols == 0 and h % rows == 0 and w // cols == h // rows:
            n = w // cols
            faces = []
            for col, row, turned in cells:
                cell = img[row * n:(row + 1) * n, col * n:(col + 1) * n]
                faces.append(np.ascontiguousarray(cell[::-1, ::-1] if turned else cell))
            return faces, layout
    raise ValueError(f"{what}: a cross image must divide into 4x3 (horizontal) or 3x4 "
                     f"(vertical) square cells, but its size {w}x{h} (width x height) does not")


def _check_faces(faces: list, names: list):
    for face, name, src in zip(faces, FACE_NAMES, names):
        h, w = face.shape[:2]
        if h != w:
            raise ValueError(f"cube face {name} ({src}) is {w}x{h}: faces must be square")
    h0, w0 = faces[0].shape[:2]
    for face, name, src in zip(faces[1:], FACE_NAMES[1:], names[1:]):
        h, w = face.shape[:2]
        if (h, w) != (h0, w0):
            raise ValueError(f"cube faces differ in size: +X ({names[0]}) is {w0}x{h0} but "
                             f"{name} ({src}) is {w}x{h}")


def _finite_number(name: str, value) -> float:
    if (isinstance(value, bool) or not isinstance(value, (int, float, np.number))
            or not math.isfinite(value)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _rotation_cos_sin(degrees: float) -> tuple[float, float]:
    """cos and sin of `degrees`, exact at multiples of 90."""
    quarter = degrees / 90.0
    if quarter == math.floor(quarter):
        return ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[int(quarter) % 4]
    rad = math.radians(degrees)
    return math.cos(rad), math.sin(rad)


# --- the environment -----------------------------------------------------------------------

class Environment:
    """An environment map, looked up by world direction.

    `Environment(source, format="latlong"|"spheremap"|"cross"|"faces", rotation=0.0,
    intensity=1.0, colorspace="srgb")`. `source` is a path, a PIL image or an (H, W[, C]) array
    for "latlong", "spheremap" and "cross", and a sequence of six of them (or a (6, N, N[, C])
    array), +X, -X, +Y, -Y, +Z, -Z, for "faces". Orientation of each format, decoding and rotation: the module docstring.

    Decoded data, linear float32 (H, W, 3), rows top first as the images are stored:
    `image` for lat-long and sphere maps (None for cube maps), `faces` (six arrays, +X ...
    -Z) for cube maps (None otherwise). `cross_layout` is "horizontal" or "vertical" for a
    cross. `pyramid()` builds the box-filtered mip levels, `packed()` the kernel's arrays.
    """

    def __init__(self, source, format: str = "latlong", rotation: float = 0.0,
                 intensity: float = 1.0, colorspace: str = "srgb"):
        if format not in FORMATS:
            raise ValueError(f"format must be one of {', '.join(FORMATS)}, got {format!r}")
        if colorspace not in ("srgb", "linear"):
            raise ValueError(f"colorspace must be 'srgb' or 'linear', got {colorspace!r}")
        self.format = format
        self.rotation = _finite_number("rotation", rotation)
        self.intensity = _finite_number("intensity", intensity)
        if self.intensity < 0.0:
            raise ValueError(f"intensity must not be negative, got {intensity!r}")
        self.colorspace = colorspace
        self.image = None
        self.faces = None
        self.cross_layout = None
        self.sources: list = []
        if format == "faces":
            if isinstance(source, np.ndarray) and source.ndim == 4:
                source = list(source)  # (6, N, N, C)
            if isinstance(source, (str, os.PathLike, np.ndarray)) or not hasattr(source, "__len__"):
                raise ValueError("format 'faces' needs a sequence of six images "
                                 f"(+X, -X, +Y, -Y, +Z, -Z), got a single {type(source).__name__}")
            if len(source) != 6:
                raise ValueError("format 'faces' needs six images (+X, -X, +Y, -Y, +Z, -Z), "
                                 f"got {len(source)}")
            faces = []
            for src, name in zip(source, FACE_NAMES):
                face, label = _load(src, f"cube face {name}", colorspace)
                faces.append(face)
                self.sources.append(label)
            _check_faces(faces, self.sources)
            self.faces = tuple(faces)
        else:
            if (isinstance(source, (list, tuple)) and len(source) == 6
                    and all(isinstance(s, (str, os.PathLike, np.ndarray)) for s in source)):
                raise ValueError(f"format {format!r} takes one image; six face images need "
                                 "format='faces'")
            img, label = _load(source, f"{format} image", colorspace)
            self.sources.append(label)
            if format == "cross":
                faces, self.cross_layout = _split_cross(img, label)
                self.faces = tuple(faces)
            else:
                self.image = img
        self._pyramid = None
        self._packed: dict = {}

    @property
    def kind(self) -> int:
        """The kernel's format number: ENV_LATLONG, ENV_SPHEREMAP or ENV_CUBE."""
        if self.faces is not None:
            return _ks.ENV_CUBE
        return _ks.ENV_LATLONG if self.format == "latlong" else _ks.ENV_SPHEREMAP

    @property
    def width(self) -> int:
        """Base width in texels (a cube face's side for cube maps)."""
        return (self.faces[0] if self.faces is not None else self.image).shape[1]

    @property
    def height(self) -> int:
        return (self.faces[0] if self.faces is not None else self.image).shape[0]

    @property
    def level_count(self) -> int:
        """Levels of the full pyramid, base and 1 x 1 included."""
        return level_count(self.width, self.height)

    def pyramid(self) -> list:
        """Every mip level, base first, each the box average of the one below
        (renderer.texture_pyramid), rows top first: a list of (h, w, 3) float32 arrays for a
        lat-long or sphere map, a list of six such lists (+X ... -Z) for a cube map. Built on
        the first call and kept."""
        if self._pyramid is None:
            if self.faces is not None:
                self._pyramid = [build_pyramid(face) for face in self.faces]
            else:
                self._pyramid = build_pyramid(self.image)
        return self._pyramid

    def params(self) -> np.ndarray:
        """(ENV_PARAM_FIELDS,) float64 of the current rotation and intensity."""
        params = np.zeros(_ks.ENV_PARAM_FIELDS, np.float64)
        params[_ks.EP_COS], params[_ks.EP_SIN] = _rotation_cos_sin(self.rotation)
        params[_ks.EP_INTENSITY] = self.intensity
        return params

    def packed(self, mipmaps: bool = True) -> PackedEnvironment:
        """The kernel's arrays (layout: renderer/kernels/environment_sample.py). The texels, levels and
        info are built once per `mipmaps` choice (False packs the base level only); params
        follow the current rotation and intensity."""
        mipmaps = bool(mipmaps)
        if mipmaps not in self._packed:
            if self.faces is not None:
                per_face = self.pyramid() if mipmaps else [[face] for face in self.faces]
                images = [level for face in per_face for level in face]  # face-major
                n_levels = len(per_face[0])
            else:
                # Lat-long and sphere maps are packed bottom row first (row 0 is v = 0).
                per = self.pyramid() if mipmaps else [self.image]
                images = [level[::-1] for level in per]
                n_levels = len(per)
            levels = np.zeros((len(images), 3), np.int64)
            offset = 0
            for k, level in enumerate(images):
                levels[k] = (offset, level.shape[1], level.shape[0])
                offset += level.shape[0] * level.shape[1]
            texels = np.empty((offset, 3), np.float32)
            for k, level in enumerate(images):
                texels[levels[k, 0]:levels[k, 0] + level.shape[0] * level.shape[1]] = \
                    level.reshape(-1, 3)
            info = np.zeros(_ks.ENV_INFO_FIELDS, np.int64)
            info[_ks.EI_FORMAT] = self.kind
            info[_ks.EI_LEVELS] = n_levels
            self._packed[mipmaps] = (texels, levels, info)
        texels, levels, info = self._packed[mipmaps]
        return PackedEnvironment(texels, levels, info, self.params())

    def sample(self, directions, ddx=None, ddy=None, filter: str | None = None) -> np.ndarray:
        """Linear RGB (n, 3) float64 along world directions (n, 3) (any length), times the
        intensity. With screen derivatives ddx, ddy (n, 3) the default filter is "trilinear",
        else "bilinear"; "nearest" is the third."""
        dirs = np.ascontiguousarray(np.asarray(directions, np.float64).reshape(-1, 3))
        if filter is None:
            filter = "trilinear" if ddx is not None or ddy is not None else "bilinear"
        if filter not in FILTERS:
            raise ValueError(f"filter must be one of {', '.join(FILTERS)}, got {filter!r}")
        zeros = np.zeros_like(dirs)
        dx = zeros if ddx is None else np.ascontiguousarray(np.broadcast_to(
            np.asarray(ddx, np.float64).reshape(-1, 3), dirs.shape))
        dy = zeros if ddy is None else np.ascontiguousarray(np.broadcast_to(
            np.asarray(ddy, np.float64).reshape(-1, 3), dirs.shape))
        out = np.zeros(dirs.shape, np.float64)
        pk = self.packed(mipmaps=FILTERS[filter] == _ks.ENV_FILTER_TRILINEAR)
        from .kernels.environment_sample import sample_environment_many  # compiled code: on use

        sample_environment_many(pk.texels, pk.levels, pk.info, pk.params, dirs, dx, dy,
                                FILTERS[filter], out)
        return out

    def __repr__(self):
        src = (os.path.basename(self.sources[0])
               if self.sources and os.path.isabs(self.sources[0]) else "array")
        size = f"{self.width}x{self.height}"
        extra = f", {self.cross_layout}" if self.cross_layout else ""
        return (f"Environment({src!r}, {self.format}{extra}, {size}, rotation={self.rotation}, "
                f"intensity={self.intensity})")
