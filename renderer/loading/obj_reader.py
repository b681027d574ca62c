"""Reading Wavefront OBJ text: statements -> positions, texture coordinates, normals and
triangulated faces grouped by material. Materials (MTL) and the building of meshes are
`renderer.loading.mtl`'s and `renderer.loading.obj`'s; this module knows only the OBJ grammar.

What is accepted, as real exporters write it:
- ``v x y z`` (a fourth value, w, is ignored) and ``v x y z r g b`` (vertex colours, kept in
  `ObjData.colors`); ``vt u [v [w]]`` (w ignored, a missing v is 0); ``vn x y z``;
- faces ``f`` with ``a``, ``a/b``, ``a/b/c``, ``a//c`` corners, trailing slashes (``a/b/``,
  ``a//``) and relative (negative) indices, which count back from the statements read so far;
- triangles, quads (split along the diagonal that lies inside, so concave quads are right) and
  n-gons (ear clipping in the polygon's plane, concave ones included);
- ``g``, ``o``, ``s``, ``mtllib`` and ``usemtl``; ``l`` and ``p`` (lines and points) are
  skipped with a warning, and a file that has nothing else is refused.

Other statements (free-form curves and surfaces, ``vp``, ...) are skipped with one warning that
names their keywords. Faces that name a texture coordinate or a normal the file does not define
get one warning and that attribute is dropped for the whole file. Errors, where the data cannot
be used, name the file and the line: a vertex with fewer than 3 coordinates or a value that is
not a number, NaN or Inf, index 0, a relative index reaching before the first statement, a
positive vertex index beyond the file's vertices, a face with fewer than 3 corners.
"""
from __future__ import annotations

import math
import warnings

import numpy as np

#: Statements that are read, or deliberately ignored without a warning.
KNOWN_KEYWORDS = frozenset({"v", "vt", "vn", "f", "g", "o", "s", "mtllib", "usemtl", "l", "p"})


class ObjError(ValueError):
    """An OBJ statement whose data cannot be used; the message names the line."""


class ObjGroup:
    """The faces of one ``usemtl`` material (None: faces before any ``usemtl``), triangulated.

    corners (c, 3) int64: 0-based (position, texcoord, normal) indices of each face corner,
    -1 where the corner has none; triangles (t, 3) int64: indices into `corners`, in file order.
    """

    def __init__(self, material: str | None, corners: np.ndarray, triangles: np.ndarray):
        self.material = material
        self.corners = corners
        self.triangles = triangles


class ObjData:
    """A parsed OBJ file.

    positions (n, 3) float64; colors (n, 3) float64 or None (``v x y z r g b`` on every
    vertex); texcoords (m, 2) float64; normals (k, 3) float64; groups: list of `ObjGroup` in
    the order their materials are first used; mtllibs: the text after each ``mtllib``.
    """

    def __init__(self):
        self.positions = np.zeros((0, 3))
        self.colors: np.ndarray | None = None
        self.texcoords = np.zeros((0, 2))
        self.normals = np.zeros((0, 3))
        self.groups: list[ObjGroup] = []
        self.mtllibs: list[str] = []
        self.skipped_lines = 0  # `l` and `p` statements

    @property
    def triangle_count(self) -> int:
        return sum(len(g.triangles) for g in self.groups)


def parse_obj(lines: list, warn=None) -> ObjData:
    """Parse an OBJ file's statements. `lines` are the file's lines, stripped, with tabs as
    spaces and continuations joined (line numbers in messages are positions in this list,
    from 1). `warn(message)` receives the warnings. Raises `ObjError` (message
    "line N: ...")."""
    warn = warn or (lambda message: warnings.warn(message, stacklevel=3))
    statements = _Statements(lines)
    data = _read_regular(statements)
    if data is None:  # anything irregular or wrong: statement by statement, naming the line
        data = _read_careful(lines, warn)
    if statements.unknown:
        warn(f"skipped unsupported statements: {', '.join(sorted(statements.unknown))}")
    if statements.elements and data.groups:
        warn(f"skipped {statements.elements} line and point elements (triangles only)")
    data.skipped_lines = statements.elements
    return data


class _Statements:
    """The file's lines sorted by keyword, in one pass: the rows of v, vt, vn and f (text after
    the keyword), where each usemtl starts (the number of f rows before it) and what is
    skipped."""

    def __init__(self, lines: list):
        v, vt, vn, f = [], [], [], []
        self.v, self.vt, self.vn, self.f = v, vt, vn, f
        self.usemtl: list[tuple[int, str]] = []
        self.mtllibs: list[str] = []
        self.unknown: set = set()
        self.elements = 0
        self.irregular = False  # a v, vt, vn or f statement the row lists would miss
        for ln in lines:
            head = ln[:2]
            if head == "v ":
                v.append(ln[2:])
            elif head == "f ":
                f.append(ln[2:])
            elif head == "vt" and ln[2:3] == " ":
                vt.append(ln[3:])
            elif head == "vn" and ln[2:3] == " ":
                vn.append(ln[3:])
            elif not ln or ln[0] == "#":
                continue
            else:
                key, _, rest = ln.partition(" ")
                if key == "usemtl":
                    self.usemtl.append((len(f), rest.strip()))
                elif key == "mtllib":
                    self.mtllibs.append(rest.strip())
                elif key in ("l", "p"):
                    self.elements += 1
                elif key in ("v", "vt", "vn", "f"):
                    self.irregular = True
                elif key not in KNOWN_KEYWORDS:
                    self.unknown.add(key)


def _numbers(rows: list, need: int, most: int) -> np.ndarray | None:
    """(len(rows), most) float64 of whitespace-separated numbers, NaN-padded where a row has
    fewer than `most`; None when a row has fewer than `need`, a value is not a number or a
    used value is not finite."""
    if not rows:
        return np.zeros((0, most))
    counts = np.fromiter(map(len, map(str.split, rows)), dtype=np.int64, count=len(rows))
    if counts.min() < need:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            vals = np.fromstring(" ".join(rows), sep=" ", dtype=np.float64)
        except ValueError:
            return None
    if vals.size != counts.sum():
        return None
    if counts.min() == counts.max() and counts[0] >= most:
        out = vals.reshape(len(rows), -1)[:, :most]
        present = np.isfinite(out)
    else:
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        cols = np.arange(most)
        take = np.minimum(starts[:, None] + cols[None, :], vals.size - 1)
        given = cols[None, :] < counts[:, None]
        out = np.where(given, vals[take], np.nan)
        present = np.isfinite(out) | ~given
    if not present.all():
        return None  # a NaN or Inf among the values used: the careful pass names its line
    return out


def _read_regular(st: _Statements) -> ObjData | None:
    """The common case, vectorised: every corner of the same layout, positive indices in
    range. None when anything needs the careful pass."""
    if st.irregular:
        return None
    v = _numbers(st.v, 3, 6)
    vt = _numbers(st.vt, 1, 2)
    vn = _numbers(st.vn, 3, 3)
    if v is None or vt is None or vn is None:
        return None
    data = ObjData()
    data.mtllibs = st.mtllibs
    data.positions = np.ascontiguousarray(v[:, :3])
    if len(v) and not np.isnan(v[:, 5]).any():
        data.colors = np.ascontiguousarray(v[:, 3:6])
    data.texcoords = np.nan_to_num(vt, nan=0.0)
    data.normals = vn
    if not st.f:
        return data
    f = st.f
    counts = np.fromiter(map(len, map(str.split, f)), dtype=np.int64, count=len(f))
    if counts.min() < 3:
        return None
    first = f[0].split()[0]
    fields = first.count("/") + 1
    double = "//" in first
    if fields > 3 or first.endswith("/"):
        return None
    joined = " ".join(f)
    total = int(counts.sum())
    # every corner has the first corner's layout (a/b/c, a//c, a/b or a): checked on the totals
    if joined.count("/") != total * (fields - 1) or joined.count("//") != (total if double else 0):
        return None
    joined = joined.replace("//", " ") if double else joined.replace("/", " ")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            idx = np.fromstring(joined, sep=" ", dtype=np.int64)
        except ValueError:
            return None
    width = fields - 1 if double else fields
    if idx.size != total * width:
        return None
    idx = idx.reshape(total, width)
    if idx.size and idx.min() <= 0:
        return None  # relative or zero indices
    slots = [0] + ([2] if double else [1, 2][: width - 1])
    limits = (len(v), len(vt), len(vn))
    corners = np.full((total, 3), -1, dtype=np.int64)
    for col, slot in enumerate(slots):
        if idx[:, col].max() > limits[slot]:
            return None
        corners[:, slot] = idx[:, col] - 1
    _group(data, corners, counts, st.usemtl)
    return data


def _read_careful(lines: list, warn) -> ObjData:
    """Statement by statement: resolves relative indices, accepts every corner layout, and
    names the line of the first error."""
    pos, col, tex, nrm = [], [], [], []
    flat: list[tuple[int, int, int]] = []
    counts: list[int] = []
    usemtl: list[tuple[int, str]] = []
    mtllibs: list[str] = []
    max_v = (0, 0)  # (index, line): positive indices may point forward, so check them at the end
    missing = {1: None, 2: None}  # slot -> first line naming an undefined vt / vn

    def fail(lineno, msg):
        raise ObjError(f"line {lineno}: {msg}")

    def number(text, lineno, what):
        try:
            x = float(text)
        except ValueError:
            fail(lineno, f"{what} is not a number: {text!r}")
        if not math.isfinite(x):
            fail(lineno, f"{what} is NaN or Inf")
        return x

    for lineno, line in enumerate(lines, 1):
        if not line or line[0] == "#":
            continue
        parts = line.split()
        key = parts[0]
        if key == "v":
            if len(parts) < 4:
                fail(lineno, f"vertex with {len(parts) - 1} coordinates (need x y z)")
            try:
                xyz = [float(p) for p in parts[1:4]]
            except ValueError:
                fail(lineno, f"vertex coordinate is not a number: {' '.join(parts[1:4])!r}")
            if not all(map(math.isfinite, xyz)):
                fail(lineno, f"vertex {len(pos) + 1} has a NaN or Inf coordinate")
            pos.append(xyz)
            col.append([float(p) for p in parts[4:7]] if len(parts) >= 7 else None)
        elif key == "vt":
            if len(parts) < 2:
                fail(lineno, "texture coordinate without values")
            uv = [number(p, lineno, "texture coordinate") for p in parts[1:3]]
            tex.append(uv if len(uv) == 2 else [uv[0], 0.0])
        elif key == "vn":
            if len(parts) < 4:
                fail(lineno, f"normal with {len(parts) - 1} components (need x y z)")
            nrm.append([number(p, lineno, "normal component") for p in parts[1:4]])
        elif key == "f":
            if len(parts) < 4:
                fail(lineno, f"face with {len(parts) - 1} vertices (need at least 3)")
            defined = (len(pos), len(tex), len(nrm))
            for ref in parts[1:]:
                fields = ref.split("/")
                if len(fields) > 3 or fields[0] == "":
                    fail(lineno, f"malformed face vertex {ref!r}")
                corner = [-1, -1, -1]
                for slot, field in enumerate(fields):
                    if field == "":
                        continue
                    try:
                        i = int(field)
                    except ValueError:
                        fail(lineno, f"face index is not an integer: {ref!r}")
                    what = ("vertex", "texture coordinate", "normal")[slot]
                    if i == 0:
                        fail(lineno, f"{what} index 0 is invalid (OBJ indices start at 1)")
                    if i < 0:
                        if -i > defined[slot]:
                            if slot == 0:
                                fail(lineno, f"relative {what} index {i} is out of range "
                                             f"({defined[slot]} defined before this line)")
                            missing[slot] = missing[slot] or lineno
                            continue
                        i = defined[slot] + i + 1
                    elif slot == 0 and i > max_v[0]:
                        max_v = (i, lineno)
                    corner[slot] = i - 1
                flat.append(tuple(corner))
            counts.append(len(parts) - 1)
        elif key == "usemtl":
            usemtl.append((len(counts), line.partition(" ")[2].strip()))
        elif key == "mtllib":
            mtllibs.append(line.partition(" ")[2].strip())
    if max_v[0] > len(pos):
        n = len(pos)
        fail(max_v[1], f"vertex index {max_v[0]} is out of range "
                       f"(the file has {n} {'vertex' if n == 1 else 'vertices'})")
    corners = np.array(flat, dtype=np.int64).reshape(-1, 3)
    for slot, defined, what in ((1, len(tex), "texture coordinates"), (2, len(nrm), "normals")):
        beyond = corners[:, slot] >= defined
        if missing[slot] or beyond.any():
            first = missing[slot] or _line_of_corner(lines, int(np.argmax(beyond)))
            warn(f"line {first}: faces name {what} the file does not define; "
                 f"the {what} are dropped")
            corners[:, slot] = -1
    data = ObjData()
    data.mtllibs = mtllibs
    data.positions = np.array(pos, dtype=np.float64).reshape(-1, 3)
    if pos and all(c is not None for c in col):
        data.colors = np.array(col, dtype=np.float64)
    data.texcoords = np.array(tex, dtype=np.float64).reshape(-1, 2)
    data.normals = np.array(nrm, dtype=np.float64).reshape(-1, 3)
    _group(data, corners, np.array(counts, dtype=np.int64), usemtl)
    return data


def _line_of_corner(lines: list, k: int) -> int:
    """The line number of the face holding flat corner k (for a message)."""
    seen = 0
    for lineno, line in enumerate(lines, 1):
        if line[:2] == "f ":
            seen += len(line.split()) - 1
            if seen > k:
                return lineno
    return len(lines)


def _group(data: ObjData, corners: np.ndarray, counts: np.ndarray, usemtl: list) -> None:
    """Triangulate the faces (corner counts `counts`) and split them into material groups:
    one group per material name, in first-use order, faces in file order."""
    if len(counts) == 0:
        return
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    triangles, face_of = triangulate(data.positions, corners[:, 0], starts, counts)
    # the material of each face: the last usemtl before it
    names: list[str | None] = [None]
    bounds = [0]
    for n_before, name in usemtl:
        bounds.append(n_before)
        names.append(name)
    face_material = np.searchsorted(np.array(bounds[1:], dtype=np.int64),
                                    np.arange(len(counts)), side="right")
    tri_material = face_material[face_of]
    ks, first = np.unique(tri_material, return_index=True)
    by_name: dict = {}
    for k in ks[np.argsort(first)].tolist():
        by_name.setdefault(names[k], []).append(k)
    # One stable sort by group instead of a pass over every triangle per group: a file with
    # 20,000 usemtl groups is linear, not quadratic.
    group_of = np.zeros(len(names), dtype=np.int64)
    for g, group_ks in enumerate(by_name.values()):
        group_of[group_ks] = g
    tri_group = group_of[tri_material]
    order = np.argsort(tri_group, kind="stable")  # file order within each group
    ends = np.searchsorted(tri_group[order], np.arange(len(by_name) + 1))
    for g, name in enumerate(by_name):
        data.groups.append(ObjGroup(name, corners, triangles[order[ends[g]:ends[g + 1]]]))


def triangulate(positions: np.ndarray, vidx: np.ndarray, starts: np.ndarray,
                counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Triangles of polygons given as runs of corners.

    positions (n, 3) float64; vidx (c,) int64: the position of each corner; starts, counts
    (f,) int64: each polygon's first corner and corner count. Returns (triangles (t, 3) int64
    of corner indices, face (t,) int64: the polygon of each triangle), in polygon order and
    keeping each polygon's winding. Quads are split along the diagonal that lies inside;
    larger polygons are ear-clipped in their own plane."""
    tris = []
    faces = []
    tri3 = counts == 3
    quad = counts == 4
    big = counts > 4
    if tri3.any():
        s = starts[tri3]
        tris.append(np.stack([s, s + 1, s + 2], 1))
        faces.append(np.flatnonzero(tri3))
    if quad.any():
        s = starts[quad]
        p = positions[vidx[s[:, None] + np.arange(4)[None, :]]]
        # Split 0-2 unless its two triangles face opposite ways: the quad is then concave at
        # corner 1 or 3, and the 1-3 diagonal is the one inside.
        n1 = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        n2 = np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 0])
        other = np.einsum("ij,ij->i", n1, n2) < 0.0
        a = np.where(other, s + 1, s)
        b = np.where(other, s + 2, s + 1)
        c = np.where(other, s + 3, s + 2)
        d = np.where(other, s, s + 3)
        both = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
        tris.append(both)
        qf = np.flatnonzero(quad)
        faces.append(np.concatenate([qf, qf]))
    for f in np.flatnonzero(big).tolist():
        s = int(starts[f])
        local = ear_clip(positions[vidx[s:s + int(counts[f])]])
        tris.append(local + s)
        faces.append(np.full(len(local), f, dtype=np.int64))
    triangles = np.concatenate(tris).astype(np.int64)
    face = np.concatenate(faces).astype(np.int64)
    order = np.argsort(face, kind="stable")  # polygons in file order
    return triangles[order], face[order]


def ear_clip(points: np.ndarray) -> np.ndarray:
    """(n - 2, 3) int64 triangles of the simple polygon `points` ((n, 3) float64, in order),
    keeping its winding; ears are clipped in the plane of the polygon's Newell normal. A
    polygon with no ear left (self-intersecting or degenerate) is finished as a fan."""
    n = len(points)
    nx = ny = nz = 0.0
    for i in range(n):
        x0, y0, z0 = points[i]
        x1, y1, z1 = points[(i + 1) % n]
        nx += (y0 - y1) * (z0 + z1)
        ny += (z0 - z1) * (x0 + x1)
        nz += (x0 - x1) * (y0 + y1)
    axis = int(np.argmax(np.abs([nx, ny, nz])))
    keep = [k for k in range(3) if k != axis]
    pts = points[:, keep].tolist()
    sign = 1.0 if (nx, ny, nz)[axis] >= 0.0 else -1.0
    if axis == 1:  # dropping y flips the handedness of (z, x) -> (x, z)
        sign = -sign

    def cross(a, b, c):
        return ((pts[b][0] - pts[a][0]) * (pts[c][1] - pts[a][1])
                - (pts[b][1] - pts[a][1]) * (pts[c][0] - pts[a][0])) * sign

    def inside(p, a, b, c):
        return cross(a, b, p) >= 0.0 and cross(b, c, p) >= 0.0 and cross(c, a, p) >= 0.0

    ring = list(range(n))
    out = []
    guard = 0
    while len(ring) > 3 and guard < n * n:
        guard += 1
        m = len(ring)
        for j in range(m):
            a, b, c = ring[j - 1], ring[j], ring[(j + 1) % m]
            if cross(a, b, c) <= 0.0:
                continue  # reflex or flat corner: not an ear
            if any(inside(q, a, b, c) for q in ring if q not in (a, b, c)):
                continue
            out.append((a, b, c))
            del ring[j]
            break
        else:
            break
    for j in range(1, len(ring) - 1):  # the last triangle, or a fan of what could not be clipped
        out.append((ring[0], ring[j], ring[j + 1]))
    return np.array(out, dtype=np.int64).reshape(-1, 3)
