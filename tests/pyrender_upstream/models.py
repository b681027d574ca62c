"""Stand-ins for the model files pyrender's unit tests load (examples/models/fuze.obj,
drill.obj, wood.obj, WaterBottle.glb and tests/data/fuze.obj, WaterBottle.glb, Duck.glb).
Neither the pyrender sdist nor the wheel ships them, so they are generated here: shapes of
about the same size, with the same kinds of visuals (a textured OBJ, a PBR glTF with base
colour, emissive and metallic-roughness textures, a duck texture whose texel (100, 100) is the
test's yellow). wood.obj is pyrender's own 0.6 x 0.6 quad, written out here. Everything is
deterministic, so bench/pyrender_reference.py (which renders them with the real pyrender) and
the tests see the same geometry.

`write_models(root)` writes the files under root; `offscreen_scene(pyrender, root)` builds the
scene of pyrender's tests/unit/test_offscreen.py with whichever pyrender module is passed."""
from __future__ import annotations

import io
import os

import numpy as np

WOOD_OBJ = """mtllib ./wood.obj.mtl

v -0.300000 -0.300000 0.000000
v 0.300000 -0.300000 0.000000
v -0.300000 0.300000 0.000000
v 0.300000 0.300000 0.000000
vn 0.000000 0.000000 1.000000
vn 0.000000 0.000000 1.000000
vn 0.000000 0.000000 1.000000
vn 0.000000 0.000000 1.000000
vt 0.000000 0.000000
vt 1.000000 0.000000
vt 0.000000 1.000000
vt 1.000000 1.000000

usemtl material_0
f 1/1/1 2/2/2 4/4/4
f 1/1/1 4/4/4 3/3/3
"""


def _image(seed: int, size: int = 128, channels: int = 3) -> np.ndarray:
    """A deterministic (size, size, channels) uint8 texture: smooth stripes plus a checker."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:size, 0:size] / size
    base = rng.uniform(0.2, 0.9, size=channels)
    check = ((np.floor(x * 8) + np.floor(y * 8)) % 2)[..., None]
    img = base * (0.6 + 0.3 * check + 0.1 * np.sin(12 * x)[..., None])
    return np.clip(img * 255, 0, 255).astype(np.uint8)


def _cylindrical_uv(mesh) -> np.ndarray:
    v = mesh.vertices
    z = (v[:, 2] - v[:, 2].min()) / max(np.ptp(v[:, 2]), 1e-9)
    return np.c_[(np.arctan2(v[:, 1], v[:, 0]) / (2 * np.pi)) % 1.0, z]


def _textured(mesh, seed: int):
    import trimesh
    from PIL import Image

    mesh.visual = trimesh.visual.TextureVisuals(uv=_cylindrical_uv(mesh), image=Image.fromarray(_image(seed)))
    return mesh


def fuze():
    """A textured bottle-sized capsule (the Fuze bottle is about 0.07 x 0.07 x 0.2)."""
    import trimesh
    return _textured(trimesh.creation.capsule(height=0.13, radius=0.035, count=[24, 24]), 1)


def drill():
    """A drill-sized body: a box handle under a horizontal cylinder, one mesh."""
    import trimesh
    handle = trimesh.creation.box(extents=(0.04, 0.05, 0.12))
    handle.apply_translation((0.0, 0.0, 0.06))
    body = trimesh.creation.cylinder(radius=0.035, height=0.18, sections=32)
    body.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (0, 1, 0)))
    body.apply_translation((0.03, 0.0, 0.14))
    return _textured(trimesh.util.concatenate([handle, body]), 2)


def bottle_scene():
    """A trimesh.Scene of one PBR-textured bottle (y up, as the glTF WaterBottle is)."""
    import trimesh
    from PIL import Image

    m = trimesh.creation.cylinder(radius=0.04, height=0.2, sections=32)
    m.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, (1, 0, 0)))
    material = trimesh.visual.material.PBRMaterial(
        baseColorTexture=Image.fromarray(_image(3, channels=4)),
        emissiveTexture=Image.fromarray(_image(4)), emissiveFactor=[1.0, 1.0, 1.0],
        metallicRoughnessTexture=Image.fromarray(_image(5)), metallicFactor=1.0, roughnessFactor=1.0)
    v = m.vertices
    uv = np.c_[(np.arctan2(v[:, 2], v[:, 0]) / (2 * np.pi)) % 1.0, (v[:, 1] + 0.1) / 0.2]
    m.visual = trimesh.visual.TextureVisuals(uv=uv, material=material)
    return trimesh.Scene(geometry={"WaterBottle": m})


def duck_scene():
    """A trimesh.Scene of one textured mesh whose base-colour texel (100, 100) is
    (255, 189, 0, 255), the colour pyrender's test_duck reads from Duck.glb."""
    import trimesh
    from PIL import Image

    img = np.zeros((256, 256, 4), np.uint8)
    img[...] = (255, 189, 0, 255)
    m = trimesh.creation.icosphere(subdivisions=2, radius=0.5)
    uv = np.c_[(m.vertices[:, 0] + 0.5), (m.vertices[:, 1] + 0.5)]
    material = trimesh.visual.material.PBRMaterial(baseColorTexture=Image.fromarray(img))
    m.visual = trimesh.visual.TextureVisuals(uv=uv, material=material)
    return trimesh.Scene(geometry={"Duck": m})


def _write_obj(mesh, folder: str, name: str) -> None:
    from trimesh.exchange.obj import export_obj

    text, files = export_obj(mesh, include_texture=True, return_texture=True,
                             mtl_name=f"{name}.mtl")
    with open(os.path.join(folder, name), "w") as fh:
        fh.write(text)
    # trimesh names every OBJ's texture material_0.png: give each model its own.
    stem = name.split(".")[0]
    renamed = {f: (f if f.endswith(".mtl") else f"{stem}_{f}") for f in files}
    for file_name, data in files.items():
        if file_name.endswith(".mtl"):
            for old, new in renamed.items():
                if old != new:
                    data = data.replace(old.encode(), new.encode())
        with open(os.path.join(folder, renamed[file_name]), "wb") as fh:
            fh.write(data)


def write_models(root: str) -> None:
    """Write examples/models/{fuze,drill,wood}.obj (+ materials, textures), WaterBottle.glb and
    tests/data/{fuze.obj, WaterBottle.glb, Duck.glb} under `root`."""
    from PIL import Image

    models = os.path.join(root, "examples", "models")
    data = os.path.join(root, "tests", "data")
    for folder in (models, data):
        os.makedirs(folder, exist_ok=True)
        _write_obj(fuze(), folder, "fuze.obj")
        bottle_scene().export(os.path.join(folder, "WaterBottle.glb"))
    _write_obj(drill(), models, "drill.obj")
    with open(os.path.join(models, "wood.obj"), "w") as fh:
        fh.write(WOOD_OBJ)
    with open(os.path.join(models, "wood.obj.mtl"), "w") as fh:
        fh.write("newmtl material_0\nmap_Kd wood_uv.png\n")
    Image.fromarray(_image(6)).save(os.path.join(models, "wood_uv.png"))
    duck_scene().export(os.path.join(data, "Duck.glb"))


CAMERA_POSE = np.array([
    [0.0, -np.sqrt(2) / 2, np.sqrt(2) / 2, 0.5],
    [1.0, 0.0, 0.0, 0.0],
    [0.0, np.sqrt(2) / 2, np.sqrt(2) / 2, 0.4],
    [0.0, 0.0, 0.0, 1.0],
])
# The IntrinsicsCamera of the comparison: non-square pixels and an off-centre principal
# point for a 640 x 480 viewport, about the PerspectiveCamera's field of view.
INTRINSICS = dict(fx=420.0, fy=440.0, cx=331.3, cy=228.6)


def offscreen_scene(pyrender, root: str, camera: str = "perspective", seed: int = 0):
    """(scene, mesh_nodes) of pyrender's test_offscreen.py scene, built with the module
    `pyrender` (the real one or the facade) from the models under `root` (`write_models`);
    camera "perspective" (the test's) or "intrinsics" (INTRINSICS). The random colours come
    from `seed`; depth and masks do not depend on them."""
    import trimesh

    rng = np.random.default_rng(seed)
    models = os.path.join(root, "examples", "models")
    fuze_trimesh = trimesh.load(os.path.join(models, "fuze.obj"))
    fuze_mesh = pyrender.Mesh.from_trimesh(fuze_trimesh)
    drill_trimesh = trimesh.load(os.path.join(models, "drill.obj"))
    drill_mesh = pyrender.Mesh.from_trimesh(drill_trimesh)
    drill_pose = np.eye(4)
    drill_pose[0, 3] = 0.1
    drill_pose[2, 3] = -np.min(drill_trimesh.vertices[:, 2])
    wood_trimesh = trimesh.load(os.path.join(models, "wood.obj"))
    wood_mesh = pyrender.Mesh.from_trimesh(wood_trimesh)
    bottle_gltf = trimesh.load(os.path.join(models, "WaterBottle.glb"))
    bottle_trimesh = bottle_gltf.geometry[list(bottle_gltf.geometry.keys())[0]]
    bottle_mesh = pyrender.Mesh.from_trimesh(bottle_trimesh)
    bottle_pose = np.array([[1.0, 0.0, 0.0, 0.1], [0.0, 0.0, -1.0, -0.16],
                            [0.0, 1.0, 0.0, 0.13], [0.0, 0.0, 0.0, 1.0]])
    boxv_trimesh = trimesh.creation.box(extents=0.1 * np.ones(3))
    boxv_trimesh.visual.vertex_colors = rng.uniform(size=boxv_trimesh.vertices.shape)
    boxv_mesh = pyrender.Mesh.from_trimesh(boxv_trimesh, smooth=False)
    boxf_trimesh = trimesh.creation.box(extents=0.1 * np.ones(3))
    boxf_trimesh.visual.face_colors = rng.uniform(size=boxf_trimesh.faces.shape)
    poses = np.tile(np.eye(4), (2, 1, 1))
    poses[0, :3, 3] = np.array([-0.1, -0.10, 0.05])
    poses[1, :3, 3] = np.array([-0.15, -0.10, 0.05])
    boxf_mesh = pyrender.Mesh.from_trimesh(boxf_trimesh, poses=poses, smooth=False)
    points = trimesh.creation.icosphere(radius=0.05).vertices
    points_mesh = pyrender.Mesh.from_points(points, colors=rng.uniform(size=points.shape))
    direc_l = pyrender.DirectionalLight(color=np.ones(3), intensity=1.0)
    spot_l = pyrender.SpotLight(color=np.ones(3), intensity=10.0,
                                innerConeAngle=np.pi / 16, outerConeAngle=np.pi / 6)
    if camera == "perspective":
        cam = pyrender.PerspectiveCamera(yfov=(np.pi / 3.0))
    else:
        cam = pyrender.IntrinsicsCamera(**INTRINSICS)
    scene = pyrender.Scene(ambient_light=np.array([0.02, 0.02, 0.02]))
    nodes = [pyrender.Node(mesh=fuze_mesh, translation=np.array([0.1, 0.15, -np.min(fuze_trimesh.vertices[:, 2])])),
             pyrender.Node(mesh=boxv_mesh, translation=np.array([-0.1, 0.10, 0.05])),
             pyrender.Node(mesh=boxf_mesh)]
    for node in nodes:
        scene.add_node(node)
    nodes.append(scene.add(drill_mesh, pose=drill_pose))
    nodes.append(scene.add(bottle_mesh, pose=bottle_pose))
    nodes.append(scene.add(wood_mesh))
    scene.add(direc_l, pose=CAMERA_POSE)
    scene.add(spot_l, pose=CAMERA_POSE)
    nodes.append(scene.add(points_mesh))
    scene.add(cam, pose=CAMERA_POSE)
    return scene, nodes
