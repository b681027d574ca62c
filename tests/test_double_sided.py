"""Double-sided materials (Material(double_sided=True), glTF doubleSided): lit on both sides (the
back shaded with reversed normals) and never culled; single-sided ones culled when back-facing
under cull="back". Against the float64 ray caster at every shading frequency."""
from __future__ import annotations

import json

import numpy as np
import pytest

import renderer as rd
from reference_renderer import reference_render
from test_loading import write_gltf

W, H = 48, 48
CAMERA = rd.Camera(pose=np.eye(4), yfov=np.radians(60), znear=0.1)


def _open_box(double_sided: bool):
    """A box open towards the camera: its inner walls are the backs of its outward faces."""
    v = np.array([[x, y, z] for z in (-3.0, -6.0) for y in (-1.5, 1.5) for x in (-1.5, 1.5)])
    # outward-facing (counter-clockwise seen from outside) back, floor, ceiling and side walls
    faces = [[4, 6, 7], [4, 7, 5],  # back wall z = -6, facing -z
             [0, 4, 5], [0, 5, 1],  # floor y = -1.5, facing -y
             [2, 3, 7], [2, 7, 6],  # ceiling y = 1.5, facing +y
             [0, 2, 6], [0, 6, 4],  # left x = -1.5, facing -x
             [1, 5, 7], [1, 7, 3]]  # right x = 1.5, facing +x
    mat = rd.Material(ambient=(0.1, 0.1, 0.1), diffuse=(0.7, 0.6, 0.5), specular=(0.5, 0.5, 0.5),
                      shininess=20, double_sided=double_sided)
    scene = rd.Scene(ambient=(0.2, 0.2, 0.2), background=(0.0, 0.0, 0.3))
    scene.add(rd.Mesh(v, faces, material=mat))
    scene.add(rd.PointLight((0.3, 0.5, -1.0), (6, 6, 6)))
    return scene


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_two_sided_lighting_matches_the_ray_caster(shading):
    scene = _open_box(True)
    frame = rd.render(scene, CAMERA, W, H, shading=shading, aovs=("triangle_id", "normal"))
    ref = reference_render(scene, CAMERA, W, H, shading=shading, snap_bits=8)
    same = (frame.triangle_id == ref["triangle_id"]) & (ref["triangle_id"] >= 0)
    assert same.mean() > 0.7
    err = np.abs(frame.color.astype(np.float64) - ref["color"]).max(axis=2)
    assert err[same].max() < 2e-5, err[same].max()
    np.testing.assert_allclose(frame.normal[same], ref["normal"][same], atol=1e-6)
    # lit from inside: one-sided lighting would leave the inner walls at the ambient term
    one_sided = rd.render(_open_box(False), CAMERA, W, H, shading=shading)  # default AOVs: a shared variant
    assert (frame.color[same] - one_sided.color[same]).max() > 0.1


def test_cull_back_spares_double_sided_materials():
    for double_sided, drawn in ((False, False), (True, True)):
        frame = rd.render(_open_box(double_sided), CAMERA, W, H, cull="back", aovs=("triangle_id", "normal"))
        assert (frame.triangle_id >= 0).any() == drawn  # every wall is seen from behind


def test_gltf_double_sided(tmp_path):
    for flag in (True, False):
        path = write_gltf(tmp_path / f"d{flag}.gltf", materials=[{"name": "m", "doubleSided": flag}])
        doc = json.loads(open(path).read())
        doc["meshes"][0]["primitives"][0]["material"] = 0
        open(path, "w").write(json.dumps(doc))
        assert rd.Scene.load(path).meshes[0][0].material.double_sided is flag
