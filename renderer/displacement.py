"""Displacement mapping as a geometry stage: tessellate a mesh, then move its vertices along their
normals by the height of `material.displacement_texture` times the displacement scale:
`material.displacement_scale`, or by default (None) 0.5 % of the mesh's bounding-box diagonal
(`displacement_scale(mesh)`).

Everything here is float64 numpy, vectorised over vertices, edges and faces (the loop is over
refinement rounds, of which there are about log2(longest edge / target)).

    displaced = displace(mesh)                  # a new Mesh, cached on `mesh`
    displaced = displace(mesh, target_edge=0.01, max_triangles=1_000_000)
    finer = tessellate(mesh, target_edge=0.01)  # the same refinement without displacement

Tessellation rule
-----------------
Triangles are refined in rounds. In each round every edge whose model-space length is >= its
target is marked and split once at its midpoint, by one new vertex shared by the faces on both
sides (edges are found once, by vertex pair, and then kept through the rounds: a face knows its
edges' ids, so a shared edge has one midpoint and stays watertight). A face
with three marked edges splits 1-to-4 (midpoint subdivision), with two marked edges 1-to-3 (the
corner triangle, and the remaining quad cut along its shorter diagonal), with one marked edge
1-to-2 (towards the opposite vertex). Rounds repeat until every edge is shorter than its
target. A mesh whose edges all have one length (an icosahedron, an octahedron) is therefore
refined exactly as uniform 1-to-4 subdivision, 4^k times the triangles; a mesh of mixed sizes
is refined only where it needs to be. New edges stay below the largest edge of their parent:
a median is shorter than the longer of the two sides it lies between. Edges of zero length are
never split. The splits are flat: new vertices lie on the input's facets (a tessellated
icosphere's new vertices are inside the unit sphere; displacement then moves them by h * s,
to radius |p| + h s, not 1 + h s: curved base surfaces such as PN triangles are not made).

Targets: `target_edge` (a model-space length) applies to every edge. When it is None, each
input triangle gets the model-space length of one texel of the displacement map along its
surface, from its UV-to-position scale. Along an edge with position difference dP and UV
difference (du, dv), one texel is |dP| / hypot(du W, dv H) long (W x H: the map's size in
texels); the triangle's target is the smallest such length over all directions in its plane,
1 / sigma_max of the (linear) map from its surface to texel space, which is at most the
smallest over its three edges and equal to it when the UV mapping is conformal. (A triangle
of no area falls back to the smallest over its edges of non-zero length and UV length; a
triangle whose UVs do not vary gets no target: the map is constant over it.) The pieces of a
triangle keep its target, and an edge takes the smallest target of the faces beside it. So
the refined mesh has no edge spanning a whole texel in any direction: a vertex at least
once per texel, which resolves the bilinear map. Only where the UV mapping is singular (a
pole's fan, where vertices of different u meet at one point) can an edge span more: no
tessellation resolves a map there. A triangle whose UVs run across the whole map (a lat-long
mapping on a sphere whose seam vertices are shared rather than split) asks for very many
triangles; the limit below then applies.

Memory limit
------------
Before a round allocates anything, the triangle count after it is known exactly (each face
grows by its number of marked edges). If it would exceed `max_triangles`, refinement stops
at the finest round within the limit, and a `TessellationLimitWarning` (a UserWarning) says in
one line how many triangles the target would need (an estimate: 4^k per face for the k
halvings its longest edge still needs), the limit, and what was built. The displacement is
then applied to that coarser mesh: a frame still renders. Turn the warning into an error
with `warnings.simplefilter("error", TessellationLimitWarning)`. The memory used is bounded
by the limit: the peak is about 0.4 kB per output triangle (measured with tracemalloc), so
0.4 GB for a million triangles and up to 1.6 GB at the default limit of four million; a
result is at most the limit and at least a quarter of it (a round splits a face in at most
four).

UV seams
--------
At a UV seam the input has separate vertices at one position (different UVs). Seam edges are
therefore distinct edges (different vertex pairs), and each side gets its own new vertex at
the same position (bitwise: the midpoint arithmetic is symmetric). Whether a seam edge is split
is decided once per position pair, with the smaller target of both sides, so both sides are
tessellated alike. Each side samples the height at its own UVs: where the two sides' heights
differ, the displaced seam opens a crack (the same height at the same (u, v) on both sides, or
heights that agree across the seam, do not crack). Hard edges (vertices with one position and
different normals) move along different normals and open too; that is inherent to displacing
split normals.

Normals
-------
Input normals are normalised and interpolated linearly (barycentrically: nested midpoints) at
new vertices, then renormalised (so are UVs, without renormalising, and in `tessellate` the
tangents' xyz, with the handedness of an endpoint); missing normals are first computed as smooth vertex normals
(`renderer.normals.vertex_normals`, with the mesh's `normal_weighting`) with vertices welded by
position, so that seam vertices move along one direction. After displacement the normals are
recomputed from the displaced faces with the mesh's weighting, welding vertices that share an
input position and an input normal (a seam's sides), so that both sides of a seam average the
face normals of both; a vertex whose faces give no normal keeps its interpolated one.

The returned Mesh keeps the UVs, the name, the normal weighting and the same Material object
(so the diffuse texture still applies); its normals are the recomputed ones, and it has no
tangents (the renderer regenerates them from the displaced geometry).

Height sampling is bilinear on the base level of the map's first channel, with the map's wrap
modes and the texel addressing of docs/conventions.md#texture-coordinates-and-texels (texel k
spans [k, k + 1); the taps are floor(u W - 0.5) and the next).

Default scale
-------------
A height map holds values in [0, 1] with no unit, so the default height must come from the mesh:
a fixed model-space height means rivets on one model and boulders on another (0.1 turns Spot,
2.6 units across, into blobs). The default is RELATIVE_SCALE = 0.5 % of the
diagonal of the mesh's model-space bounding box, which on Spot (0.013 units) keeps the map a
surface detail with her outline intact; 1 % already makes the outline lumpy. Each mesh takes
its own diagonal, so a material shared by meshes of different sizes displaces each in
proportion.

Caching
-------
`displace` keeps its results in the renderer's caches (renderer/caches.py), keyed by the mesh,
the texture object, the scale, the target, the limit and the mesh's weighting, and checked
against the mesh's current arrays; a new scale or texture computes a new mesh (the cache holds
the most recent ones, within its bound). A mesh without a displacement texture, with scale 0 or without UVs is returned
itself, untouched; so is a mesh that `displace` produced (it is not displaced twice).
"""
from __future__ import annotations

import math
import warnings
import weakref

import numpy as np

from .caches import BoundedCache
from .normals import vertex_normals
from .scene import Mesh

__all__ = ["displace", "displacement_scale", "tessellate", "sample_height", "TessellationLimitWarning",
           "RELATIVE_SCALE"]

RELATIVE_SCALE = 0.005  # the default height of a map value of 1, per unit of bounding-box diagonal

_RESULTS = BoundedCache("displaced meshes", max_items=16)
_DISPLACED = weakref.WeakSet()  # the meshes displace made: never displaced twice
_BLOCK = 1 << 18  # faces per block of the normal computation
_DEGENERATE = 1e-6  # relative edge length (and sine of an angle) below which a triangle is degenerate

# Face corners of the three edges: edge j joins corner j and corner j + 1.
_EDGE_A = np.array([0, 1, 2])
_EDGE_B = np.array([1, 2, 0])


class TessellationLimitWarning(UserWarning):
    """Tessellation stopped at `max_triangles`, coarser than the target edge length."""


# ---------------------------------------------------------------------------------------------
# height sampling

def _wrap(i: np.ndarray, n: int, mode: str) -> np.ndarray:
    """Integer texel indices wrapped into [0, n) (GL 4.6 §8.14.2)."""
    if mode == "repeat":
        return np.mod(i, n)
    if mode == "clamp":
        return np.clip(i, 0, n - 1)
    m = np.mod(i, 2 * n)  # mirrored repeat
    return np.where(m < n, m, 2 * n - 1 - m)


def sample_height(texture, uv: np.ndarray) -> np.ndarray:
    """Bilinear samples (n,) float64 of the first channel of `texture` at uv (n, 2).

    Texel addressing as docs/conventions.md#texture-coordinates-and-texels: texel k spans
    [k, k + 1); the taps are floor(u W - 0.5) and the next, wrapped with the texture's wrap_s
    (u) and wrap_t (v); row 0 of `texels` is v = 0. Coordinates of magnitude 1e15 or more
    sample at 0, as the render kernels do."""
    height = np.asarray(texture.texels[:, :, 0], dtype=np.float64)
    rows, cols = height.shape
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    u = np.where(np.abs(uv[:, 0]) < 1e15, uv[:, 0], 0.0)
    v = np.where(np.abs(uv[:, 1]) < 1e15, uv[:, 1], 0.0)
    x = u * cols - 0.5
    y = v * rows - 0.5
    fx0 = np.floor(x)
    fy0 = np.floor(y)
    ax = x - fx0
    ay = y - fy0
    i0 = fx0.astype(np.int64)
    j0 = fy0.astype(np.int64)
    i1 = _wrap(i0 + 1, cols, texture.wrap_s)
    j1 = _wrap(j0 + 1, rows, texture.wrap_t)
    i0 = _wrap(i0, cols, texture.wrap_s)
    j0 = _wrap(j0, rows, texture.wrap_t)
    # Lerps rather than four weights: a constant map returns its value exactly.
    bottom = height[j0, i0] + ax * (height[j0, i1] - height[j0, i0])
    top = height[j1, i0] + ax * (height[j1, i1] - height[j1, i0])
    return bottom + ay * (top - bottom)


# ---------------------------------------------------------------------------------------------
# helpers

def _normalize_rows(v: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(v, axis=1, keepdims=True)
    return np.divide(v, length, out=np.zeros_like(v), where=length > 0)


def _row_ids(rows: np.ndarray) -> np.ndarray:
    """An id per row, equal for rows with equal values (float rows; -0.0 equals 0.0)."""
    if len(rows) == 0:
        return np.zeros(0, np.int64)
    _, inverse = np.unique(rows + 0.0, axis=0, return_inverse=True)
    return inverse.reshape(-1).astype(np.int64)


def _pair_ids(a: np.ndarray, b: np.ndarray, n: int):
    """Ids of the unordered pairs (a, b) of ids < n: (unique keys, inverse)."""
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    keys, inverse = np.unique(lo * np.int64(n) + hi, return_inverse=True)
    return keys, inverse.reshape(-1)


def _face_targets(vertices, faces, uvs, width: int, height: int) -> np.ndarray:
    """Per face: the model-space length of one texel along its surface in the direction where
    it is shortest, 1 / sigma_max of the map from the face's plane to texel space (module
    docstring); infinite where the UVs do not vary."""
    if len(faces) == 0:
        return np.zeros(0)
    scale = np.array([width, height], dtype=np.float64)
    p0, p1, p2 = (vertices[faces[:, j]] for j in range(3))
    t0, t1, t2 = (uvs[faces[:, j]] * scale for j in range(3))
    e1, e2 = p1 - p0, p2 - p0
    s1, s2 = t1 - t0, t2 - t0
    g00, g01, g11 = np.sum(e1 * e1, 1), np.sum(e1 * e2, 1), np.sum(e2 * e2, 1)
    k00, k01, k11 = np.sum(s1 * s1, 1), np.sum(s1 * s2, 1), np.sum(s2 * s2, 1)
    length = np.sqrt(np.stack([g00, np.sum((p2 - p1) ** 2, 1), g11], 1))
    # Edges below _DEGENERATE of the longest of their triangle count as of no length (the
    # coincident vertices of a pole, to rounding), and so do triangles whose corner angle is
    # below it: they say nothing about the texel size, and would ask for endless splits.
    short = length < _DEGENERATE * length.max(axis=1, keepdims=True)
    det_g = g00 * g11 - g01 * g01
    flat = (det_g > _DEGENERATE ** 2 * g00 * g11) & ~short.any(axis=1)
    safe = np.where(flat, det_g, 1.0)
    # The eigenvalues of G^-1 K (G, K: the Gram matrices of the edges in model and texel
    # space) are the squared singular values of the surface-to-texel map.
    trace = (g11 * k00 - 2.0 * g01 * k01 + g00 * k11) / safe
    det = (k00 * k11 - k01 * k01) / safe
    lam = 0.5 * trace + np.sqrt(np.maximum(0.25 * trace * trace - det, 0.0))
    exact = np.divide(1.0, np.sqrt(lam), out=np.full_like(lam, np.inf), where=flat & (lam > 0))
    # The three edges' own ratios: the fallback of a triangle without area, and a guard
    # against rounding (the exact value never exceeds them).
    texels = np.linalg.norm(np.stack([s1, t2 - t1, -s2], 1), axis=2)
    ratio = np.divide(length, texels, out=np.full_like(length, np.inf),
                      where=(texels > 0) & (length > 0) & ~short)
    return np.minimum(exact, ratio.min(axis=1))


def _needed_estimate(length_ratio_per_face: np.ndarray) -> float:
    """Triangles a face needs for its longest edge / target ratio r, if split 1-to-4: 4^k with
    k = floor(log2 r) + 1 halvings for r >= 1, 1 otherwise; summed."""
    r = length_ratio_per_face
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        k = np.where(r >= 1.0, np.floor(np.log2(np.where(r >= 1.0, r, 1.0))) + 1.0, 0.0)
        return float(np.sum(np.power(4.0, np.minimum(k, 500.0))))


# ---------------------------------------------------------------------------------------------
# tessellation

class _Geometry:
    """The arrays refined together.

    Per vertex: positions, normals (linear, not renormalised), uvs, tangents, `pid` (an id per
    distinct position: split decisions are taken per position pair, so both sides of a seam
    split alike) and `wid` (an id per distinct (position, normal): the weld of the final normal
    computation). Per face: corners, `edges` (edge j runs from corner j to corner j + 1) and
    `face_target`. Per edge: endpoints `ea`, `eb`, `pclass` (an id per position pair) and
    `wclass` (an id per weld pair). The edges are kept through the rounds, so that no round
    has to sort."""

    def __init__(self, **arrays):
        self.__dict__.update(arrays)


def _build_edges(g: _Geometry) -> None:
    """Edges, edge classes of the input (the one sort of the refinement)."""
    m, n = len(g.faces), len(g.positions)
    keys, inverse = _pair_ids(g.faces[:, _EDGE_A].reshape(-1), g.faces[:, _EDGE_B].reshape(-1), n)
    g.edges = inverse.reshape(m, 3)
    g.ea = keys // max(n, 1)
    g.eb = keys % max(n, 1)
    npid = int(g.pid.max()) + 1 if n else 0
    nwid = int(g.wid.max()) + 1 if n else 0
    g.pclass = _pair_ids(g.pid[g.ea], g.pid[g.eb], npid)[1]
    g.wclass = _pair_ids(g.wid[g.ea], g.wid[g.eb], nwid)[1]


def _class_rank(classes: np.ndarray, selected: np.ndarray, count: int):
    """For the selected items: a rank in [0, k) per distinct class among them, and k."""
    hit = np.zeros(count, bool)
    hit[classes[selected]] = True
    rank = np.cumsum(hit) - 1
    return rank[classes[selected]], int(rank[-1]) + 1 if count else 0


def _refine(g: _Geometry, uniform_target: float | None, max_triangles: int, name: str,
            stacklevel: int) -> _Geometry:
    """Split edges at or above their target in rounds until none is left (module docstring)."""
    if len(g.faces) == 0:
        return g
    _build_edges(g)
    while True:
        faces, edges = g.faces, g.edges
        m, n, ne = len(faces), len(g.positions), len(g.ea)
        npc = int(g.pclass.max()) + 1
        nwc = int(g.wclass.max()) + 1
        length = np.linalg.norm(g.positions[g.eb] - g.positions[g.ea], axis=1)
        if uniform_target is not None:
            threshold = np.full(ne, uniform_target)
        else:
            # The smaller target of the faces beside an edge, over every edge of its position pair.
            per_class = np.full(npc, np.inf)
            np.minimum.at(per_class, g.pclass[edges].reshape(-1), np.repeat(g.face_target, 3))
            threshold = per_class[g.pclass]
        split = (length >= threshold) & (length > 0)
        if not split.any():
            break
        face_split = split[edges]  # (m, 3)
        count = face_split.sum(axis=1)
        new_m = m + int(count.sum())
        if new_m > max_triangles:
            ratio = np.divide(length, threshold, out=np.zeros_like(length),
                              where=np.isfinite(threshold))
            needed = _needed_estimate(ratio[edges].max(axis=1))
            warnings.warn(
                f"displacement of mesh {name!r}: reaching the target edge length needs about "
                f"{needed:.3g} triangles, over the limit max_triangles={max_triangles}; using "
                f"the finest tessellation within it, {m} triangles (longest edge "
                f"{float(length.max()):.3g})", TessellationLimitWarning, stacklevel=stacklevel)
            break

        # New vertices, one per split edge at its midpoint; their position and weld ids.
        se = np.flatnonzero(split)
        ns = len(se)
        a, b = g.ea[se], g.eb[se]
        mid_of = np.full(ne, -1, np.int64)
        mid_of[se] = n + np.arange(ns)
        hi_of = np.full(ne, -1, np.int64)  # the half at eb gets a new edge id, the one at ea keeps e
        hi_of[se] = ne + np.arange(ns)
        positions = np.concatenate([g.positions, (g.positions[a] + g.positions[b]) * 0.5])
        normals = np.concatenate([g.normals, (g.normals[a] + g.normals[b]) * 0.5])
        uvs = None if g.uvs is None else np.concatenate([g.uvs, (g.uvs[a] + g.uvs[b]) * 0.5])
        tangents = None
        if g.tangents is not None:
            # Linear in xyz (normalised at the end); the handedness of one endpoint.
            mid_t = np.empty((ns, 4))
            mid_t[:, :3] = (g.tangents[a, :3] + g.tangents[b, :3]) * 0.5
            mid_t[:, 3] = g.tangents[a, 3]
            tangents = np.concatenate([g.tangents, mid_t])
        prank, nps = _class_rank(g.pclass, se, npc)
        wrank, nws = _class_rank(g.wclass, se, nwc)
        pid = np.concatenate([g.pid, int(g.pid.max()) + 1 + prank])
        wid = np.concatenate([g.wid, int(g.wid.max()) + 1 + wrank])

        # The output arrays, allocated once: each split edge adds a face and an interior edge.
        added = int(count.sum())
        out_ne = ne + ns + added
        ea = np.empty(out_ne, np.int64)
        eb = np.empty(out_ne, np.int64)
        pclass = np.empty(out_ne, np.int64)
        wclass = np.empty(out_ne, np.int64)
        ea[:ne], eb[:ne], pclass[:ne], wclass[:ne] = g.ea, g.eb, g.pclass, g.wclass
        # The halves of a split edge: the one at the endpoint of smaller id keeps the class, so
        # that every edge of a class splits into the same two classes.
        lo_p = g.pid[a] < g.pid[b]
        lo_w = g.wid[a] < g.wid[b]
        new_pc = npc + prank
        new_wc = nwc + wrank
        hi = slice(ne, ne + ns)
        ea[hi], eb[hi] = mid_of[se], b
        eb[se] = mid_of[se]
        pclass[hi] = np.where(lo_p, new_pc, g.pclass[se])
        pclass[se] = np.where(lo_p, g.pclass[se], new_pc)
        wclass[hi] = np.where(lo_w, new_wc, g.wclass[se])
        wclass[se] = np.where(lo_w, g.wclass[se], new_wc)
        # Interior edges get classes of their own, numbered after those of the halves.
        interior_base = ne + ns
        pclass[interior_base:] = npc + nps + np.arange(added)
        wclass[interior_base:] = nwc + nws + np.arange(added)
        out_faces = np.empty((new_m, 3), np.int64)
        out_edges = np.empty((new_m, 3), np.int64)
        out_target = np.empty(new_m)
        cursor = {"edge": interior_base, "face": 0}

        def half(e, vertex):
            """The half of split edge e (per row) that ends at `vertex`."""
            return np.where(g.ea[e] == vertex, e, hi_of[e])

        def interior(p, q):
            """New edges p-q inside faces; their ids."""
            start = cursor["edge"]
            cursor["edge"] = start + len(p)
            ea[start:start + len(p)], eb[start:start + len(p)] = p, q
            return np.arange(start, start + len(p))

        def emit(corner_rows, edge_rows, target):
            for corners, face_edges in zip(corner_rows, edge_rows):
                start = cursor["face"]
                stop = start + len(target)
                cursor["face"] = stop
                for j in range(3):
                    out_faces[start:stop, j] = corners[j]
                    out_edges[start:stop, j] = face_edges[j]
                out_target[start:stop] = target

        keep = np.flatnonzero(count == 0)
        emit([faces[keep].T], [edges[keep].T], g.face_target[keep])

        sel = np.flatnonzero(count == 3)  # 1-to-4
        if len(sel):
            v0, v1, v2 = faces[sel].T
            e0, e1, e2 = edges[sel].T
            m0, m1, m2 = mid_of[e0], mid_of[e1], mid_of[e2]
            i0, i1, i2 = interior(m0, m2), interior(m1, m0), interior(m2, m1)
            emit([(v0, m0, m2), (m0, v1, m1), (m2, m1, v2), (m0, m1, m2)],
                 [(half(e0, v0), i0, half(e2, v0)), (half(e0, v1), half(e1, v1), i1),
                  (i2, half(e1, v2), half(e2, v2)), (i1, i2, i0)], g.face_target[sel])

        sel = np.flatnonzero(count == 1)  # 1-to-2, rotated so that the split edge is edge 0
        if len(sel):
            rot = (np.argmax(face_split[sel], axis=1)[:, None] + np.arange(3)) % 3
            v0, v1, v2 = faces[sel[:, None], rot].T
            e0, e1, e2 = edges[sel[:, None], rot].T
            m0 = mid_of[e0]
            i0 = interior(m0, v2)
            emit([(v0, m0, v2), (m0, v1, v2)],
                 [(half(e0, v0), i0, e2), (half(e0, v1), e1, i0)], g.face_target[sel])

        sel = np.flatnonzero(count == 2)  # 1-to-3, rotated so that the unsplit edge is edge 2
        if len(sel):
            rot = ((np.argmin(face_split[sel], axis=1) + 1)[:, None] + np.arange(3)) % 3
            v0, v1, v2 = faces[sel[:, None], rot].T
            e0, e1, e2 = edges[sel[:, None], rot].T
            m0, m1 = mid_of[e0], mid_of[e1]
            h0a, h0b, h1a, h1b = half(e0, v0), half(e0, v1), half(e1, v1), half(e1, v2)
            ic = interior(m1, m0)
            # The quad v0, m0, m1, v2 is cut along its shorter diagonal.
            first = (np.linalg.norm(positions[m1] - positions[v0], axis=1)
                     <= np.linalg.norm(positions[v2] - positions[m0], axis=1))
            f, s = np.flatnonzero(first), np.flatnonzero(~first)
            emit([(m0, v1, m1)], [(h0b, h1a, ic)], g.face_target[sel])
            d = interior(v0[f], m1[f])
            emit([(v0[f], m0[f], m1[f]), (v0[f], m1[f], v2[f])],
                 [(h0a[f], ic[f], d), (d, h1b[f], e2[f])], g.face_target[sel[f]])
            d = interior(m0[s], v2[s])
            emit([(v0[s], m0[s], v2[s]), (m0[s], m1[s], v2[s])],
                 [(h0a[s], d, e2[s]), (ic[s], h1b[s], d)], g.face_target[sel[s]])
        assert cursor["face"] == new_m and cursor["edge"] == out_ne

        g = _Geometry(positions=positions, normals=normals, uvs=uvs, tangents=tangents,
                      pid=pid, wid=wid, faces=out_faces, edges=out_edges, face_target=out_target,
                      ea=ea, eb=eb, pclass=pclass, wclass=wclass)
    return g


def _check_args(target_edge, max_triangles):
    if target_edge is not None:
        if (isinstance(target_edge, bool) or not isinstance(target_edge, (int, float, np.number))
                or not math.isfinite(target_edge) or target_edge <= 0):
            raise ValueError(f"target_edge must be a finite length > 0 or None, got {target_edge!r}")
        target_edge = float(target_edge)
    if isinstance(max_triangles, bool) or not isinstance(max_triangles, (int, np.integer)) \
            or max_triangles < 1:
        raise ValueError(f"max_triangles must be a positive integer, got {max_triangles!r}")
    return target_edge, int(max_triangles)


def _start(mesh: Mesh, target_edge, texture, keep_tangents: bool) -> _Geometry:
    """The input as a _Geometry: unit normals (computed, welded by position, when missing),
    ids and per-face targets."""
    positions = np.array(mesh.vertices, dtype=np.float64)
    faces = np.array(mesh.faces, dtype=np.int64)
    pid = _row_ids(positions)
    if mesh.normals is not None:
        normals = _normalize_rows(np.array(mesh.normals, dtype=np.float64))
        wid = _row_ids(np.concatenate([positions, normals], axis=1))
    else:
        welded = np.zeros((int(pid.max()) + 1 if len(pid) else 0, 3))
        welded[pid] = positions
        normals = vertex_normals(welded, pid[faces], mesh.normal_weighting)[pid]
        wid = pid.copy()
    uvs = None if mesh.uvs is None else np.array(mesh.uvs, dtype=np.float64)
    tangents = None
    if keep_tangents and mesh.tangents is not None:
        tangents = np.array(mesh.tangents, dtype=np.float64)
    if target_edge is None and texture is not None and uvs is not None:
        face_target = _face_targets(positions, faces, uvs, texture.width, texture.height)
    else:
        face_target = np.full(len(faces), np.inf if target_edge is None else target_edge)
    return _Geometry(positions=positions, faces=faces, normals=normals, uvs=uvs, tangents=tangents,
                     pid=pid, wid=wid, face_target=face_target)


def tessellate(mesh: Mesh, target_edge: float | None = None, max_triangles: int = 4_000_000) -> Mesh:
    """`mesh` refined until every edge is shorter than `target_edge` (or, when None, than one
    texel of `mesh.material.displacement_texture`; no refinement without that texture and
    UVs), within `max_triangles` (module docstring). Normals (computed when missing), UVs and
    tangents are interpolated linearly at the new vertices and renormalised; nothing moves."""
    target_edge, max_triangles = _check_args(target_edge, max_triangles)
    texture = mesh.material.displacement_texture
    g = _start(mesh, target_edge, texture, keep_tangents=True)
    g = _refine(g, target_edge, max_triangles, mesh.name, stacklevel=3)
    tangents = None
    if g.tangents is not None:
        tangents = g.tangents.copy()
        tangents[:, :3] = _normalize_rows(tangents[:, :3])
    return Mesh(g.positions, g.faces, normals=_normalize_rows(g.normals), uvs=g.uvs,
                material=mesh.material, name=mesh.name, normal_weighting=mesh.normal_weighting,
                tangents=tangents)


def _welded_normals(positions, faces, wid, fallback, weighting: str) -> np.ndarray:
    """Smooth vertex normals of the faces, summed over every vertex of one weld id, with the
    weighting of renderer.normals.vertex_normals; `fallback` where the sum is zero. Faces are
    taken in blocks of _BLOCK, which bounds the temporaries."""
    if weighting not in ("uniform", "area", "angle"):
        raise ValueError(f"unknown normal weighting {weighting!r}")
    count = int(wid.max()) + 1 if len(wid) else 0
    summed = np.zeros((count, 3))
    for lo in range(0, len(faces), _BLOCK):
        block = faces[lo:lo + _BLOCK]
        p = positions[block]
        cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        unit = _normalize_rows(cross)
        for j in range(3):  # the three corners, each vectorised over the block
            if weighting == "uniform":
                weight = unit
            elif weighting == "area":
                weight = cross
            else:
                a = _normalize_rows(p[:, (j + 1) % 3] - p[:, j])
                b = _normalize_rows(p[:, (j + 2) % 3] - p[:, j])
                weight = unit * np.arccos(np.clip(np.sum(a * b, axis=1), -1.0, 1.0))[:, None]
            idx = wid[block[:, j]]
            for c in range(3):
                summed[:, c] += np.bincount(idx, weights=weight[:, c], minlength=count)
    normals = _normalize_rows(summed)[wid]
    missing = ~np.any(normals != 0.0, axis=1)
    normals[missing] = fallback[missing]
    return normals


def displacement_scale(mesh: Mesh) -> float:
    """The model-space height (float) that a map value of 1 moves `mesh`'s vertices by: its
    material's `displacement_scale`, or when that is None (the default) RELATIVE_SCALE times the
    diagonal of the bounding box of `mesh.vertices` ((n, 3) float64, model space); 0.0 for a
    mesh without vertices."""
    scale = mesh.material.displacement_scale
    if scale is not None:
        return float(scale)
    if len(mesh.vertices) == 0:
        return 0.0
    return RELATIVE_SCALE * float(np.linalg.norm(np.ptp(mesh.vertices, axis=0)))


def _displace(mesh: Mesh, target_edge, max_triangles) -> Mesh:
    material = mesh.material
    texture = material.displacement_texture
    from .scene_range import MAX_COORDINATE, coordinate_reach

    scale = displacement_scale(mesh)
    if not abs(scale) <= MAX_COORDINATE:  # before the tessellation: no work, no warnings first
        raise ValueError(f"displacement of mesh {mesh.name!r}: displacement_scale {scale:g} "
                         f"is beyond the ±{MAX_COORDINATE:g} the renderer can draw")
    g = _start(mesh, target_edge, texture, keep_tangents=False)
    g = _refine(g, target_edge, max_triangles, mesh.name, stacklevel=4)
    direction = _normalize_rows(g.normals)
    h = sample_height(texture, g.uvs)
    with np.errstate(all="ignore"):  # an overflow is reported below, in words
        positions = g.positions + (h * scale)[:, None] * direction
    reach = coordinate_reach(positions)
    if not reach <= MAX_COORDINATE:
        raise ValueError(f"displacement of mesh {mesh.name!r}: displacement_scale {scale:g} moves "
                         f"its vertices to coordinates of {reach:.3g}, beyond the "
                         f"±{MAX_COORDINATE:g} the renderer can draw")
    normals = _welded_normals(positions, g.faces, g.wid, direction, mesh.normal_weighting)
    out = Mesh(positions, g.faces, normals=normals, uvs=g.uvs, material=material,
               name=mesh.name, normal_weighting=mesh.normal_weighting)
    _DISPLACED.add(out)
    return out


def displace(mesh: Mesh, target_edge: float | None = None, max_triangles: int = 4_000_000) -> Mesh:
    """`mesh` tessellated and displaced by its material's displacement map (module docstring).

    target_edge: the model-space length every edge must stay below; None: one texel of the
    map along the surface, per triangle. max_triangles: the refinement stops at the finest
    round within this count, with a TessellationLimitWarning. The height of a map value of 1 is
    `displacement_scale(mesh)`: the material's scale, by default (None) RELATIVE_SCALE of the
    mesh's bounding-box diagonal. Returns a new Mesh (cached), or `mesh` itself when
    it has no displacement texture, a scale of 0 or no UVs, or is itself a result of
    `displace`."""
    target_edge, max_triangles = _check_args(target_edge, max_triangles)
    material = mesh.material
    texture = material.displacement_texture
    scale = material.displacement_scale
    if (texture is None or scale == 0.0 or mesh.uvs is None
            or mesh in _DISPLACED):
        return mesh
    sources = (mesh, texture, mesh.vertices, mesh.faces, mesh.normals, mesh.uvs)
    key = tuple(map(id, sources)) + (scale, target_edge, max_triangles, mesh.normal_weighting)
    hit = _RESULTS.get(key)
    if hit is not None:
        return hit
    # the entry holds the sources, so their ids are not reused while it lives
    return _RESULTS.put(key, _displace(mesh, target_edge, max_triangles), owners=sources)
