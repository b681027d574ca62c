"""Regenerate the Blender alpha test files (tests/data/blender_alpha/README.md).

Run from anywhere (the files are written beside this script):

    blender -b --factory-startup --python-exit-code 1 --python tests/data/blender_alpha/make_files.py

Every file is written by Blender's own exporters: glTF (io_scene_gltf2, bpy.ops.export_scene.gltf)
and the C++ OBJ exporter (bpy.ops.wm.obj_export). The scenes are built in Blender's Z-up frame;
both exporters convert to Y-up (-Y forward), so a plane that faces Blender's -Y faces +Z in the
files, towards a camera on the +Z axis.
"""
import math
import os

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))


def reset():
    bpy.ops.wm.read_factory_settings(use_empty=True)


def image(name: str, rgba):
    """An RGBA PNG `name`.png beside this script from rgba (rows of (r, g, b, a) in [0, 1], row 0
    at the top of the picture); loaded back from the file, so that the exporters see a file
    image. Plain Python: Blender's Python need not have numpy."""
    h, w = len(rgba), len(rgba[0])
    img = bpy.data.images.new(name, w, h, alpha=True)
    img.pixels = [c for row in reversed(rgba) for texel in row for c in texel]  # Blender: bottom row first
    path = os.path.join(HERE, name + ".png")
    img.filepath_raw = path
    img.file_format = "PNG"
    img.save()
    bpy.data.images.remove(img)
    img = bpy.data.images.load(path)
    img.alpha_mode = "STRAIGHT"
    return img


def checker_rgba():
    """8 x 8: alpha 1 / 0 checker of 2 x 2 texel squares; opaque squares orange, the
    transparent ones' colour blue (seen only through bilinear filtering at the edges)."""
    return [[(0.95, 0.55, 0.15, 1.0) if (x // 2 + y // 2) % 2 == 0 else (0.1, 0.2, 0.9, 0.0)
             for x in range(8)] for y in range(8)]


def leaf_rgba():
    """16 x 16: a green leaf (an ellipse) whose alpha falls smoothly from 1 inside to 0 outside
    (so that blending sees alpha values between 0 and 1), with a lighter vein along the middle."""
    rows = []
    for j in range(16):
        y = (j + 0.5) / 8.0 - 1.0
        row = []
        for i in range(16):
            x = (i + 0.5) / 8.0 - 1.0
            r = math.sqrt((x / 0.9) ** 2 + (y / 0.55) ** 2)
            alpha = min(max((1.0 - r) / 0.35, 0.0), 1.0)
            vein = abs(y) < 0.08
            row.append((0.35 if vein else 0.15, 0.85 if vein else 0.55, 0.1, alpha))
        rows.append(row)
    return rows


def material(name: str, color, alpha: float = 1.0, img=None, alpha_from_image: bool = False,
             blend_method: str = "OPAQUE", alpha_threshold: float = 0.5):
    """A Principled BSDF material: base colour `color` (or the image's colour), alpha `alpha`
    (or the image's alpha output), Blender's blend mode and clip threshold."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*color, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.5
    bsdf.inputs["Alpha"].default_value = alpha
    if img is not None:
        tex = mat.node_tree.nodes.new("ShaderNodeTexImage")
        tex.image = img
        tex.interpolation = "Closest"
        mat.node_tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
        if alpha_from_image:
            mat.node_tree.links.new(tex.outputs["Alpha"], bsdf.inputs["Alpha"])
    mat.blend_method = blend_method
    if blend_method == "CLIP":
        mat.alpha_threshold = alpha_threshold
    if blend_method != "OPAQUE":
        mat.shadow_method = "CLIP" if blend_method == "CLIP" else "HASHED"
    return mat


def plane(name: str, size: float, location, mat, scale=(1.0, 1.0, 1.0)):
    """A size x size plane standing upright, facing Blender's -Y (the files' +Z)."""
    bpy.ops.mesh.primitive_plane_add(size=size, location=location, rotation=(math.pi / 2, 0.0, 0.0))
    obj = bpy.context.active_object
    obj.name = name
    obj.scale = scale
    obj.data.materials.append(mat)
    return obj


def export_glb(name: str):
    bpy.ops.export_scene.gltf(filepath=os.path.join(HERE, name + ".glb"), export_format="GLB",
                              export_cameras=False, export_lights=False, export_apply=True,
                              export_yup=True)


def export_obj(name: str, path_mode: str = "AUTO"):
    bpy.ops.wm.obj_export(filepath=os.path.join(HERE, name + ".obj"), export_materials=True,
                          export_selected_objects=False, export_uv=True, export_normals=True,
                          forward_axis="NEGATIVE_Z", up_axis="Y", path_mode=path_mode)


def glass_scene():
    """A half-transparent blue plane (Alpha 0.5, Blend) at the origin, in front of a larger
    opaque red plane 1 unit behind it (Blender y = +1, the files' z = -1), offset to the left so
    that part of the glass is over the background."""
    back = material("Wall", (0.8, 0.15, 0.1))
    glass = material("Glass", (0.2, 0.4, 0.9), alpha=0.5, blend_method="BLEND")
    plane("Wall", 2.0, (-0.6, 1.0, 0.0), back, scale=(1.2, 1.0, 1.0))
    plane("Glass", 1.6, (0.35, 0.0, 0.1), glass)


def main():
    reset()
    checker = image("checker", checker_rgba())
    cutout = material("Cutout", (1.0, 1.0, 1.0), img=checker, alpha_from_image=True,
                      blend_method="CLIP", alpha_threshold=0.4)
    plane("Cutout", 2.0, (0.0, 0.0, 0.0), cutout)
    export_glb("cutout")

    reset()
    glass_scene()
    export_glb("glass")
    export_obj("glass")

    reset()
    leaf_img = image("leaf", leaf_rgba())
    back = material("Backdrop", (0.85, 0.8, 0.7))
    leaf = material("Leaf", (1.0, 1.0, 1.0), img=leaf_img, alpha_from_image=True, blend_method="BLEND")
    plane("Backdrop", 2.6, (0.0, 1.0, 0.0), back)
    plane("Leaf", 2.0, (0.0, 0.0, 0.0), leaf)
    export_obj("leaf", path_mode="RELATIVE")
    print("blender_alpha: wrote", sorted(os.listdir(HERE)))


main()
