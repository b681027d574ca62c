"""The displacement scale's default: 0.5 % of each mesh's bounding-box diagonal (a height map has
no unit, so the height comes from the mesh), for the library and the command line alike."""
import os

import imageio.v3 as iio
import numpy as np
import pytest
import trimesh

import renderer as rd
from renderer import cli
from renderer.displacement import RELATIVE_SCALE, displace, displacement_scale
from test_displacement import height_texture, latlong_uv
from test_loading import SPOT


def sphere(radius, centre=(0.0, 0.0, 0.0), scale=None, height=0.5):
    """An icosphere of `radius` with normals and UVs, under a constant height map."""
    ico = trimesh.creation.icosphere(subdivisions=2)
    unit = np.array(ico.vertices, np.float64)
    unit /= np.linalg.norm(unit, axis=1, keepdims=True)
    material = rd.Material(displacement_texture=height_texture(np.full((4, 4), height)),
                           displacement_scale=scale)
    return rd.Mesh(unit * radius + centre, ico.faces, normals=unit, uvs=latlong_uv(unit),
                   material=material)


def test_the_default_is_half_a_percent_of_the_diagonal():
    assert RELATIVE_SCALE == 0.005
    assert rd.Material().displacement_scale is None
    box = rd.Mesh([[0, 0, 0], [3, 0, 0], [0, 4, 0], [0, 0, 12], [3, 4, 12]], [[0, 1, 2], [0, 2, 3]])
    assert displacement_scale(box) == pytest.approx(0.005 * 13.0)  # diagonal of 3 x 4 x 12
    box.material.displacement_scale = 0.25  # a given scale is used as it is, in model units
    assert displacement_scale(box) == 0.25
    assert displacement_scale(rd.Mesh(np.zeros((0, 3)), np.zeros((0, 3), int))) == 0.0


@pytest.mark.parametrize("radius, centre", [(1.0, (0, 0, 0)), (40.0, (100.0, -5.0, 3.0)), (0.01, (0, 1, 0))])
def test_default_displacement_follows_the_size_of_the_mesh(radius, centre):
    mesh = sphere(radius, centre)
    out = displace(mesh, target_edge=10 * radius)  # no refinement: the input's vertices, moved
    diagonal = np.linalg.norm(np.ptp(mesh.vertices, axis=0))
    moved = np.linalg.norm(out.vertices - np.asarray(centre), axis=1)
    # a constant height of 0.5 moves every vertex along its normal by 0.5 * 0.005 * diagonal
    np.testing.assert_allclose(moved, radius + 0.5 * RELATIVE_SCALE * diagonal, rtol=1e-12)


def test_a_given_scale_is_in_model_units():
    out = displace(sphere(10.0, scale=0.1, height=1.0), target_edge=100.0)
    np.testing.assert_allclose(np.linalg.norm(out.vertices, axis=1), 10.1, rtol=1e-12)


def test_a_shared_material_displaces_each_mesh_in_proportion():
    small, large = sphere(1.0), sphere(5.0)
    large.material = small.material
    a, b = displace(small, target_edge=10.0), displace(large, target_edge=50.0)
    lift_small = np.linalg.norm(a.vertices, axis=1) - 1.0
    lift_large = np.linalg.norm(b.vertices, axis=1) - 5.0
    np.testing.assert_allclose(lift_large / lift_small, 5.0, rtol=1e-6)


def test_the_cli_default_is_the_library_default(tmp_path, capsys):
    """`--displacement-map` without `--displacement-scale` renders Spot as the library does with
    the Material's default, at a height of 0.5 % of her diagonal (0.013 units, not 0.1)."""
    rivets = os.path.join(os.path.dirname(SPOT), "spot_rivets.png")
    out = tmp_path / "spot.png"
    argv = ["render", SPOT, "-o", out, "--size", "64x48", "--linear", "--view", "145,20",
            "--displacement-map", rivets]
    assert cli.main([str(a) for a in argv]) == 0, capsys.readouterr().err
    args = cli.build_parser().parse_args(cli._glue_negative_values([str(a) for a in argv]))
    assert args.displacement_scale is None
    scene = rd.Scene.load(SPOT)
    camera = cli._camera(args, scene, 64, 48)
    cli._apply_lighting(args, scene, camera)
    (mesh, _), = scene.meshes
    assert mesh.material.displacement_scale is None
    mesh.material.displacement_texture = rd.Texture(rivets, colorspace="linear")
    diagonal = np.linalg.norm(np.ptp(mesh.vertices, axis=0))
    assert displacement_scale(mesh) == pytest.approx(0.005 * diagonal) and 0.012 < displacement_scale(mesh) < 0.014
    frame = rd.render(scene, camera, 64, 48)
    expected = np.round(np.clip(frame.color, 0, 1) * 255).astype(np.uint8)
    np.testing.assert_array_equal(iio.imread(out), expected)
