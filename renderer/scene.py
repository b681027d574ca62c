"""The scene layer: meshes, materials, lights and the scene that holds them.

These are plain Python objects that validate their input once; `renderer.flatten` turns them
into the flat arrays the kernels read.
"""
from __future__ import annotations

import math

import numpy as np

from .texture import Texture


def _rgb(value, name: str) -> np.ndarray:
    """Return `value` as a finite (3,) float64 RGB triple, or raise ValueError naming `name`."""
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.size == 1:
        arr = np.repeat(arr, 3)
    if arr.size != 3 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be three finite numbers, got {value!r}")
    return arr


def _vec3(value, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.size != 3 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be three finite numbers, got {value!r}")
    return arr


def _pose(pose, name: str = "pose") -> np.ndarray:
    if pose is None:
        return np.eye(4)
    arr = np.asarray(pose, dtype=np.float64)
    if arr.shape != (4, 4) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite 4x4 matrix")
    return arr


ALPHA_MODES = ("opaque", "mask", "blend")  # by code: kernels.layout ALPHA_OPAQUE, _MASK, _BLEND


class Material:
    """Blinn-Phong coefficients (docs/conventions.md#blinn-phong-shading): ka, kd, ks as linear
    RGB, shininess p.

    `diffuse_texture` (a `Texture`) multiplies kd where the mesh has UVs. Surface detail, applied
    in Phong shading where the mesh has UVs: `normal_texture` (a tangent-space normal map, read
    as linear data, n = 2 c - 1 with x and y scaled by `normal_scale`, as glTF's normalTexture),
    `bump_texture` (a height map, its first channel, turned into a normal as the lecture notes
    do with c1 = c2 = `bump_scale`), `displacement_texture` with `displacement_scale` (real
    geometry moved along the normal by the map's value times the scale, in model units; None,
    the default, for 0.5 % of each mesh's bounding-box diagonal, see
    `renderer.displacement.displacement_scale`) and `reflectivity` (the weight of the mirror
    reflection of the scene's environment).

    `emission` (linear RGB, times `emission_texture` where the mesh has UVs) is added to the
    shaded colour, lit or not (glTF's emissive). `unlit` draws kd (times the diffuse texture and
    the vertex colours) as it is, without ambient, diffuse or specular light (KHR_materials_unlit).
    `double_sided` (glTF's doubleSided): never culled, and lit on both sides: the back of a
    triangle is shaded with its normals reversed. A single-sided material (the default) is
    culled when back-facing under cull="back", and its back is lit with the front's normals.
    `occlusion_texture` (glTF's occlusionTexture: its first channel, read as linear data, where
    the mesh has UVs) scales the ambient term ka Ia by 1 + `occlusion_strength` (ao - 1).
    `occlusion_uv_set` and `emission_uv_set` (0 or 1) choose the mesh's UV set those two maps
    read: `uvs`, or `uvs2` (every other map reads `uvs`).

    Alpha (glTF's alphaMode): a surface's alpha is `alpha` times its alpha map (where the mesh
    has UVs) times the vertex alpha (where the mesh has colours). The alpha map is
    `alpha_texture` (its alpha channel, or its first channel when it has none: OBJ's map_d),
    else the diffuse texture's alpha channel, where it has one. `alpha_mode` "opaque" (the default) ignores it; "mask" draws only the samples
    whose alpha is at least `alpha_cutoff` (cut-outs, antialiased per sample under MSAA and
    SSAA); "blend" draws the surface after the opaque ones, back to front, composited over
    what lies behind it and not writing depth (docs/conventions.md#alpha).
    """

    def __init__(self, ambient=(0.1, 0.1, 0.1), diffuse=(0.8, 0.8, 0.8), specular=(0.3, 0.3, 0.3),
                 shininess=32.0, diffuse_texture: Texture | None = None, name: str = "",
                 bump_texture: Texture | None = None, bump_scale: float = 1.0,
                 normal_texture: Texture | None = None, normal_scale: float = 1.0,
                 displacement_texture: Texture | None = None, displacement_scale: float | None = None,
                 reflectivity: float = 0.0, emission=(0.0, 0.0, 0.0),
                 emission_texture: Texture | None = None, unlit: bool = False,
                 double_sided: bool = False, occlusion_texture: Texture | None = None,
                 occlusion_strength: float = 1.0, alpha: float = 1.0, alpha_mode: str = "opaque",
                 alpha_cutoff: float = 0.5, alpha_texture: Texture | None = None,
                 occlusion_uv_set: int = 0, emission_uv_set: int = 0):
        self.ambient = _rgb(ambient, "ambient")
        self.diffuse = _rgb(diffuse, "diffuse")
        self.specular = _rgb(specular, "specular")
        shininess = float(shininess)
        if not np.isfinite(shininess) or shininess < 0:
            raise ValueError(f"shininess must be a finite number >= 0, got {shininess!r}")
        self.shininess = shininess
        for field, tex in (("diffuse_texture", diffuse_texture), ("bump_texture", bump_texture),
                           ("normal_texture", normal_texture),
                           ("displacement_texture", displacement_texture),
                           ("emission_texture", emission_texture),
                           ("occlusion_texture", occlusion_texture),
                           ("alpha_texture", alpha_texture)):
            if tex is not None and not isinstance(tex, Texture):
                raise TypeError(f"{field} must be a renderer.Texture")
        self.diffuse_texture = diffuse_texture
        self.bump_texture = bump_texture
        self.normal_texture = normal_texture
        self.displacement_texture = displacement_texture
        self.emission = _rgb(emission, "emission")
        self.emission_texture = emission_texture
        self.occlusion_texture = occlusion_texture
        self.alpha_texture = alpha_texture
        self.occlusion_strength = _finite(occlusion_strength, "occlusion_strength")
        if not 0.0 <= self.occlusion_strength <= 1.0:
            raise ValueError(f"occlusion_strength must lie in [0, 1], got {occlusion_strength!r}")
        if not isinstance(unlit, (bool, np.bool_)):
            raise TypeError(f"unlit must be True or False, got {unlit!r}")
        self.unlit = bool(unlit)
        if not isinstance(double_sided, (bool, np.bool_)):
            raise TypeError(f"double_sided must be True or False, got {double_sided!r}")
        self.double_sided = bool(double_sided)
        for field, value in (("occlusion_uv_set", occlusion_uv_set), ("emission_uv_set", emission_uv_set)):
            if value not in (0, 1) or isinstance(value, bool):
                raise ValueError(f"{field} must be 0 or 1, got {value!r}")
        self.occlusion_uv_set = int(occlusion_uv_set)
        self.emission_uv_set = int(emission_uv_set)
        self.alpha = _finite(alpha, "alpha")
        if not 0.0 <= self.alpha <= 1.0:
            raise ValueError(f"alpha must lie in [0, 1], got {alpha!r}")
        if alpha_mode not in ALPHA_MODES:
            raise ValueError(f"alpha_mode must be one of {', '.join(ALPHA_MODES)}, got {alpha_mode!r}")
        self.alpha_mode = alpha_mode
        self.alpha_cutoff = _finite(alpha_cutoff, "alpha_cutoff")
        if not self.alpha_cutoff >= 0.0:  # above 1, a mask draws nothing
            raise ValueError(f"alpha_cutoff must be a number >= 0, got {alpha_cutoff!r}")
        self.bump_scale = _finite(bump_scale, "bump_scale")
        self.normal_scale = _finite(normal_scale, "normal_scale")
        self.displacement_scale = (None if displacement_scale is None
                                   else _finite(displacement_scale, "displacement_scale"))
        self.reflectivity = _finite(reflectivity, "reflectivity")
        if not 0.0 <= self.reflectivity <= 1.0:
            raise ValueError(f"reflectivity must lie in [0, 1], got {reflectivity!r}")
        self.name = name

    def __repr__(self):
        extras = ""
        for field in ("diffuse_texture", "bump_texture", "normal_texture", "displacement_texture",
                      "emission_texture", "occlusion_texture", "alpha_texture"):
            tex = getattr(self, field)
            if tex is not None:
                extras += f", {field}={tex!r}"
        if self.reflectivity:
            extras += f", reflectivity={self.reflectivity:g}"
        if self.emission.any():
            extras += f", emission={self.emission.tolist()}"
        if self.unlit:
            extras += ", unlit"
        if self.double_sided:
            extras += ", double-sided"
        if self.alpha_mode != "opaque":
            extras += f", alpha={self.alpha:g} {self.alpha_mode}"
            if self.alpha_mode == "mask":
                extras += f" cutoff={self.alpha_cutoff:g}"
        return (f"Material({self.name!r}, ka={self.ambient.tolist()}, kd={self.diffuse.tolist()}, "
                f"ks={self.specular.tolist()}, p={self.shininess:g}{extras})")


def _per_vertex(values, n: int, columns: int, name: str) -> np.ndarray:
    """(n, columns) float64 copy of a per-vertex attribute, checked for shape and finiteness."""
    a = np.array(values, dtype=np.float64)
    if a.shape != (n, columns):
        raise ValueError(f"{name} must have shape ({n}, {columns}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contain NaN or Inf")
    return a


def vertex_colors(values, n: int) -> np.ndarray:
    """(n, 4) float64 linear RGBA from (n, 3) or (n, 4) per-vertex colours (alpha 1 where only
    RGB is given), checked for shape and finiteness."""
    a = np.array(values, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] != n or a.shape[1] not in (3, 4):
        raise ValueError(f"colors must have shape ({n}, 3) or ({n}, 4), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("colors contain NaN or Inf")
    if a.shape[1] == 3:
        a = np.concatenate([a, np.ones((n, 1))], axis=1)
    return a


def _finite(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) or not np.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


class Mesh:
    """A triangle mesh in model space.

    vertices (n, 3) float (kept as float64), faces (m, 3) int indexing vertices (kept as
    int32), optional normals (n, 3) and uvs (n, 2) (trimesh's convention: (0, 0) is the bottom-left of the texture), and optional
    tangents (n, 4): unit tangent xyz and handedness w = +-1, bitangent = cross(normal, tangent) w
    (glTF's TANGENT); generated from the UVs when a normal or bump map needs them.
    Optional colors (n, 3) or (n, 4): per-vertex linear RGB(A), kept as (n, 4) float64 (alpha 1
    where not given). They multiply the material's diffuse colour kd (and its texture), as glTF's
    COLOR_0 does, interpolated perspective-correct across each triangle at every shading frequency.
    Missing normals are computed at render time from the world-space faces with `normal_weighting`
    ("uniform" as the lecture notes, "area" or "angle").
    Optional uvs2 (n, 2): a second UV set, which a material's occlusion or emission texture reads
    when its `occlusion_uv_set` / `emission_uv_set` is 1 (glTF's TEXCOORD_1 for baked occlusion).
    """

    def __init__(self, vertices, faces, normals=None, uvs=None, material: Material | None = None,
                 name: str = "", normal_weighting: str = "uniform", tangents=None, colors=None,
                 uvs2=None):
        v = np.array(vertices, dtype=np.float64)
        if v.ndim != 2 or v.shape[1] != 3:
            raise ValueError(f"vertices must have shape (n, 3), got {v.shape}")
        if not np.all(np.isfinite(v)):
            bad = int(np.argwhere(~np.isfinite(v).all(axis=1))[0, 0])
            raise ValueError(f"vertex {bad} has a NaN or Inf coordinate")
        f = np.asarray(faces)
        if f.size == 0:
            f = f.reshape(0, 3)
        if f.ndim != 2 or f.shape[1] != 3:
            raise ValueError(f"faces must have shape (m, 3), got {f.shape}")
        if not np.issubdtype(f.dtype, np.integer):
            if not np.all(np.isfinite(f)) or np.any(f != np.round(f)):
                raise ValueError("faces must hold integer vertex indices")
        if f.size and (f.min() < 0 or f.max() >= len(v)):
            raise ValueError(f"face index out of range: indices must lie in [0, {len(v)}), "
                             f"found {int(f.min())}..{int(f.max())}")
        # int32, as the kernels index: a 330k-triangle mesh then holds 4 MB of indices, not 8,
        # and a frame of one mesh reads them without a copy.
        f = f.astype(np.int32)
        self.vertices = v
        self.faces = f
        self.normals = None
        if normals is not None:
            n = np.array(normals, dtype=np.float64)
            if n.shape != v.shape:
                raise ValueError(f"normals must have shape {v.shape}, got {n.shape}")
            # Non-finite normals are data errors in the file; zero them so that the renderer falls
            # back to the face normal there instead of spreading NaN.
            n = np.where(np.isfinite(n), n, 0.0)
            self.normals = n
        self.uvs = None if uvs is None else _per_vertex(uvs, len(v), 2, "uvs")
        self.uvs2 = None if uvs2 is None else _per_vertex(uvs2, len(v), 2, "uvs2")
        if material is not None and not isinstance(material, Material):
            raise TypeError("material must be a renderer.Material")
        self.material = material if material is not None else Material()
        if normal_weighting not in ("uniform", "area", "angle"):
            raise ValueError("normal_weighting must be 'uniform', 'area' or 'angle'")
        self.normal_weighting = normal_weighting
        self.name = name
        self.tangents = None if tangents is None else _per_vertex(tangents, len(v), 4, "tangents")
        self.colors = None if colors is None else vertex_colors(colors, len(v))
        # The renderer caches world-space geometry per mesh, so the arrays are frozen.
        for arr in (self.vertices, self.faces, self.normals, self.uvs, self.tangents, self.colors,
                    self.uvs2):
            if arr is not None:
                arr.setflags(write=False)

    def __repr__(self):
        return f"Mesh({self.name!r}, {len(self.vertices)} vertices, {len(self.faces)} triangles)"


class PointLight:
    """A point light at `position` with RGB `intensity` I; it falls off as I / r²."""

    def __init__(self, position=(0.0, 0.0, 0.0), intensity=(1.0, 1.0, 1.0)):
        self.position = _vec3(position, "light position")
        self.intensity = _rgb(intensity, "light intensity")

    def __repr__(self):
        return f"PointLight(position={self.position.tolist()}, intensity={self.intensity.tolist()})"


class DirectionalLight:
    """A light at infinity whose rays travel along `direction`; no falloff."""

    def __init__(self, direction=(0.0, 0.0, -1.0), intensity=(1.0, 1.0, 1.0)):
        d = _vec3(direction, "light direction")
        norm = np.linalg.norm(d)
        if norm == 0:
            raise ValueError("light direction must not be zero")
        self.direction = d / norm
        self.intensity = _rgb(intensity, "light intensity")

    def __repr__(self):
        return (f"DirectionalLight(direction={self.direction.tolist()}, "
                f"intensity={self.intensity.tolist()})")


class SpotLight:
    """A point light at `position` shining along `direction` in a cone: full intensity within
    `inner_cone`, none beyond `outer_cone` (half-angles from the axis, radians,
    0 <= inner < outer <= pi / 2), and glTF's smooth falloff between (docs/conventions.md)."""

    def __init__(self, position=(0.0, 0.0, 0.0), direction=(0.0, 0.0, -1.0), intensity=(1.0, 1.0, 1.0),
                 inner_cone: float = 0.0, outer_cone: float = math.pi / 4.0):
        self.position = _vec3(position, "light position")
        d = _vec3(direction, "light direction")
        norm = np.linalg.norm(d)
        if norm == 0:
            raise ValueError("light direction must not be zero")
        self.direction = d / norm
        self.intensity = _rgb(intensity, "light intensity")
        inner = _finite(inner_cone, "inner_cone")
        outer = _finite(outer_cone, "outer_cone")
        if not 0.0 <= inner < outer <= math.pi / 2.0:
            raise ValueError(f"spot cones must satisfy 0 <= inner_cone < outer_cone <= pi/2, "
                             f"got {inner!r} and {outer!r}")
        self.inner_cone, self.outer_cone = inner, outer

    def cone(self) -> tuple[float, float]:
        """(scale, offset) of the falloff clamp(cos(axis, -l) scale + offset, 0, 1)², as glTF's
        KHR_lights_punctual computes them."""
        scale = 1.0 / max(1e-3, math.cos(self.inner_cone) - math.cos(self.outer_cone))
        return scale, -math.cos(self.outer_cone) * scale

    def __repr__(self):
        return (f"SpotLight(position={self.position.tolist()}, direction={self.direction.tolist()}, "
                f"intensity={self.intensity.tolist()}, inner_cone={self.inner_cone:g}, "
                f"outer_cone={self.outer_cone:g})")


class Scene:
    """Meshes placed by 4x4 model-to-world poses, lights, cameras, ambient intensity Ia and a background colour.

    `scene.meshes` is a list of (Mesh, (4, 4) float64 pose): the mesh instances, numbered in
    that order (`Frame.instance_id`), as their triangles are (`Frame.triangle_id`).
    `scene.labels[i]` is the user's integer label of instance i (`Frame.label`; 0 where not given).
    """

    def __init__(self, ambient=(0.0, 0.0, 0.0), background=(0.0, 0.0, 0.0)):
        self.ambient = ambient
        self.background = background
        self.meshes: list[tuple[Mesh, np.ndarray]] = []
        self.labels: list[int] = []  # per instance of self.meshes; missing entries count as 0
        self.lights: list[PointLight | DirectionalLight | SpotLight] = []
        self.cameras: list = []
        # An rd.Environment: the background where nothing is drawn, and what reflective
        # materials (Material.reflectivity) mirror.
        self.environment = None

    # Checked on every assignment (scene.ambient = (0.1, 0.1, 0.1), as in the constructor) and
    # kept as a (3,) float64 array.
    ambient = property(lambda self: self._ambient,
                       lambda self, value: setattr(self, "_ambient", _rgb(value, "ambient")))
    background = property(lambda self: self._background,
                          lambda self, value: setattr(self, "_background", _rgb(value, "background")))

    def add(self, obj, pose=None, label: int = 0):
        """Add a Mesh, PointLight, DirectionalLight, SpotLight or Camera; `pose` (4, 4) places it in
        the world.
        `label` (meshes only): an integer in [0, 65535] that the "label" AOV shows on the
        instance's pixels (0 is also the background's)."""
        from .camera import Camera

        pose = _pose(pose)
        if label != 0 and not isinstance(obj, Mesh):
            raise TypeError("label applies to meshes only")
        if isinstance(obj, Mesh):
            if isinstance(label, bool) or not isinstance(label, (int, np.integer)) or not 0 <= label <= 65535:
                raise ValueError(f"label must be an integer in [0, 65535], got {label!r}")
            self.labels.extend([0] * (len(self.meshes) - len(self.labels)))
            self.meshes.append((obj, pose))
            self.labels.append(int(label))
        elif isinstance(obj, PointLight):
            pos = pose @ np.append(obj.position, 1.0)
            self.lights.append(PointLight(pos[:3] / pos[3], obj.intensity))
        elif isinstance(obj, DirectionalLight):
            self.lights.append(DirectionalLight(pose[:3, :3] @ obj.direction, obj.intensity))
        elif isinstance(obj, SpotLight):
            pos = pose @ np.append(obj.position, 1.0)
            self.lights.append(SpotLight(pos[:3] / pos[3], pose[:3, :3] @ obj.direction, obj.intensity,
                                         obj.inner_cone, obj.outer_cone))
        elif isinstance(obj, Camera):
            self.cameras.append(obj.transformed(pose))
        else:
            raise TypeError(f"cannot add {type(obj).__name__} to a Scene")
        return obj

    @property
    def triangle_count(self) -> int:
        return sum(len(m.faces) for m, _ in self.meshes)

    @property
    def vertex_count(self) -> int:
        return sum(len(m.vertices) for m, _ in self.meshes)

    def bounds(self) -> np.ndarray:
        """World-space axis-aligned bounds of the vertices that faces use, (2, 3) float64; zeros when empty."""
        lo = np.full(3, np.inf)
        hi = np.full(3, -np.inf)
        for mesh, pose in self.meshes:
            if len(mesh.faces) == 0:
                continue
            used = mesh.vertices[np.unique(mesh.faces)]
            world = used @ pose[:3, :3].T + pose[:3, 3]
            lo = np.minimum(lo, world.min(axis=0))
            hi = np.maximum(hi, world.max(axis=0))
        if not np.all(np.isfinite(lo)):
            return np.zeros((2, 3))
        return np.stack([lo, hi])

    @classmethod
    def load(cls, path, **kwargs) -> "Scene":
        """Load an OBJ (with MTL), glTF or GLB file through trimesh; see `renderer.loading`."""
        from .loading import load_scene

        return load_scene(path, **kwargs)

    @classmethod
    def from_trimesh(cls, obj, **kwargs) -> "Scene":
        """Build a Scene from a trimesh.Trimesh or trimesh.Scene."""
        from .loading import scene_from_trimesh

        return scene_from_trimesh(obj, **kwargs)

    def __repr__(self):
        return (f"Scene({len(self.meshes)} meshes, {self.triangle_count} triangles, "
                f"{len(self.lights)} lights, {len(self.cameras)} cameras)")
