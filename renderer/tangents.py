"""Per-vertex tangent frames for normal and bump mapping, MikkTSpace-compatible for the common cases.

`vertex_tangents(positions, faces, normals, uvs)` returns glTF-style tangents: (n, 4) float32 rows
(T.x, T.y, T.z, w) with T a unit vector perpendicular to the vertex normal N and w = +1 or -1, so
that the bitangent is ``B = cross(N, T) * w`` (glTF 2.0, TANGENT).

Conventions. UVs are trimesh's ((0, 0) at the bottom-left of the image), so T points along
increasing u (to the right in the image) and B along increasing v (up in the image). That is the
frame of a glTF TANGENT attribute too: glTF's own v runs down the image, and trimesh's v = 1 - v
flips it back, so file tangents and computed tangents can be used the same way.

Method (per triangle, then per vertex, like MikkTSpace):

1. For a triangle with edges e1 = p1 - p0, e2 = p2 - p0 and UV deltas (du1, dv1), (du2, dv2),
   solving e1 = T du1 + B dv1, e2 = T du2 + B dv2 gives dP/du and dP/dv::

       det = du1 dv2 - du2 dv1            (twice the signed UV area)
       T_f = (e1 dv2 - e2 dv1) / det       B_f = (e2 du1 - e1 du2) / det

   We keep the numerators times sign(det), which have the same directions without the division
   (no overflow for tiny UV areas). A triangle whose UV area is zero (relative to its UV deltas)
   gives no tangent and is left out, as MikkTSpace leaves out degenerate triangles; so is a
   triangle of zero area in space (coincident or collinear corners: no surface to be tangent to).
2. At every corner, T_f is projected onto the plane perpendicular to that vertex's normal and
   normalised, and added to the vertex with the weight of the triangle's angle at that corner
   (measured between the two edges, also projected onto the normal's plane), as MikkTSpace does.
3. The sum is Gram-Schmidt orthogonalised against N once more (rounding) and normalised.
   w = +1 if dot(cross(N, T), B) > 0 else -1, where B is the angle-weighted sum of the corners'
   unit B_f in the same group (see below); a sum exactly perpendicular to cross(N, T) takes
   the group's UV orientation, sign(det). (MikkTSpace takes w from the UV orientation alone;
   the two agree unless the vertex normal points against the triangles' counter-clockwise
   winding, where this w keeps cross(N, T) w along dP/dv.)

Mirrored UVs and seams (our policy, since vertices are shared here). Triangles with positive and
negative UV orientation (sign(det); mirrored halves of a model have the negative one) are summed
into two separate groups per vertex, because their tangents point in opposite directions along
u and would cancel. MikkTSpace splits such a vertex in two; here a vertex has one tangent, so it
gets the frame of its *majority orientation*: the group with the larger total corner angle at the
vertex (ties, within a relative 1e-9, go to the positive group; a group whose sum has zero length
is skipped). Away from mirror seams every vertex sees one orientation only and gets what
MikkTSpace gives a vertex whose corners share one normal. A vertex on a seam (shared by both
orientations) gets one side's tangent and handedness; the triangles of the other side that touch
it interpolate towards that frame, so the normal-mapped detail is wrong in that one ring of
triangles. Split seam vertices (as glTF exporters do) where that matters.

Fallback. A vertex that gets no tangent (all its triangles have degenerate UVs, a zero-length
sum, the vertex is unused, or inputs are NaN/Inf) gets a unit vector perpendicular to N, chosen
deterministically: the coordinate axis least aligned with N (X on ties), Gram-Schmidt
orthogonalised against N; with a zero or non-finite N, T = (1, 0, 0). Its w is +1. (A vertex whose
normal is zero but whose triangles have tangents keeps their unprojected average, w = the
group's UV orientation.) The result never holds NaN or Inf.

Model-space tangents: to place a mesh with a pose M, transform T.xyz by M's upper 3x3 (not its
inverse transpose, tangents are directions in the surface) and renormalise; when det(M) < 0 the
mirrored pose flips the handedness, so multiply w by -1.
"""
from __future__ import annotations

import numpy as np

# A triangle whose UV determinant is this small relative to the products it is made of is
# degenerate (collinear or coincident UVs): the sign of the difference is rounding noise and the
# direction of T_f meaningless.
_UV_RELATIVE_EPS = 1e-10
# A unit vector whose component in the normal's plane is shorter than this (about 1e-8 rad from
# N), or a sum of unit vectors that cancels to this fraction of its weight, has no usable direction:
# normalising it would amplify rounding noise.
_REL_SQ = 1e-16
# Total corner angles of the two orientations closer than this (relative) are a tie.
_TIE_REL = 1e-9


def _unit(v: np.ndarray, floor_sq=0.0) -> tuple[np.ndarray, np.ndarray]:
    """Rows of v (..., 3) normalised, and the mask of rows that have a direction: finite, not
    zero and with squared length above `floor_sq` (a scalar, or one per row); zero rows elsewhere.
    Rows whose squared length would overflow or underflow are first divided by their largest
    component, so that tangents of tiny UV areas or huge coordinates are as good as any."""
    sq = np.einsum("...i,...i->...", v, v)
    fast = (sq > 1e-280) & (sq < 1e280)  # the common case (False for NaN)
    ok = fast & (sq > floor_sq)
    inv = np.zeros_like(sq)
    np.sqrt(sq, out=inv, where=ok)
    np.divide(1.0, inv, out=inv, where=ok)
    out = v * inv[..., None]  # finite v where fast, so zero where not ok
    rare = ~fast
    if rare.any():  # zero, NaN / Inf, or extreme lengths: the careful path on those rows only
        r = v[rare]
        big = np.max(np.abs(r), axis=-1)
        r_ok = np.isfinite(big) & (big > 0)
        scaled = r / np.where(r_ok, big, 1.0)[..., None]
        r_sq = np.einsum("...i,...i->...", scaled, scaled)  # in [1, 3] where r_ok
        if np.ndim(floor_sq):
            floor_sq = np.broadcast_to(floor_sq, sq.shape)[rare]
        with np.errstate(over="ignore", under="ignore"):
            r_ok &= r_sq * big * big > floor_sq
        scaled = np.where(r_ok[..., None], scaled, 0.0) / np.sqrt(np.where(r_ok, r_sq, 1.0))[..., None]
        out[rare] = scaled
        ok[rare] = r_ok
    return out, ok


def _project_out(v: np.ndarray, n: np.ndarray) -> np.ndarray:
    """v minus its component along the unit vectors n, rows of (..., 3)."""
    return v - n * np.einsum("...i,...i->...", v, n)[..., None]


def perpendicular_unit(normals: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to each row of `normals` (k, 3) float64 -> (k, 3) float64.

    The coordinate axis least aligned with N (the first such axis on ties) with its N component
    removed; (1, 0, 0) where N is zero or not finite. Deterministic, so that a mesh gets the same
    fallback tangents every time.
    """
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    n, ok = _unit(n)
    axis = np.argmin(np.abs(n), axis=1)  # least aligned: the projection keeps most of its length
    a = np.zeros_like(n)
    a[np.arange(len(n)), axis] = 1.0
    t, t_ok = _unit(_project_out(a, n))
    t[~(ok & t_ok)] = (1.0, 0.0, 0.0)
    return t


def vertex_tangents(positions, faces, normals, uvs) -> np.ndarray:
    """Per-vertex tangents with handedness, (n, 4) float32: rows (T.x, T.y, T.z, w), B = cross(N, T) * w.

    positions (n, 3) float64 model-space vertices; faces (m, 3) int counter-clockwise triangles
    indexing them; normals (n, 3) unit vertex normals (renormalised here; zero rows are allowed);
    uvs (n, 2) texture coordinates in trimesh's convention ((0, 0) at the image's bottom-left).

    T is unit, perpendicular to N (to float32 rounding) and along dP/du (see the module
    docstring for the method, the policy at mirrored-UV seams and the fallback for degenerate
    UVs); w is +1.0 or -1.0. Vectorised over faces; float64 inside, float32 out.
    """
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"positions must have shape (n, 3), got {p.shape}")
    n = len(p)
    f = np.asarray(faces, dtype=np.int64)
    if f.size == 0:
        f = f.reshape(0, 3)
    nrm = np.asarray(normals, dtype=np.float64)
    uv = np.asarray(uvs, dtype=np.float64)
    if f.ndim != 2 or f.shape[1] != 3 or nrm.shape != (n, 3) or uv.shape != (n, 2):
        raise ValueError(f"faces, normals and uvs must have shapes (m, 3), ({n}, 3) and ({n}, 2), "
                         f"got {f.shape}, {nrm.shape} and {uv.shape}")
    if f.size and (f.min() < 0 or f.max() >= n):
        raise ValueError(f"face index out of range: indices must lie in [0, {n})")
    unit_n, _ = _unit(nrm)

    out = np.zeros((n, 4), dtype=np.float32)
    tangent = np.zeros((n, 3))
    sign = np.ones(n)
    found = np.zeros(n, dtype=bool)

    if len(f):
        with np.errstate(invalid="ignore", over="ignore"):
            tangent, sign, found = _accumulate(p, f, unit_n, uv, n)

    # Fallback for vertices without a usable tangent: any unit vector perpendicular to N, w = +1.
    if not found.all():
        tangent[~found] = perpendicular_unit(unit_n[~found])
        sign[~found] = 1.0
    out[:, :3] = tangent
    out[:, 3] = sign
    return out


def _accumulate(p, f, unit_n, uv, n):
    """The per-vertex sums of step 2 and the choice of step 3; (tangent (n, 3), w (n,), found (n,)).

    Written to touch the (m, 3 corners, 3) arrays as few times as possible (they dominate the
    time): the projections onto the normal's plane are done with dot products, because for unit
    t and N, |t - N (N.t)|^2 = 1 - (N.t)^2; and since every corner at a vertex shares that
    vertex's N, the projection of the weighted sum equals the sum of the weighted projections,
    so it is applied once per vertex, at the end."""
    pf = p[f]  # (m, 3, 3) corner positions
    tf = uv[f]  # (m, 3, 2) corner UVs
    # edges[:, j] runs from corner j to corner j + 1 (unit): the edge to the next corner at j,
    # and minus the edge to the previous corner at j + 1
    edges, edge_ok = _unit(np.roll(pf, -1, axis=1) - pf)
    e1 = pf[:, 1] - pf[:, 0]
    e2 = pf[:, 2] - pf[:, 0]
    du1, dv1 = tf[:, 1, 0] - tf[:, 0, 0], tf[:, 1, 1] - tf[:, 0, 1]
    du2, dv2 = tf[:, 2, 0] - tf[:, 0, 0], tf[:, 2, 1] - tf[:, 0, 1]
    a, b = du1 * dv2, du2 * dv1
    det = a - b
    # Zero UV area, up to the rounding of the two products: no tangent from this triangle.
    good = np.isfinite(det) & (np.abs(det) > _UV_RELATIVE_EPS * (np.abs(a) + np.abs(b)))
    # Zero geometric area (coincident or collinear corners): no surface, and a corner angle of
    # pi at a middle vertex would give its meaningless tangent a large weight.
    _, ok_area = _unit(np.cross(edges[:, 0], edges[:, 1]), _REL_SQ)
    good &= edge_ok.all(axis=1) & ok_area
    orient = np.where(det < 0, -1.0, 1.0)
    # dP/du and dP/dv times |det| (the division only scales them, and may overflow), unit.
    t_face, ok_t = _unit((e1 * dv2[:, None] - e2 * dv1[:, None]) * orient[:, None])
    b_face, ok_b = _unit((e2 * du1[:, None] - e1 * du2[:, None]) * orient[:, None])
    good &= ok_t & ok_b

    nc = unit_n[f]  # (m, 3, 3) the normal at each corner
    # T_f in the corner normal's plane has squared length 1 - (N.T_f)^2 (MikkTSpace projects
    # each corner's tangent and normalises it before it averages).
    nt = np.einsum("fkc,fc->fk", nc, t_face)
    t_len_sq = 1.0 - nt * nt
    # Corner angles between the two edges leaving the corner, both projected onto the normal's
    # plane: with unit edges x, y: cos = (x.y - (N.x)(N.y)) / sqrt((1 - (N.x)^2)(1 - (N.y)^2)).
    to_prev = -np.roll(edges, 1, axis=1)
    nx = np.einsum("fkc,fkc->fk", nc, edges)
    ny = np.einsum("fkc,fkc->fk", nc, to_prev)
    xy = np.einsum("fkc,fkc->fk", edges, to_prev)
    x_len_sq, y_len_sq = 1.0 - nx * nx, 1.0 - ny * ny
    usable = (good[:, None] & (t_len_sq > _REL_SQ) & (x_len_sq > _REL_SQ) & (y_len_sq > _REL_SQ))
    cos = (xy - nx * ny) / np.sqrt(np.where(usable, x_len_sq * y_len_sq, 1.0))
    weight = np.where(usable, np.arccos(np.clip(cos, -1.0, 1.0)), 0.0)
    # the unit projected tangent times the weight = T_f * scale, less a multiple of N that the
    # final projection removes
    scale = weight / np.sqrt(np.where(usable, t_len_sq, 1.0))

    # Accumulate into 2n bins: vertex v's positive-orientation group is bin 2v, its negative one 2v+1.
    bins = (2 * f + (orient < 0)[:, None]).reshape(-1)
    size = 2 * n
    w_sum = np.bincount(bins, weights=weight.reshape(-1), minlength=size).reshape(n, 2)
    t_sum = np.empty((size, 3))
    b_sum = np.empty((size, 3))
    for c in range(3):  # the three components, not a loop over faces
        t_sum[:, c] = np.bincount(bins, weights=(scale * t_face[:, c:c + 1]).reshape(-1), minlength=size)
        b_sum[:, c] = np.bincount(bins, weights=(weight * b_face[:, c:c + 1]).reshape(-1), minlength=size)
    t_sum = t_sum.reshape(n, 2, 3)
    b_sum = b_sum.reshape(n, 2, 3)

    # Step 3 for both groups: Gram-Schmidt against N, normalise; a sum that cancelled (to a
    # 1e-8 fraction of its weight) has no direction.
    nn = unit_n[:, None, :]
    t_grp, t_grp_ok = _unit(_project_out(t_sum, nn), _REL_SQ * w_sum * w_sum)
    usable = t_grp_ok & (w_sum > 0)
    # Majority orientation: the usable group with the larger total angle. Ties go to the positive
    # group, also when rounding makes the sums differ (45 + 45 degrees against 90 on a seam).
    pick_neg = usable[:, 1] & (~usable[:, 0] | (w_sum[:, 1] > w_sum[:, 0] * (1.0 + _TIE_REL)))
    k = pick_neg.astype(np.int64)
    rows = np.arange(n)
    tangent = t_grp[rows, k]
    bsum = b_sum[rows, k]
    found = usable[rows, k]
    s = np.einsum("ij,ij->i", np.cross(unit_n, tangent), bsum)
    w = np.where(s > 0, 1.0, np.where(s < 0, -1.0, np.where(pick_neg, -1.0, 1.0)))
    return tangent, w, found
