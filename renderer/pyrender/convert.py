"""One frame's renderer scene from a pyrender scene: every visible mesh node's primitives as
`renderer.Mesh` instances in world space (instances expanded, points as camera-facing
squares), their materials mapped to Blinn-Phong, the lights converted, and the list of which
pyrender node each renderer instance came from (for SEG masks).

Nothing is stored on the pyrender objects but a converted texture, kept on the facade's own
`Texture` with the source it was made from, so a texture is decoded once, not once a frame."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import scene as rd_scene
from ..loading import pbr_to_blinn_phong
from ..texture import Texture as RendererTexture
from .constants import GLTF
from .light import renderer_lights
from .utils import warn_once

_WRAP = {GLTF.REPEAT: "repeat", GLTF.CLAMP_TO_EDGE: "clamp", GLTF.MIRRORED_REPEAT: "mirror"}
_FILTER = {GLTF.NEAREST: "nearest", GLTF.LINEAR: "bilinear", GLTF.NEAREST_MIPMAP_NEAREST: "trilinear",
           GLTF.LINEAR_MIPMAP_NEAREST: "trilinear", GLTF.NEAREST_MIPMAP_LINEAR: "trilinear",
           GLTF.LINEAR_MIPMAP_LINEAR: "trilinear"}


@dataclass
class FrameScene:
    """scene: the renderer Scene; nodes[i]: the pyrender node of renderer instance i."""
    scene: rd_scene.Scene
    nodes: list = field(default_factory=list)


@dataclass
class Options:
    """How a frame is converted. mode: "color", "flat" (unlit: FLAT), "seg" (only the nodes of
    `seg_nodes`, no materials) or "depth" (no materials); cull_back: the frame culls back faces
    (then double-sided materials get their triangles a second time, reversed, in colour
    modes); point_size: pixels; camera: the MatrixCamera; width, height: the viewport."""
    mode: str
    cull_back: bool
    point_size: float
    camera: object
    width: int
    height: int
    seg_nodes: object = None


def renderer_texture(texture):
    """The `renderer.Texture` of a facade `Texture`: its codes / 255 as linear values (pyrender
    0.1.45 does not sRGB-decode), its sampler's wrap modes and filter. Cached on the texture
    for as long as its source array is the same object."""
    if texture is None or texture.source is None:
        return None
    cached = getattr(texture, "_renderer_texture", None)
    if cached is not None and cached[0] is texture.source:
        return cached[1]
    source = texture.source
    if source.ndim == 2:
        source = np.repeat(source[:, :, None], 3, axis=2)
    elif source.shape[2] == 2:  # GB / RG data: not a colour, shown as grey of the first channel
        source = np.repeat(source[:, :, :1], 3, axis=2)
    sampler = texture.sampler
    made = RendererTexture(source, colorspace="linear",
                           wrap=(_WRAP.get(sampler.wrapS, "repeat"), _WRAP.get(sampler.wrapT, "repeat")),
                           filter=_FILTER.get(sampler.minFilter))
    texture._renderer_texture = (texture.source, made)
    return made


def renderer_material(material, mode: str):
    """The Blinn-Phong material of a pyrender material: glTF's mapping
    (`renderer.loading.pbr_to_blinn_phong`) of its base colour, metallic and roughness factors
    with its base-colour texture, and its alphaMode, alphaCutoff and base colour alpha; in "flat"
    mode kd = base colour alone (ka = ks = 0), which the frame lights with exactly 1 (see
    `flat_normals`)."""
    base, texture = material.base_color()
    texture = renderer_texture(texture)
    if mode == "flat":
        out = rd_scene.Material(ambient=(0, 0, 0), diffuse=np.asarray(base[:3], np.float64),
                                specular=(0, 0, 0), shininess=1.0, diffuse_texture=texture)
    else:
        metallic, roughness = material.metallic_roughness()
        out = pbr_to_blinn_phong(base, metallic, roughness, texture=texture)
    # glTF's alpha, as pyrender draws it: the base colour's alpha times the texture's
    out.alpha = float(np.clip(base[3], 0.0, 1.0)) if len(base) > 3 else 1.0
    out.alpha_mode = str(material.alphaMode).lower()
    out.alpha_cutoff = float(material.alphaCutoff)
    return out


def _faces(primitive) -> np.ndarray | None:
    """(m, 3) int64 triangles of a TRIANGLES, TRIANGLE_STRIP or TRIANGLE_FAN primitive, its
    indices or consecutive vertices; None for points and lines."""
    n = len(primitive.positions)
    order = (np.arange(n) if primitive.indices is None
             else np.rint(np.asarray(primitive.indices, np.float64)).astype(np.int64).reshape(-1))
    if primitive.mode == GLTF.TRIANGLES:
        return order[: len(order) // 3 * 3].reshape(-1, 3)
    if primitive.mode == GLTF.TRIANGLE_STRIP:
        k = np.arange(max(len(order) - 2, 0))
        faces = np.stack([order[k], order[k + 1], order[k + 2]], axis=1)
        faces[1::2] = faces[1::2][:, [1, 0, 2]]  # every other triangle of a strip turns round
        return faces
    if primitive.mode == GLTF.TRIANGLE_FAN:
        k = np.arange(1, max(len(order) - 1, 1))
        return np.stack([np.full(len(k), order[0]), order[k], order[k + 1]], axis=1)
    return None


def _instance_poses(node_pose, primitive) -> np.ndarray:
    """(k, 4, 4) float64 world poses of a primitive's instances under its node."""
    if primitive.poses is None:
        return node_pose[None]
    return node_pose[None] @ np.asarray(primitive.poses, np.float64)


def point_quads(points, colors, normals, camera, width: int, height: int, point_size: float):
    """Camera-facing squares of point_size x point_size pixels, one per world point (pyrender
    draws GL points that size), at the point's own eye depth, so that depth and SEG masks
    match a GL point's.

    points: (n, 3) float64 world; colors (n, 4) or None; normals (n, 3) world or None (then
    each square faces the eye: pyrender lights a point without normals as if facing the
    viewer). Returns (vertices (4k, 3), faces (2k, 3), colors (4k, 4) or None, normals (4k, 3))
    for the k points in front of the camera."""
    pose = camera.pose
    right, up, back = pose[:3, 0], pose[:3, 1], pose[:3, 2]
    depth = (pose[:3, 3] - points) @ back          # eye depth d = -z_eye
    keep = depth > 0 if camera.projection != "orthographic" else np.ones(len(points), bool)
    points, depth = points[keep], depth[keep]
    p = camera.matrix
    # A square of s pixels spans 2 s / W in NDC: s d / (P00 W) eye units either side of the
    # centre in perspective (x_ndc = P00 x / d), s / (P00 W) in orthographic.
    scale = depth if camera.projection != "orthographic" else np.ones_like(depth)
    hx = (point_size * scale / (p[0, 0] * width))[:, None]
    hy = (point_size * scale / (p[1, 1] * height))[:, None]
    corners = np.stack([points - hx * right - hy * up, points + hx * right - hy * up,
                        points + hx * right + hy * up, points - hx * right + hy * up], axis=1)
    k = len(points)
    base = 4 * np.arange(k)[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]], axis=1).reshape(-1, 3)
    if normals is not None:
        out_normals = np.repeat(normals[keep], 4, axis=0)
    elif camera.projection == "orthographic":
        out_normals = np.tile(back, (4 * k, 1))
    else:
        towards_eye = pose[:3, 3] - points
        out_normals = np.repeat(towards_eye / np.linalg.norm(towards_eye, axis=1, keepdims=True), 4, axis=0)
    out_colors = None if colors is None else np.repeat(colors[keep], 4, axis=0)
    return corners.reshape(-1, 3), faces, out_colors, out_normals


def _world(vectors, pose, normals=False):
    if vectors is None:
        return None
    m = pose[:3, :3]
    if normals:
        m = np.linalg.inv(m).T
        out = vectors @ m.T
        length = np.linalg.norm(out, axis=1, keepdims=True)
        return out / np.where(length == 0, 1.0, length)
    return vectors @ m.T + pose[:3, 3]


def frame_scene(scene, options: Options) -> FrameScene:
    """The renderer scene of one frame of the pyrender `scene` (see `Options`)."""
    mode = options.mode
    out = FrameScene(rd_scene.Scene(ambient=scene.ambient_light if mode == "color" else (0, 0, 0)))
    camera = options.camera
    if mode == "flat":
        # Unlit: every normal is the camera's back axis and one directional light shines
        # straight along -back with intensity 1, so n.l = 1 and L = kd x colour x texel.
        out.scene.add(rd_scene.DirectionalLight(-camera.pose[:3, 2], (1.0, 1.0, 1.0)))
    elif mode == "color":
        for node in scene.light_nodes:
            for light in renderer_lights(node.light, scene.get_pose(node)):
                out.scene.add(light)
    plain = rd_scene.Material(ambient=(0, 0, 0), diffuse=(1, 1, 1), specular=(0, 0, 0))
    for node in scene.mesh_nodes:
        if not node.mesh.is_visible:
            continue
        if mode == "seg" and node not in options.seg_nodes:
            continue
        node_pose = scene.get_pose(node)
        for primitive in node.mesh.primitives:
            shaded = mode in ("color", "flat")
            material = renderer_material(primitive.material, mode) if shaded else plain
            colors = primitive.color_0 if shaded else None
            uvs = primitive.texcoord_0 if (shaded and material.diffuse_texture is not None) else None
            faces = _faces(primitive)
            if faces is None and primitive.mode != GLTF.POINTS:
                warn_once("lines", "renderer.pyrender: line primitives (LINES, LINE_LOOP, "
                                   "LINE_STRIP) are not drawn")
                continue
            double = (shaded and options.cull_back and primitive.material.doubleSided)
            for pose in _instance_poses(node_pose, primitive):
                positions = np.asarray(primitive.positions, np.float64)
                if len(positions) == 0:
                    continue
                world = _world(positions, pose)
                normals = _world(None if primitive.normals is None else
                                 np.asarray(primitive.normals, np.float64), pose, normals=True)
                if faces is None:
                    vertices, tri, vcolors, normals = point_quads(
                        world, colors, normals, camera, options.width, options.height,
                        options.point_size)
                    vuvs = None
                else:
                    vertices, tri, vcolors, vuvs = world, faces, colors, uvs
                    if double:
                        tri = np.concatenate([tri, tri[:, ::-1]])
                if len(tri) == 0:
                    continue
                if mode == "flat":
                    normals = np.tile(camera.pose[:3, 2], (len(vertices), 1))
                mesh = rd_scene.Mesh(vertices, tri, normals=normals if shaded else None,
                                     uvs=vuvs, material=material,
                                     colors=None if vcolors is None else np.asarray(vcolors, np.float64))
                out.scene.add(mesh)
                out.nodes.append(node)
    return out
