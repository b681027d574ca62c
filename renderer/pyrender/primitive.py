"""pyrender's `Primitive`: one draw call's vertex arrays (positions, normals, texture
coordinates, colours, indices), its material, its glTF mode and optional instance poses."""
from __future__ import annotations

import numpy as np

from .constants import GLTF
from .material import Material, MetallicRoughnessMaterial
from .utils import format_color_array


def _float32(value, name: str, shape=None):
    if value is None:
        return None
    value = np.ascontiguousarray(np.asanyarray(value, dtype=np.float32))
    if shape is not None and value.shape != shape:
        raise ValueError(f"Incorrect {name} shape")
    return value


class Primitive:
    """positions (n, 3) float32; normals (n, 3); tangents (n, 4); texcoord_0 and texcoord_1
    (n, 2) (extra columns of texcoord_0 dropped); color_0 (n, 4) float32 (integer codes / 255,
    RGB padded with alpha 1); indices (m, 3) vertex indices, or None for consecutive vertices;
    material (a `Material`, default `MetallicRoughnessMaterial()`); mode a `GLTF` primitive mode
    (TRIANGLES when None); poses (k, 4, 4) instance transforms or None."""

    def __init__(self, positions, normals=None, tangents=None, texcoord_0=None, texcoord_1=None,
                 color_0=None, joints_0=None, weights_0=None, indices=None, material=None,
                 mode=None, targets=None, poses=None):
        self.positions = positions
        self.normals = normals
        self.tangents = tangents
        self.texcoord_0 = texcoord_0
        self.texcoord_1 = texcoord_1
        self.color_0 = color_0
        self.joints_0 = joints_0
        self.weights_0 = weights_0
        self.indices = indices
        self.material = material
        self.mode = GLTF.TRIANGLES if mode is None else mode
        self.targets = targets
        self.poses = poses

    @property
    def positions(self) -> np.ndarray:
        return self._positions

    @positions.setter
    def positions(self, value):
        self._positions = _float32(value, "positions")

    @property
    def normals(self):
        return self._normals

    @normals.setter
    def normals(self, value):
        self._normals = _float32(value, "normals", self.positions.shape)

    @property
    def tangents(self):
        return self._tangents

    @tangents.setter
    def tangents(self, value):
        self._tangents = _float32(value, "tangent", (self.positions.shape[0], 4))

    def _texcoords(self, value, exact: bool):
        value = _float32(value, "texture coordinate")
        if value is None:
            return None
        n = self.positions.shape[0]
        if value.ndim != 2 or value.shape[0] != n or value.shape[1] < 2 or (exact and value.shape[1] != 2):
            raise ValueError("Incorrect texture coordinate shape")
        return np.ascontiguousarray(value[:, :2])

    @property
    def texcoord_0(self):
        return self._texcoord_0

    @texcoord_0.setter
    def texcoord_0(self, value):
        self._texcoord_0 = self._texcoords(value, exact=False)

    @property
    def texcoord_1(self):
        return self._texcoord_1

    @texcoord_1.setter
    def texcoord_1(self, value):
        self._texcoord_1 = self._texcoords(value, exact=True)

    @property
    def color_0(self):
        return self._color_0

    @color_0.setter
    def color_0(self, value):
        self._color_0 = (None if value is None else
                         np.ascontiguousarray(format_color_array(value, (len(self.positions), 4))))

    @property
    def indices(self):
        return self._indices

    @indices.setter
    def indices(self, value):
        # pyrender keeps indices as float32 too (it uploads them as uint32); exact below 2^24.
        self._indices = _float32(value, "indices")

    @property
    def material(self) -> Material:
        return self._material

    @material.setter
    def material(self, value):
        if value is None:
            value = MetallicRoughnessMaterial()
        elif not isinstance(value, Material):
            raise TypeError("Object material must be of type Material")
        self._material = value

    @property
    def mode(self) -> int:
        return self._mode

    @mode.setter
    def mode(self, value):
        value = int(value)
        if value < GLTF.POINTS or value > GLTF.TRIANGLE_FAN:
            raise ValueError("Invalid mode")
        self._mode = value

    @property
    def poses(self):
        return self._poses

    @poses.setter
    def poses(self, value):
        if value is not None:
            value = _float32(value, "poses")
            if value.ndim == 2:
                value = value[None]
            if value.ndim != 3 or value.shape[1:] != (4, 4):
                raise ValueError(f"Pose matrices must be of shape (n,4,4), got {value.shape}")
        self._poses = value

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) min and max of the positions, shifted by the range of the instance
        translations (pyrender's rule: the instances' rotations are not applied)."""
        if self.positions.size == 0:
            return np.zeros((2, 3))
        bounds = np.array([self.positions.min(axis=0), self.positions.max(axis=0)], np.float64)
        if self.poses is not None:
            t = self.poses[:, :3, 3]
            bounds += np.array([t.min(axis=0), t.max(axis=0)])
        return bounds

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
        if self.material.is_transparent:
            return True
        return self.color_0 is not None and bool(np.any(self.color_0[:, 3] != 1.0))

    def delete(self):
        """pyrender frees the GL buffers here; the facade holds none."""
