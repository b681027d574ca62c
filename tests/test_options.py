"""The option vocabularies (renderer/options.py): the command line offers what the library
accepts, the codes are the kernels', and the CLI's AOV names map onto the library's."""
import argparse
import importlib

import pytest

import renderer as rd
from renderer import cli, options
from renderer.kernels import layout


def _choices(dest):
    render_parser = next(a for a in cli.build_parser()._actions
                         if isinstance(a, argparse._SubParsersAction)).choices["render"]
    return next(a for a in render_parser._actions if a.dest == dest).choices


@pytest.mark.parametrize("dest, vocabulary", [
    ("shading", options.SHADINGS), ("texture_filter", options.TEXTURE_FILTERS),
    ("visibility", options.VISIBILITIES), ("cull", options.CULLS), ("quality", options.QUALITIES),
    ("ssaa_filter", options.SSAA_FILTERS), ("msaa", options.MSAA_COUNTS)])
def test_the_cli_offers_the_library_vocabularies(dest, vocabulary):
    assert tuple(_choices(dest)) == tuple(vocabulary)


def test_the_library_uses_the_same_objects():
    render = importlib.import_module("renderer.render")  # the module, not rd.render
    for name in ("SHADINGS", "TEXTURE_FILTERS", "VISIBILITIES", "CULLS", "QUALITIES",
                 "SSAA_FILTERS", "MSAA_PATTERNS", "AOVS"):
        assert getattr(render, name) is getattr(options, name)


def test_codes_are_the_kernels():
    assert options.SHADINGS == {"flat": layout.SHADE_FLAT, "gouraud": layout.SHADE_GOURAUD,
                                "phong": layout.SHADE_PHONG}
    # The kernels' own table of filter names, by code.
    assert [layout.FILTER_NAMES[code] for code in options.TEXTURE_FILTERS.values()] == \
        list(options.TEXTURE_FILTERS)
    assert options.AOVS == {"depth": layout.AOV_DEPTH, "normal": layout.AOV_NORMAL,
                            "triangle_id": layout.AOV_ID, "instance": layout.AOV_ID,
                            "label": layout.AOV_ID, "alpha": layout.AOV_ALPHA}
    assert options.DEFAULT_AOVS == ("depth", "normal", "triangle_id")
    assert options.MSAA_COUNTS == (1, 2, 4, 8)
    assert all(len(options.MSAA_PATTERNS[n]) == n for n in options.MSAA_COUNTS)


def test_cli_aov_names_map_onto_the_library_names():
    assert list(options.CLI_AOVS) == ["depth", "normal", "id", "instance", "label"]
    # Coverage is the command line's --rgba, which writes it into the PNG, not a file of its own.
    assert list(options.CLI_AOVS.values()) == [name for name in options.AOVS if name != "alpha"]


def test_the_library_refuses_a_name_outside_the_vocabulary():
    scene, camera = rd.Scene(), rd.Camera()
    for kwargs in ({"shading": "toon"}, {"texture_filter": "box"}, {"visibility": "raytrace"},
                   {"cull": "front"}, {"quality": "draft"}, {"ssaa_filter": "gauss"},
                   {"msaa": 3}, {"aovs": ("id",)}):
        with pytest.raises(ValueError):
            rd.render(scene, camera, 8, 8, **kwargs)


def test_every_option_that_takes_a_value_glues_a_negative_number():
    """`--OPTION -1` reaches the option as its value, for every option that takes one; the list
    of those options is read from the parser, not written a second time."""
    value_options = cli._value_options(cli.build_parser())
    assert {"-o", "--output", "--eye", "--target", "--light", "--displacement-scale",
            "--env-rotate", "--size"} <= value_options
    assert not {"--linear", "--stats", "--all", "--help", "--version"} & value_options
    assert cli._glue_negative_values(["render", "--env-rotate", "-30", "--linear", "-1"]) == \
        ["render", "--env-rotate=-30", "--linear", "-1"]
