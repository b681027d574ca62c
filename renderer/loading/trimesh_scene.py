"""trimesh's geometry as our meshes: the converter every trimesh-read format shares (PLY, STL, OFF
and glTF geometry), and `scene_from_trimesh` for trimesh objects built in memory.

Nothing is merged, welded or reordered: a trimesh geometry becomes one `Mesh` with its vertices,
faces, UVs (trimesh's convention: (0, 0) is the bottom-left of the image; trimesh flips glTF's V
on load) and colours; vertex colours and face colours (8-bit sRGB in trimesh) are passed on in
linear colour, a face colour by giving each face corners of its own.
"""
from __future__ import annotations

import math

import numpy as np

from ..camera import Camera
from ..colorspace import srgb_to_linear
from ..scene import Material, Mesh, Scene
from .errors import SceneLoadError, one_line, warn
from .materials import default_material, trimesh_material
from .textures import TextureCache


class TrimeshConverter:
    """Shared by every format trimesh reads: trimesh geometry + material objects -> Mesh / Material."""

    def __init__(self, label: str, default: Material | None, trimesh_colors: bool = True,
                 textures: TextureCache | None = None):
        self.label = label
        # False for glTF, whose COLOR_0 is read exactly from its accessor (gltf_attributes)
        # rather than from trimesh's 8-bit copy
        self.trimesh_colors = trimesh_colors
        self.default = default
        self.textures = TextureCache() if textures is None else textures
        self._materials: dict = {}

    # materials ------------------------------------------------------------------------------

    def default_material(self) -> Material:
        if self.default is not None:
            return self.default
        mat = self._materials.get("__default__")
        if mat is None:
            mat = default_material()
            self._materials["__default__"] = mat
        return mat

    def material(self, tmat) -> Material:
        """The Material of a trimesh material object (None: the default material), one per object."""
        if tmat is None:
            return self.default_material()
        key = id(tmat)
        if key not in self._materials:
            mat = trimesh_material(tmat, self.textures, self.label) or self.default_material()
            self._materials[key] = (mat, tmat)  # tmat kept: its id stays unique
        return self._materials[key][0]

    # geometry -------------------------------------------------------------------------------

    def build(self, tscene, nodes, file_normals) -> Scene:
        """The Scene of trimesh scene `tscene`'s geometry `nodes`, each placed by its transform;
        `file_normals(geom)` says whether a geometry's ``vertex_normals`` are the file's (see
        `mesh`)."""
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
                mesh = self.mesh(geom, gname, file_normals=file_normals(geom))
                meshes[gname] = mesh
            self.place(scene, mesh, transform, node)
        self.finish(scene, skipped)
        return scene

    def place(self, scene: Scene, mesh: Mesh, transform, node) -> None:
        """scene.add(mesh, pose=transform), its error naming `node`."""
        try:
            scene.add(mesh, pose=np.array(transform, dtype=np.float64))
        except ValueError as exc:
            raise SceneLoadError(f"{self.label}: node {node!r}: {one_line(exc)}") from None

    def finish(self, scene: Scene, skipped: int) -> None:
        """Refuse a scene without triangles; warn of the `skipped` point and line geometries."""
        if scene.triangle_count == 0:
            what = f" ({skipped} point or line geometries only)" if skipped else ""
            raise SceneLoadError(f"{self.label}: no triangles found{what}")
        if skipped:
            warn(f"{self.label}: {skipped} point or line geometries skipped (triangles only)")

    def mesh(self, geom, gname: str, material: Material | None = None, *,
             file_normals: bool = False) -> Mesh:
        """The Mesh of trimesh geometry `geom` named `gname`, with `material` (None: the Material
        of its trimesh material object).

        `file_normals` says that ``geom.vertex_normals`` holds normals trimesh was given (by the
        file): only then are they passed on. trimesh computes ``vertex_normals`` on first use when
        it has none and keeps no public record of which it is, so the caller decides from the
        file itself (`renderer.loading.gltf`, `renderer.loading.geometry_files`); otherwise the
        renderer computes the normals, with its own `normal_weighting`."""
        vertices = np.asarray(geom.vertices, dtype=np.float64)
        normals = None
        if file_normals:
            n = np.asarray(geom.vertex_normals, dtype=np.float64)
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
        if material is None:
            material = self.material(tmat)
        if uvs is None and material.diffuse_texture is not None:
            warn(f"{self.label}: mesh {gname!r} has a textured material {material.name!r} "
                 "but no texture coordinates; the flat colour is used")
        faces = np.asarray(geom.faces)
        colors = None
        kind = getattr(visual, "kind", None) if self.trimesh_colors else None
        if kind == "vertex":
            colors = rgba8_to_linear(visual.vertex_colors, len(vertices))
        elif kind == "face":
            # a colour per face: each face gets corners of its own, so that colours do not blend
            face_colors = rgba8_to_linear(visual.face_colors, len(faces))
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
            raise SceneLoadError(f"{self.label}: mesh {gname!r}: {one_line(exc)}") from None


def rgba8_to_linear(rgba, n: int) -> np.ndarray | None:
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


def scene_from_trimesh(obj, *, source: str | None = None,
                       default_material: Material | None = None) -> Scene:
    """Build a Scene from a trimesh.Trimesh or trimesh.Scene (meshes with their node transforms,
    materials as in `load_scene`, and the trimesh scene's camera if it has one). `source` names
    the object in error messages. Each mesh's normals are its ``vertex_normals``: those it was
    built or loaded with, else the ones trimesh computes (trimesh cannot tell them apart)."""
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
    converter = TrimeshConverter(label, default_material)
    # An object made in memory has no file to ask whether its normals were given: it is taken
    # to have the normals trimesh gives it (those it was built or loaded with, else trimesh's
    # own), as pyrender's Mesh.from_trimesh takes them.
    scene = converter.build(obj_scene, obj_scene.graph.nodes_geometry, lambda geom: True)
    if isinstance(obj, trimesh.Scene) and getattr(obj, "has_camera", False):
        try:
            cam = obj.camera
            yfov = math.radians(float(cam.fov[1]))
            zfar = cam.z_far if cam.z_far and math.isfinite(cam.z_far) else None
            scene.cameras.append(Camera(np.asarray(obj.camera_transform, dtype=np.float64), yfov,
                                        float(cam.z_near), zfar, name=str(cam.name or "camera")))
        except (ValueError, TypeError, AttributeError) as exc:
            warn(f"{label}: camera skipped: {one_line(exc)}")
    return scene
