"""The batch manifest (docs/batch.md#the-manifest): the issue's form parses, every field
normalises, and every bad line is refused with one clear line naming the manifest and the line
number, before anything renders (the command line exits 2 without starting a cluster)."""
from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from renderer import batch_cameras, batch_manifest
from renderer.batch_manifest import ManifestError, parse_manifest
from renderer.camera import Camera
from renderer.cli import main

ISSUE_LINE = ('{"scene": "scenes/spot/spot.obj", "views": {"orbit": {"n": 4, "elevation": 20}}, '
              '"size": [64, 64], "aovs": ["depth", "instance"]}')


def test_the_issue_form_parses():
    (job,) = parse_manifest(ISSUE_LINE)
    assert job.scene == os.path.abspath("scenes/spot/spot.obj")
    assert job.id == "spot" and (job.width, job.height) == (64, 64)
    assert job.aovs == ("depth", "instance")
    assert job.views == {"kind": "orbit", "args": {"n": 4, "elevation": 20.0}}
    assert job.names == ("0000", "0001", "0002", "0003")
    assert job.options == batch_manifest.RENDER_DEFAULTS
    cams = batch_cameras.cameras_for(job.views, np.array([[-1, -1, -1], [1, 1, 1.0]]), 64, 64)
    assert len(cams) == 4 and all(isinstance(c, Camera) for c in cams)


def test_defaults_are_in_the_spec_so_equal_lines_hash_equal():
    a = parse_manifest(ISSUE_LINE)[0]
    b = parse_manifest(ISSUE_LINE[:-1] + ', "shading": "phong", "msaa": 1}')[0]
    assert a.spec() == b.spec()
    c = parse_manifest(ISSUE_LINE[:-1] + ', "msaa": 4}')[0]
    assert c.spec() != a.spec()


def test_explicit_views_build_the_cameras_they_describe():
    K = [[40.0, 0, 15.5], [0, 44.0, 14.0], [0, 0, 1]]
    R = np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]])  # OpenCV camera looking down world -Z
    t = [0.0, 0.0, 5.0]
    line = {"scene": "a.obj", "size": [32, 32], "views": [
        {"name": "front", "eye": [0, 0, 5]},
        {"K": K, "R": R.tolist(), "t": t, "znear": 0.5, "zfar": 20},
        {"pose": np.eye(4).tolist(), "xmag": 2, "ymag": 2},
        {"eye": [3, 0, 0], "target": [0, 0, 0], "yfov": 30}]}
    (job,) = parse_manifest(json.dumps(line))
    assert job.names == ("front", "0001", "0002", "0003")
    bounds = np.array([[-1, -1, -1], [1, 1, 1.0]])
    front, intr, ortho, side = batch_cameras.cameras_for(job.views, bounds, 32, 32)
    assert np.allclose(front.position, [0, 0, 5]) and math.isclose(front.yfov, math.radians(45))
    assert np.allclose(intr.K(32, 32), K) and (intr.znear, intr.zfar) == (0.5, 20.0)
    assert np.allclose(intr.world_to_camera_cv(), np.concatenate([R, np.array(t)[:, None]], 1))
    assert ortho.projection == "orthographic" and ortho.xmag == 2
    assert math.isclose(side.yfov, math.radians(30))
    assert np.allclose(-side.pose[:3, 2], [-1, 0, 0])  # looks at the origin from +X
    # clip planes left out fit the bounds: the cube lies between them
    assert front.znear < 4 and front.zfar > 6


BAD_LINES = [
    ("{not json", "not valid JSON"),
    ("[1, 2]", "must be a JSON object"),
    ('{"views": {"orbit": {"n": 2}}, "size": [8, 8]}', '"scene"'),
    ('{"scene": "a.obj", "views": {"orbit": {"n": 2}}}', '"size" is required'),
    ('{"scene": "a.obj", "views": {"orbit": {"n": 2}}, "size": [0, 8]}', '"size" must be'),
    ('{"scene": "a.obj", "views": {"orbit": {"n": 2}}, "size": "64x64"}', '"size" is required'),
    ('{"scene": "a.obj", "size": [8, 8]}', '"views" is required'),
    ('{"scene": "a.obj", "views": {"spiral": {"n": 2}}, "size": [8, 8]}', "one generator"),
    ('{"scene": "a.obj", "views": {"orbit": {}}, "size": [8, 8]}', 'orbit needs "n"'),
    ('{"scene": "a.obj", "views": {"orbit": {"n": 0}}, "size": [8, 8]}', "n must lie in"),
    ('{"scene": "a.obj", "views": {"orbit": {"n": 2.5}}, "size": [8, 8]}', "whole number"),
    ('{"scene": "a.obj", "views": {"orbit": {"n": 2, "elevation": 95}}, "size": [8, 8]}',
     "elevation must lie in (-90, 90)"),
    ('{"scene": "a.obj", "views": {"orbit": {"n": 2, "elevaton": 20}}, "size": [8, 8]}',
     "did you mean 'elevation'"),
    ('{"scene": "a.obj", "views": {"orbit": {"n": 2}}, "size": [8, 8], "shadng": "flat"}',
     "did you mean 'shading'"),
    ('{"scene": "a.obj", "views": {"orbit": {"n": 2}}, "size": [8, 8], "shading": "toon"}',
     '"shading" must be one of flat, gouraud, phong'),
    ('{"scene": "a.obj", "views": {"orbit": {"n": 2}}, "size": [8, 8], "msaa": 3}', '"msaa" must be one of'),
    ('{"scene": "a.obj", "views": {"orbit": {"n": 2}}, "size": [8, 8], "aovs": ["depht"]}',
     "unknown buffer 'depht'"),
    ('{"scene": "a.obj", "views": {"orbit": {"n": 2}}, "size": [8, 8], "id": "../x"}', '"id" must be'),
    ('{"scene": "a.obj", "views": {"orbit": {"n": 2, "radius": NaN}}, "size": [8, 8]}',
     "NaN is not a number"),
    ('{"scene": "a.obj", "views": [], "size": [8, 8]}', "empty list"),
    ('{"scene": "a.obj", "views": [{"yfov": 40}], "size": [8, 8]}', "views[0]: place the camera"),
    ('{"scene": "a.obj", "views": [{"eye": [0, 0, 3], "yfov": 200}], "size": [8, 8]}',
     "views[0]: yfov is in degrees"),
    ('{"scene": "a.obj", "views": [{"eye": [0, 0, 3], "K": [[1, 0], [0, 1]]}], "size": [8, 8]}',
     "views[0]: K must be a list of 3 rows"),
    ('{"scene": "a.obj", "views": [{"eye": [0, 0, 3], "K": [[-5, 0, 4], [0, 5, 4], [0, 0, 1]]}], '
     '"size": [8, 8]}', "views[0]: fx must be a finite number > 0"),
    ('{"scene": "a.obj", "views": [{"eye": [0, 0, 3], "znear": 2, "zfar": 1}], "size": [8, 8]}',
     "views[0]: zfar must be > znear"),
    ('{"scene": "a.obj", "views": [{"R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}], "size": [8, 8]}',
     '"R" and "t" go together'),
    ('{"scene": "a.obj", "views": [{"eye": [0, 0, 3], "name": "a"}, {"eye": [0, 0, 4], "name": "a"}], '
     '"size": [8, 8]}', "view name 'a' is used twice"),
]


@pytest.mark.parametrize("line, expected", BAD_LINES)
def test_every_bad_line_is_one_clear_line(line, expected):
    text = '{"scene": "ok.obj", "views": {"orbit": {"n": 1}}, "size": [8, 8]}\n\n' + line + "\n"
    with pytest.raises(ManifestError) as info:
        parse_manifest(text, "m.jsonl")
    (message,) = info.value.errors
    assert message.startswith("m.jsonl:3: "), message  # the blank line 2 still counts
    assert expected in message, message
    assert "\n" not in message and len(message) < 300 and "Traceback" not in message


def test_duplicate_ids_and_empty_manifests():
    with pytest.raises(ManifestError, match=r"m.jsonl:2: scene id 'spot' is already line 1's"):
        parse_manifest(ISSUE_LINE + "\n" + ISSUE_LINE, "m.jsonl")
    with pytest.raises(ManifestError, match="no scenes"):
        parse_manifest("\n  \n", "m.jsonl")


def test_the_command_line_prints_each_bad_line_and_exits_2(tmp_path, capsys):
    manifest = tmp_path / "m.jsonl"
    manifest.write_text(ISSUE_LINE + "\n" + BAD_LINES[0][0] + "\n" + BAD_LINES[14][0] + "\n")
    out = tmp_path / "out"
    assert main(["batch", str(manifest), "--out", str(out)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == [f"renderer: error: {manifest}:2: not valid JSON: Expecting property name "
                   "enclosed in double quotes (column 2)",
                   f"renderer: error: {manifest}:3: \"shading\" must be one of flat, gouraud, "
                   "phong; got a string \"toon\""]
    assert not out.exists()  # nothing started


def test_command_line_usage_errors_are_one_line(tmp_path, capsys):
    manifest = tmp_path / "m.jsonl"
    manifest.write_text(ISSUE_LINE + "\n")
    cases = [
        (["batch", str(tmp_path / "missing.jsonl"), "--out", str(tmp_path / "o")], "manifest not found"),
        (["batch", str(manifest)], "--out"),
        (["batch", str(manifest), "--out", str(tmp_path / "o"), "--workers", "0"], "positive integer"),
        (["batch", str(manifest), "--out", str(tmp_path / "o"), "--scheduler", "tcp://x:1",
          "--workers", "2"], "with --scheduler"),
        (["batch", str(manifest), "--out", str(tmp_path / "o"), "--scheduler", "localhost"],
         "tcp://HOST:8786"),
        (["batch", str(manifest), "--out", str(manifest)], "not a folder"),
    ]
    for argv, expected in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("renderer: error: ") and expected in err[0], err
