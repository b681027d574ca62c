"""Face and vertex normals in float64 numpy (the lecture notes' N_v = normalize(sum N_i))."""
import numpy as np


def _normalize_rows(v: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(v, axis=1, keepdims=True)
    return np.divide(v, length, out=np.zeros_like(v), where=length > 0)


def face_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit normals of the counter-clockwise triangles, (m, 3) float64; zero for degenerate ones.
    positions (n, 3) float64, faces (m, 3) int."""
    p = positions[faces]
    return _normalize_rows(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]))


def vertex_normals(positions: np.ndarray, faces: np.ndarray, weighting: str = "uniform") -> np.ndarray:
    """Unit vertex normals (n, 3) float64 from the adjacent faces; zero for unused vertices.

    weighting: "uniform" sums the adjacent unit face normals (the lecture notes' scheme), "area"
    weights them by triangle area, "angle" by the corner angle at the vertex.
    """
    p = positions[faces]
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    unit = _normalize_rows(cross)
    if weighting == "uniform":
        corner = np.repeat(unit[:, None, :], 3, axis=1)
    elif weighting == "area":
        corner = np.repeat(cross[:, None, :], 3, axis=1)
    elif weighting == "angle":
        corner = np.empty((len(faces), 3, 3))
        for j in range(3):
            a = _normalize_rows(p[:, (j + 1) % 3] - p[:, j])
            b = _normalize_rows(p[:, (j + 2) % 3] - p[:, j])
            angle = np.arccos(np.clip(np.sum(a * b, axis=1), -1.0, 1.0))
            corner[:, j] = unit * angle[:, None]
    else:
        raise ValueError(f"unknown normal weighting {weighting!r}")
    n = len(positions)
    idx = faces.reshape(-1)
    flat = corner.reshape(-1, 3)
    summed = np.stack([np.bincount(idx, weights=flat[:, c], minlength=n) for c in range(3)], axis=1)
    return _normalize_rows(summed)


def normal_matrix(linear: np.ndarray) -> np.ndarray:
    """The 3 x 3 matrix that maps normals under the linear part `linear` of a pose: its inverse
    transpose, so that non-uniform scale keeps normals perpendicular. A singular matrix (a node
    scaled by zero along an axis, as glTF allows) has no inverse; its cofactor matrix, the
    inverse transpose times the determinant wherever that exists, still maps the normals of the
    flattened surface (and maps every normal to zero where the mesh collapses to a line or a
    point, which then counts as a missing normal)."""
    linear = np.asarray(linear, dtype=np.float64)
    try:
        return np.linalg.inv(linear).T
    except np.linalg.LinAlgError:
        c0, c1, c2 = linear[:, 0], linear[:, 1], linear[:, 2]
        # the cofactor matrix's columns are the cross products of the other two columns
        return np.stack([np.cross(c1, c2), np.cross(c2, c0), np.cross(c0, c1)], axis=1)
