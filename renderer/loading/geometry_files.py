"""The geometry formats PLY (ASCII and binary), STL (ASCII and binary) and OFF, read by trimesh.

They carry triangles (trimesh triangulates their polygons), PLY's vertex normals, vertex colours
and face colours, and no material: every mesh gets the default material. A file of points or
lines only is a SceneLoadError saying so.
"""
from __future__ import annotations

import io
import os
import warnings

import numpy as np

from ..scene import Material, Scene
from .errors import SceneLoadError, one_line
from .trimesh_scene import TrimeshConverter

#: Extension -> trimesh's file type, for the formats read through trimesh as geometry only.
TRIMESH_FORMATS = {".ply": "ply", ".stl": "stl", ".off": "off"}


def load_geometry_file(path: str, data: bytes, file_type: str,
                       default: Material | None) -> Scene:
    """The scene of a PLY, STL or OFF file (`file_type` "ply", "stl" or "off") whose bytes are
    `data`: triangles (its polygons triangulated by trimesh), PLY's vertex normals when its
    header lists nx, ny and nz, the default material (`default`, else `DEFAULT_MATERIAL`)."""
    import trimesh

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            loaded = trimesh.load(io.BytesIO(data), file_type=file_type, process=False,
                                  maintain_order=True)
    except Exception as exc:  # trimesh raises many types on malformed data
        raise SceneLoadError(f"{path}: malformed {file_type.upper()}: {one_line(exc)}") from None
    if isinstance(loaded, trimesh.Trimesh):
        tscene = trimesh.Scene()
        tscene.add_geometry(loaded, geom_name=os.path.basename(path))
    elif isinstance(loaded, trimesh.Scene):
        tscene = loaded
    else:  # a PointCloud or Path
        raise SceneLoadError(f"{path}: no triangles found (points or lines only)")
    for geom in tscene.geometry.values():
        if isinstance(geom, trimesh.Trimesh) and len(geom.vertices) and \
                not np.all(np.isfinite(np.asarray(geom.vertices))):
            raise SceneLoadError(f"{path}: vertex coordinates include NaN or Inf")
        if isinstance(geom, trimesh.Trimesh) and len(geom.faces) and \
                (geom.faces.min() < 0 or geom.faces.max() >= len(geom.vertices)):
            raise SceneLoadError(f"{path}: face indices out of range")
    ply_normals = ply_vertex_normals(data) if file_type == "ply" else None

    def file_normals(geom) -> bool:
        # PLY normals are the vertex element's nx, ny, nz, which trimesh keeps while the vertices
        # stay the file's (it splits vertices with several texture coordinates, and then drops
        # them); STL's facet normals are per face, and OFF has none trimesh reads
        return ply_normals is not None and ply_normals == len(geom.vertices)

    converter = TrimeshConverter(path, default)
    return converter.build(tscene, tscene.graph.nodes_geometry, file_normals)


def ply_vertex_normals(data: bytes) -> int | None:
    """The vertex count of a PLY file whose vertex element has the properties nx, ny and nz (as
    trimesh reads normals), from its header (ASCII, before ``end_header``, in every PLY
    encoding); None when it has no such normals or the header cannot be read."""
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        return None
    element, count, names = None, None, set()
    for line in data[:end].decode("latin-1").splitlines():
        words = line.split()
        if len(words) >= 3 and words[0] == "element":
            element = words[1]
            if element == "vertex":
                try:
                    count = int(words[2])
                except ValueError:
                    return None
        elif len(words) >= 3 and words[0] == "property" and element == "vertex":
            names.add(words[-1])
    return count if {"nx", "ny", "nz"} <= names else None
