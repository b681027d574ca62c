"""pyrender's `Node`: a scene-graph node holding at most one mesh, camera and light, a local
transform (`matrix`, or `translation`, `rotation` as an xyzw quaternion and `scale`) and a list
of children."""
from __future__ import annotations

import numpy as np

from .camera import Camera
from .light import Light
from .mesh import Mesh


def quaternion_matrix(q) -> np.ndarray:
    """(3, 3) rotation of the unit quaternion q = (x, y, z, w)."""
    x, y, z, w = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def matrix_quaternion(r) -> np.ndarray:
    """The unit quaternion (x, y, z, w), w >= 0, of the (3, 3) rotation r: the eigenvector of
    the largest eigenvalue of Bar-Itzhack's symmetric matrix, robust to a slightly
    non-orthogonal r (the same rule as trimesh.transformations.quaternion_from_matrix)."""
    m = np.asarray(r, dtype=np.float64)
    k = np.array([
        [m[0, 0] - m[1, 1] - m[2, 2], 0.0, 0.0, 0.0],
        [m[0, 1] + m[1, 0], m[1, 1] - m[0, 0] - m[2, 2], 0.0, 0.0],
        [m[0, 2] + m[2, 0], m[1, 2] + m[2, 1], m[2, 2] - m[0, 0] - m[1, 1], 0.0],
        [m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1], m[0, 0] + m[1, 1] + m[2, 2]],
    ]) / 3.0
    values, vectors = np.linalg.eigh(k)  # k's lower triangle is read
    q = vectors[:, np.argmax(values)]    # (x, y, z, w)
    return -q if q[3] < 0 else q


def compose(translation, rotation, scale) -> np.ndarray:
    """(4, 4) float64 T R S from translation (3,), rotation xyzw (4,) and scale (3,)."""
    m = np.eye(4)
    m[:3, :3] = quaternion_matrix(rotation) * np.asarray(scale, dtype=np.float64)
    m[:3, 3] = translation
    return m


def decompose(m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(translation (3,), rotation xyzw (4,), scale (3,)) of a (4, 4) T R S matrix: the scale is
    the length of each column of the 3 x 3 part, the rotation that of the normalised columns."""
    m = np.asarray(m, dtype=np.float64)
    scale = np.linalg.norm(m[:3, :3], axis=0)
    rotation = matrix_quaternion(m[:3, :3] / np.where(scale == 0, 1.0, scale))
    return m[:3, 3].copy(), rotation, scale


class Node:
    """name; camera, mesh, light (at most one of each, type-checked); children: a list of
    Nodes; skin and weights (kept, unused). The local transform is `matrix` ((4, 4), its last
    row (0, 0, 0, 1)), or translation (3,), rotation (4,) xyzw unit quaternion, scale (3,);
    setting one updates the other."""

    def __init__(self, name=None, camera=None, children=None, skin=None, matrix=None, mesh=None,
                 rotation=None, scale=None, translation=None, weights=None, light=None):
        self._trs = None
        self._matrix = np.eye(4)
        if matrix is None:
            self._trs = [np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.ones(3)]
            self._matrix = None
            self.rotation = [0.0, 0.0, 0.0, 1.0] if rotation is None else rotation
            self.translation = np.zeros(3) if translation is None else translation
            self.scale = np.ones(3) if scale is None else scale
        else:
            self.matrix = matrix
        self.name = name
        self.camera = camera
        self.children = [] if children is None else children
        self.skin = skin
        self.mesh = mesh
        self.weights = weights
        self.light = light

    @property
    def name(self):
        return self._name

    @name.setter
    def name(self, value):
        self._name = None if value is None else str(value)

    def _typed(attr, kind, label):
        def get(self):
            return getattr(self, attr)

        def set_(self, value):
            if value is not None and not isinstance(value, kind):
                raise TypeError(f"Value must be a {label}")
            setattr(self, attr, value)
        return property(get, set_)

    camera = _typed("_camera", Camera, "camera")
    mesh = _typed("_mesh", Mesh, "mesh")
    light = _typed("_light", Light, "light")
    del _typed

    def _parts(self) -> list:
        # translation, rotation, scale: decomposed lazily after Scene.set_pose stored a matrix.
        if self._trs is None:
            self._trs = list(decompose(self._matrix))
        return self._trs

    def _set_part(self, index: int, value):
        parts = self._parts()
        parts[index] = value
        self._matrix = None

    @property
    def translation(self) -> np.ndarray:
        return self._parts()[0]

    @translation.setter
    def translation(self, value):
        value = np.asanyarray(value)
        if value.shape != (3,):
            raise ValueError("Translation must be a (3,) vector")
        self._set_part(0, value)

    @property
    def rotation(self) -> np.ndarray:
        return self._parts()[1]

    @rotation.setter
    def rotation(self, value):
        value = np.asanyarray(value)
        if value.shape != (4,):
            raise ValueError("Quaternion must be a (4,) vector")
        if abs(np.linalg.norm(value) - 1.0) > 1e-3:
            raise ValueError("Quaternion must have norm == 1.0")
        self._set_part(1, value)

    @property
    def scale(self) -> np.ndarray:
        return self._parts()[2]

    @scale.setter
    def scale(self, value):
        value = np.asanyarray(value)
        if value.shape != (3,):
            raise ValueError("Scale must be a (3,) vector")
        self._set_part(2, value)

    @property
    def matrix(self) -> np.ndarray:
        """A copy of the (4, 4) float64 local transform (editing it changes nothing)."""
        if self._matrix is None:
            self._matrix = compose(*self._trs)
        return self._matrix.copy()

    @matrix.setter
    def matrix(self, value):
        value = np.asanyarray(value)
        if value.shape != (4, 4):
            raise ValueError("Matrix must be a 4x4 numpy ndarray")
        if not np.allclose(value[3, :], [0.0, 0.0, 0.0, 1.0]):
            raise ValueError("Bottom row of matrix must be [0,0,0,1]")
        # As pyrender does, the matrix is kept as its T R S parts (a shear is dropped).
        self._trs = list(decompose(value))
        self._matrix = None

    def _set_exact_matrix(self, value):
        """Scene.set_pose: the matrix as given, its parts decomposed when asked for."""
        self._matrix = np.array(value, dtype=np.float64)
        self._trs = None
