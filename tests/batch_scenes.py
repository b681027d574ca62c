"""Small scene files and manifests for the batch tests: untextured OBJ files (their kernel
variant is the one most tests compile already), written into a test's folder."""
from __future__ import annotations

import json
import os

import numpy as np

FACES = ((0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3))
BIG = ((0.0, 0.0, 0.0), 1.0)  # centre, half side
SMALL = ((1.6, 0.6, 0.0), 0.4)


def cube_vertices(centre, half) -> np.ndarray:
    """(8, 3) float64 corners of an axis-aligned cube, in the order FACES index them."""
    return np.array([(centre[0] + half * x, centre[1] + half * y, centre[2] + half * z)
                     for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=np.float64)


def write_two_cubes(folder, name: str = "two_cubes") -> str:
    """An OBJ with two instances (materials "red" and "blue"): a cube of side 2 at the origin
    and a smaller one beside it. Returns its path."""
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, f"{name}.mtl"), "w") as fh:
        fh.write("newmtl red\nKd 0.8 0.2 0.2\nnewmtl blue\nKd 0.2 0.3 0.8\n")
    lines = [f"mtllib {name}.mtl"]
    for k, ((centre, half), mtl) in enumerate(((BIG, "red"), (SMALL, "blue"))):
        lines += [f"o {mtl}", f"usemtl {mtl}"]
        lines += ["v %.9g %.9g %.9g" % tuple(p) for p in cube_vertices(centre, half)]
        lines += ["f " + " ".join(str(8 * k + i + 1) for i in quad) for quad in FACES]
    path = os.path.join(folder, f"{name}.obj")
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    return path


def write_manifest(path, entries) -> str:
    """A manifest of `entries` (dicts), one JSON line each. Returns its path."""
    with open(path, "w") as fh:
        for entry in entries:
            fh.write(json.dumps(entry) + "\n")
    return str(path)


def snapshot(folder) -> dict:
    """{relative path: (inode, mtime_ns, size)} of every file under `folder`."""
    out = {}
    for root, _, files in os.walk(folder):
        for name in files:
            path = os.path.join(root, name)
            st = os.stat(path)
            out[os.path.relpath(path, folder)] = (st.st_ino, st.st_mtime_ns, st.st_size)
    return out
