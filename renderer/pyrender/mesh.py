"""pyrender's `Mesh`: a list of primitives, made by hand, from trimesh meshes
(`Mesh.from_trimesh`, with their vertex or face colours, UVs and materials) or from points
(`Mesh.from_points`, drawn as squares of the renderer's `point_size` pixels)."""
from __future__ import annotations

import copy

import numpy as np

from .constants import GLTF
from .material import MetallicRoughnessMaterial
from .primitive import Primitive

# pyrender's material for a trimesh without a visual of its own, and for coloured ones.
_GREY = (0.3, 0.3, 0.3, 1.0)


def _plastic(base) -> MetallicRoughnessMaterial:
    return MetallicRoughnessMaterial(alphaMode="BLEND", baseColorFactor=list(base),
                                     metallicFactor=0.2, roughnessFactor=0.8)


class Mesh:
    """primitives: a list of `Primitive`; name; weights (morph weights, kept, not used);
    is_visible (an invisible mesh is not drawn)."""

    def __init__(self, primitives, name=None, weights=None, is_visible=True):
        self.primitives = primitives
        self.name = name
        self.weights = weights
        self.is_visible = is_visible

    @property
    def name(self):
        return self._name

    @name.setter
    def name(self, value):
        self._name = None if value is None else str(value)

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) float64 min and max over the primitives (pyrender's `Primitive.bounds`)."""
        if not self.primitives:
            return np.array([[np.inf] * 3, [-np.inf] * 3])
        b = np.array([p.bounds for p in self.primitives])
        return np.array([b[:, 0].min(axis=0), b[:, 1].max(axis=0)])

    @property
    def centroid(self) -> np.ndarray:
        return np.mean(self.bounds, axis=0)

    @property
    def extents(self) -> np.ndarray:
        return np.diff(self.bounds, axis=0).reshape(-1)

    @property
    def scale(self) -> float:
        return float(np.linalg.norm(self.extents))

    @property
    def is_transparent(self) -> bool:
        return any(p.is_transparent for p in self.primitives)

    @staticmethod
    def from_points(points, colors=None, normals=None, is_visible=True, poses=None) -> "Mesh":
        """A point cloud: points (n, 3), colors (n, 3|4) or one colour, normals (n, 3) or None
        (lit as if facing the camera, as pyrender does), poses (k, 4, 4) instances. Each point
        is drawn as a square of `OffscreenRenderer.point_size` pixels facing the camera."""
        primitive = Primitive(positions=points, normals=normals, color_0=colors,
                              mode=GLTF.POINTS, poses=poses)
        return Mesh(primitives=[primitive], is_visible=is_visible)

    @staticmethod
    def from_trimesh(mesh, material=None, is_visible=True, poses=None, wireframe=False,
                     smooth=True) -> "Mesh":
        """A Mesh with one primitive per trimesh.Trimesh in `mesh` (one mesh or a list).

        smooth: True shares vertices and uses trimesh's vertex normals; False gives every face
        its own three vertices with its face normal (flat facets, and the only way to show face
        colours, so face colours with smooth=True are a ValueError). material: a pyrender
        `Material` for every primitive (copied), else each mesh's own: vertex or face colours
        (codes / 255, multiplying a white plastic), its texture and PBR or OBJ material, or grey
        plastic. poses: (k, 4, 4) instance poses."""
        import trimesh

        if isinstance(mesh, (list, tuple, set, np.ndarray)):
            meshes = list(mesh)
        elif isinstance(mesh, trimesh.Trimesh):
            meshes = [mesh]
        else:
            raise TypeError(f"Expected a Trimesh or a list, got a {type(mesh)}")
        primitives = []
        for m in meshes:
            if smooth:
                positions, normals, indices = m.vertices.copy(), m.vertex_normals.copy(), m.faces.copy()
            else:
                positions = m.vertices[m.faces].reshape(-1, 3)
                normals = np.repeat(m.face_normals, 3, axis=0)
                indices = None
            colors, uvs, own = _trimesh_visual(m, smooth, material)
            chosen = copy.deepcopy(material) if material is not None else own
            if chosen is None:
                chosen = _plastic(_GREY)
            chosen.wireframe = wireframe
            primitives.append(Primitive(positions=positions, normals=normals, texcoord_0=uvs,
                                        color_0=colors, indices=indices, material=chosen,
                                        mode=GLTF.TRIANGLES, poses=poses))
        return Mesh(primitives=primitives, is_visible=is_visible)


def _per_corner(values, faces, smooth: bool):
    """Per-vertex `values` as they are (smooth) or expanded to every face corner (flat)."""
    return values if smooth else values[faces].reshape(3 * len(faces), values.shape[1])


def _trimesh_visual(m, smooth: bool, material):
    """(colors or None, uvs or None, material or None) from a trimesh's visual, by pyrender's
    rules: colours only when no material is given; UVs whenever the visual is textured."""
    import trimesh

    visual = m.visual
    colors = uvs = own = None
    if not visual.defined:
        return None, None, None
    if material is None and visual.kind == "vertex":
        colors = _per_corner(visual.vertex_colors.copy(), m.faces, smooth)
        own = _plastic((1.0, 1.0, 1.0, 1.0))
    elif material is None and visual.kind == "face":
        if smooth:
            raise ValueError("Cannot use face colors with a smooth mesh")
        colors = np.repeat(visual.face_colors, 3, axis=0)
        own = _plastic((1.0, 1.0, 1.0, 1.0))
    if visual.kind == "texture":
        if visual.uv is not None:
            uvs = _per_corner(np.asarray(visual.uv).copy(), m.faces, smooth)
        if material is None:
            own = _material_from_trimesh(visual.material, trimesh)
    return colors, uvs, own


def _material_from_trimesh(mat, trimesh):
    """A pyrender material for a trimesh PBRMaterial or SimpleMaterial (OBJ): the PBR factors
    and textures as they are; an OBJ's Kd and map_Kd as the base colour, its Ns as roughness
    (2 / (Ns + 2))^(1/4), pyrender's inverse of the Blinn-Phong exponent."""
    if isinstance(mat, trimesh.visual.material.PBRMaterial):
        return MetallicRoughnessMaterial(
            normalTexture=mat.normalTexture, occlusionTexture=mat.occlusionTexture,
            emissiveTexture=mat.emissiveTexture, emissiveFactor=mat.emissiveFactor,
            alphaMode="BLEND", baseColorFactor=mat.baseColorFactor,
            baseColorTexture=mat.baseColorTexture, metallicFactor=mat.metallicFactor,
            roughnessFactor=mat.roughnessFactor, metallicRoughnessTexture=mat.metallicRoughnessTexture,
            doubleSided=bool(mat.doubleSided) if mat.doubleSided is not None else False,
            alphaCutoff=mat.alphaCutoff)
    if isinstance(mat, trimesh.visual.material.SimpleMaterial):
        gloss = mat.kwargs.get("Ns", 1.0) if getattr(mat, "kwargs", None) else 1.0
        if isinstance(gloss, (list, tuple, np.ndarray)):
            gloss = float(np.asarray(gloss).reshape(-1)[0])
        roughness = (2.0 / (float(gloss) + 2.0)) ** 0.25
        return MetallicRoughnessMaterial(alphaMode="BLEND", roughnessFactor=roughness,
                                         baseColorFactor=mat.diffuse, baseColorTexture=mat.image)
    if isinstance(mat, MetallicRoughnessMaterial):
        return mat
    return None
