"""The range of coordinates the renderer can draw, and the check that a loaded or displaced
scene stays inside it.

The kernels work in float32 on camera-relative positions and square distances (lighting's
1 / r², edge lengths, depth), so a distance beyond about 1.8e19 overflows to infinity; float64
on the way there overflows its squares past 1e154. `MAX_COORDINATE` keeps every world
coordinate, and so every distance between two of them, well inside both: a file whose vertices
or node matrices reach further (``v 1e300 0 0``, a 1e300 scale) is refused with one clear line
instead of rendering garbage after a page of numpy overflow warnings.
"""
from __future__ import annotations

import numpy as np

#: The largest magnitude of a world-space coordinate a loaded scene may have.
MAX_COORDINATE = 1e18


def coordinate_reach(points: np.ndarray) -> float:
    """The largest |coordinate| of `points` ((n, 3)), inf when one is NaN or Inf; 0 for none."""
    points = np.asarray(points, dtype=np.float64)
    if points.size == 0:
        return 0.0
    with np.errstate(all="ignore"):
        reach = float(np.max(np.abs(points)))
    return reach if np.all(np.isfinite(points)) else float("inf")


def _bounds(meshes: list) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi), each (m, 3), of the vertices of each mesh of `meshes` (none may be empty), in
    one pass over all of them: a file of 20,000 small meshes costs no per-mesh numpy calls."""
    counts = np.array([len(m.vertices) for m in meshes], dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    every = np.concatenate([np.asarray(m.vertices, dtype=np.float64) for m in meshes])
    return np.minimum.reduceat(every, starts, axis=0), np.maximum.reduceat(every, starts, axis=0)


def world_reach(meshes: list) -> np.ndarray:
    """A bound on the largest |world coordinate| of each (mesh, pose) of `meshes`, (n,) float64
    (inf for NaN or Inf): the largest of the eight corners of each mesh's bounding box, placed
    by its pose, of which every vertex is a convex combination."""
    reach = np.zeros(len(meshes))
    unique: dict = {}
    for mesh, _ in meshes:
        if len(mesh.vertices):
            unique.setdefault(id(mesh), mesh)
    if not unique:
        return reach
    row = {key: k for k, key in enumerate(unique)}
    lo, hi = _bounds(list(unique.values()))
    pick = np.array([(k, row[id(mesh)]) for k, (mesh, _) in enumerate(meshes) if len(mesh.vertices)])
    poses = np.stack([np.asarray(meshes[k][1], dtype=np.float64) for k in pick[:, 0]])
    bits = (np.arange(8)[:, None] >> np.arange(3)[None, :]) & 1  # (8, 3): which of lo / hi
    corners = np.where(bits[None], hi[pick[:, 1]][:, None, :], lo[pick[:, 1]][:, None, :])
    with np.errstate(all="ignore"):  # an overflow is the answer (inf), not a warning
        world = np.einsum("nij,nkj->nki", poses[:, :3, :3], corners) + poses[:, None, :3, 3]
        value = np.max(np.abs(world), axis=(1, 2))
    value[~np.all(np.isfinite(world), axis=(1, 2))] = np.inf
    reach[pick[:, 0]] = value
    return reach


def check_scene_range(scene, label: str) -> None:
    """Raise ValueError (naming `label` and the mesh) when a mesh of `scene` reaches beyond
    `MAX_COORDINATE` in world space."""
    reach = world_reach(scene.meshes)
    bad = np.flatnonzero(~(reach <= MAX_COORDINATE))
    if len(bad):
        mesh, r = scene.meshes[bad[0]][0], reach[bad[0]]
        what = "are not finite" if not np.isfinite(r) else f"reach {r:.3g}"
        raise ValueError(f"{label}: mesh {mesh.name!r}: its world coordinates {what}, beyond "
                         f"the ±{MAX_COORDINATE:g} the renderer can draw")
