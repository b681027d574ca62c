"""The names of everything the kernels exchange: table columns, codes and the argument bundles.

Flatten (renderer/flatten.py) and the driver (renderer/render.py) build the bundles; the tile
kernel (renderer/kernels/tiles.py) reads them by name. Numba passes a namedtuple of arrays and
scalars as one argument and resolves its fields at compile time, so a bundle costs nothing at
run time.
"""
from __future__ import annotations

from collections import namedtuple

# Columns of the material table `materials` (q, MATERIAL_FIELDS) float32.
M_KA = 0  # ambient reflectance ka, 3 columns (r, g, b)
M_KD = 3  # diffuse reflectance kd
M_KS = 6  # specular reflectance ks
M_SHININESS = 9  # the Blinn-Phong exponent
M_EMISSION = 10  # emitted linear RGB, 3 columns, added to the shaded colour
M_UNLIT = 13  # 1: kd drawn as it is, without light (ka and ks are then 0)
M_DOUBLE_SIDED = 14  # 1: never culled, and lit on both sides (the normal turned to the viewer)
M_ALPHA = 15  # the alpha factor, times the alpha map and the vertex alpha (not read when opaque)
M_ALPHA_MODE = 16  # ALPHA_OPAQUE, ALPHA_MASK or ALPHA_BLEND
M_ALPHA_CUTOFF = 17  # mask: a sample is kept where its alpha is >= this
M_UV_SETS = 18  # the maps that read the second UV set (Geometry.uvs2): a sum of UV2_* bits
MATERIAL_FIELDS = 19

# Bits of M_UV_SETS.
UV2_OCCLUSION = 1
UV2_EMISSION = 2

# Alpha modes (glTF's alphaMode).
ALPHA_OPAQUE = 0  # alpha ignored
ALPHA_MASK = 1  # cut-outs: samples whose alpha is below the cutoff are not drawn
ALPHA_BLEND = 2  # drawn after the opaque surfaces, back to front, composited over them

# Columns of the per-material map tables: `map_tex` (q, MAP_TEXTURES) int32 and `map_scale`
# (q, MAP_TEXTURES) float32.
MAP_NORMAL = 0  # normal map texture index (-1: none) / its scale
MAP_BUMP = 1  # bump map texture index / its scale
MAP_REFLECTIVITY = 2  # map_scale only: how much of the environment a surface mirrors
MAP_EMISSION = 2  # map_tex only: the emission texture index (-1: none)
MAP_OCCLUSION = 3  # ambient occlusion texture index / its strength
MAP_ALPHA = 4  # map_tex only: the alpha map (the base colour texture's alpha channel, as grey)
MAP_TEXTURES = 5

# light_kind codes.
LIGHT_POINT = 0
LIGHT_DIRECTIONAL = 1
LIGHT_SPOT = 2  # a point light with glTF's smooth cone falloff

# Columns of the light table `light_vec` (L, LIGHT_FIELDS) float32.
LV_POSITION = 0  # 3 columns: a positional light's camera-relative position, or a directional
                 # light's unit vector towards the light
LV_DIRECTION = 3  # 3 columns: a spot light's unit axis, pointing away from it (zeros otherwise)
LV_CONE_SCALE = 6  # the cone falloff is clamp(cos(axis, -l) * scale + offset, 0, 1)²:
LV_CONE_OFFSET = 7  # scale 0 and offset 1 (every light but a spot) is no falloff at all
LIGHT_FIELDS = 8

# How a frame uses its environment map.
ENV_NONE = 0
ENV_BACKGROUND = 1  # seen behind the geometry only
ENV_REFLECTED = 2  # also mirrored by reflective materials

# What the clip stage makes of a triangle.
CLIP_DROPPED = 0  # outside the frustum, back-facing or edge-on
CLIP_INSIDE = 1  # inside every clipping plane: drawn as it is
CLIP_NEEDED = 2  # crosses a clipping plane: clipped into sub-triangles

# Shading frequencies.
SHADE_FLAT = 0
SHADE_GOURAUD = 1
SHADE_PHONG = 2

# Bits of the AOV set: the buffers written beside colour.
AOV_DEPTH = 1
AOV_NORMAL = 2
AOV_ID = 4
AOV_ALPHA = 8  # coverage: the share of a pixel's samples that some triangle covers

# The packed textures (renderer/kernels/texture_sample.py describes the layout).
WRAP_REPEAT = 0
WRAP_CLAMP = 1
WRAP_MIRROR = 2

FILTER_NEAREST = 0
FILTER_BILINEAR = 1
FILTER_BICUBIC = 2
FILTER_TRILINEAR = 3
FILTER_ANISOTROPIC = 4
FILTER_EWA = 5
FIRST_MIP_FILTER = FILTER_TRILINEAR  # filters from here on read the pyramid
FILTER_NAMES = ("nearest", "bilinear", "bicubic", "trilinear", "anisotropic", "ewa")  # by code

TI_FIRST = 0
TI_LEVELS = 1
TI_FULL_LEVELS = 2
TI_WRAP_S = 3
TI_WRAP_T = 4
TI_FILTER = 5
TEX_INFO_FIELDS = 6

TL_BIAS = 0
TL_MIN = 1
TL_MAX = 2

# The packed environment (renderer/kernels/environment_sample.py describes the layout).
ENV_LATLONG = 0
ENV_SPHEREMAP = 1
ENV_CUBE = 2

ENV_FILTER_NEAREST = 0
ENV_FILTER_BILINEAR = 1
ENV_FILTER_TRILINEAR = 2

EI_FORMAT = 0
EI_LEVELS = 1
ENV_INFO_FIELDS = 2

EP_COS = 0
EP_SIN = 1
EP_INTENSITY = 2
ENV_PARAM_FIELDS = 3

# --- bundles: the tile kernel's arguments -------------------------------------------------------

# From setup and binning: corners (k, 3, 2) int32 snapped fixed-point corners, bbox (k, 4) int32
# pixel bounds (x0, x1, y0, y1), planes (k, 4, 3) float64 (1/w, b1/w, b2/w, d/w as a x + b y + c,
# d the eye-space depth),
# sub_src (k,) int32 the source triangle of each sub-triangle, bins (b,) int32 sub-triangles
# listed tile by tile, tile_start (n_tiles + 1,) int64 where each tile's list starts,
# blend_start (n_tiles,) int64 where its blended sub-triangles start: those of ALPHA_BLEND
# materials come last in a tile's list, back to front (blend_start = tile_start[1:] when none).
Bins = namedtuple("Bins", "corners bbox planes sub_src bins tile_start blend_start")

# The frame's grid: width, height (samples), tile_size, tiles_x, n_workers (ints); footprint
# (float) scales the screen-space derivatives that choose mip levels; sample_offsets (S, 2)
# int64 coverage samples in sub-pixel units from the pixel centre (one row of zeros without MSAA).
Grid = namedtuple("Grid", "width height tile_size tiles_x n_workers footprint sample_offsets")

# Geometry in the precision of the frame (float32, or float64 for the reference): faces (m, 3)
# int32, rel_pos (n, 3) camera-relative positions, normals (n, 3), uvs (n, 2), face_normals
# (m, 3), face_material (m,) int32, tangents (n, 4) (xyz, handedness; (1, 4) when no map needs
# them), vertex_light (n, 6) / face_light (m, 6) light sums for Gouraud / flat ((1, 6) otherwise),
# colors (n, 4) float32 linear vertex RGBA ((1, 4) when no mesh has vertex colours), uvs2 (n, 2)
# float32 the second UV set ((1, 2) when no map reads one).
Geometry = namedtuple("Geometry", "faces rel_pos normals uvs face_normals face_material tangents "
                                  "vertex_light face_light colors uvs2")

# Materials: table (q, MATERIAL_FIELDS) float32, texture (q,) int32 diffuse texture (-1: none),
# map_tex (q, MAP_TEXTURES) int32 and map_scale (q, MAP_TEXTURES) float32 (the MAP_* columns).
Materials = namedtuple("Materials", "table texture map_tex map_scale")

# Textures, packed as renderer/kernels/texture_sample.py describes: texels (T, 3) float32,
# levels (L, 3) int64, info (t, TEX_INFO_FIELDS) int64, lod (t, 3) float64, max_aniso float.
Textures = namedtuple("Textures", "texels levels info lod max_aniso")

# The environment, packed as renderer/kernels/environment_sample.py describes, and camera
# (3, 3) float64 rows a, b, c (world space): the pixel at NDC (x, y) looks along x a + y b + c
# (renderer.camera.Camera.view_rays; a = b = 0 for an orthographic camera).
Environment = namedtuple("Environment", "texels levels info params camera")

# Lights (renderer/kernels/shade.py): vec (L, LIGHT_FIELDS) float32 (the LV_* columns), rgb (L, 3)
# float32, kind (L,) int32;
# ambient and background (3,) float32; eye (4,) float64, the eye in homogeneous shading-space
# coordinates that view vectors point to: (0, 0, 0, 1) for a perspective camera, (back axis, 0)
# for an orthographic one.
Lights = namedtuple("Lights", "vec rgb kind ambient background eye")

# Outputs: color (H, W, 3) in the frame's precision, depth (H, W) float32, normal (H, W, 3)
# float32, triangle_id (H, W) int32, alpha (H, W) float32 coverage (the AOVs a frame does not ask
# for may be 1-pixel stand-ins), hidden (n_workers,) int64 triangles skipped by hierarchical z.
Target = namedtuple("Target", "color depth normal triangle_id alpha hidden")

# Per-worker scratch of the tile kernel (renderer/kernels/tiles.py says what each holds), one
# row per worker, allocated and cleared by the driver (renderer/tile_scratch.py): allocating
# in compiled code cost a second of compiling NumPy's allocation routines on a cold cache.
WorkerScratch = namedtuple("WorkerScratch", "zbuf sid F xs mats tris scratch_i pass_sid pass_w "
                                            "pass_dx pass_dy bg_w pass_zbuf found hiz_far "
                                            "hiz_spanned opaque_z sample_color sample_alpha bits")
