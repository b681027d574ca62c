"""A seeded fuzz campaign over OBJ, MTL, glTF and GLB files (issue 12, point 10).

Valid files are generated, then mutated: bytes flipped, cut or repeated, hostile tokens put in
place of numbers and names (1e300, -1, nan, 9999, ../x.png, /dev/zero ...), glTF values replaced
by values of the wrong type or range. Every case is held to the command line's contract: it
renders (exit 0, a valid PNG), or it exits 2 with exactly one `renderer: error:` line (after any
`renderer: warning:` lines) and no output file; never a traceback, never exit 1, never a hang
(an alarm per case). Most cases run in-process through `main`, a few as real processes.
"""
from __future__ import annotations

import copy
import json
import os
import signal
import struct
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from renderer.cli import main

SEED = 20261216
CASES_PER_KIND = 50
CASE_SECONDS = 60  # the alarm: a case slower than this is a hang (most take a few milliseconds;
# a case whose file needs a kernel variant not yet compiled waits for that compile, which took
# more than 20 s on a loaded 2-core machine)
SIZE = "32x32"

HOSTILE_TOKENS = ["1e300", "-1e300", "-1", "0", "nan", "inf", "9999", "4294967296", "-0", "1e-300",
                  "../x.png", "/dev/zero", "/etc/passwd", "fifo", "VEC7", "", "x", "9" * 400]
HOSTILE_VALUES = [None, -1, 0, 9999, 2 ** 40, 1e300, -1e300, float("nan"), "VEC7", "", "../x.png",
                  "/dev/zero", [], {}, [1, 2], {"a": 1}, True, 0.5, "fifo", [1e300] * 16]


# ------------------------------------------------------------------------------------------------
# valid seeds


def obj_seed(rng) -> tuple[str, str]:
    n = int(rng.integers(1, 4))
    lines = ["mtllib m.mtl"]
    for k in range(n):
        lines += [f"v {k} 0 0", f"v {k + 1} 0 0", f"v {k} 1 0", f"v {k + 1} 1 0",
                  f"vt 0 0", f"vt 1 0", f"vt 0 1", f"vt 1 1", "vn 0 0 1"]
        b = 4 * k
        lines += [f"usemtl m{k % 2}", f"f {b + 1}/{b + 1}/1 {b + 2}/{b + 2}/1 {b + 4}/{b + 4}/1 {b + 3}/{b + 3}/1"]
    mtl = "newmtl m0\nKd 0.8 0.2 0.2\nKa 0.1 0.1 0.1\nmap_Kd x.png\nnewmtl m1\nKd 0.2 0.8 0.2\nNs 10\nnorm x.png\n"
    return "\n".join(lines) + "\n", mtl


def gltf_seed(rng) -> tuple[dict, bytes]:
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], np.float32)
    uv = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], np.float32)
    idx = np.array([0, 1, 2, 2, 1, 3], np.uint32)
    blob = pos.tobytes() + uv.tobytes() + idx.tobytes()
    doc = {
        "asset": {"version": "2.0"}, "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"children": [1], "translation": [0.0, 0.0, -1.0]},
                  {"mesh": 0, "rotation": [0.0, 0.0, 0.0, 1.0], "scale": [1.0, 1.0, 1.0]}],
        "meshes": [{"name": "quad", "primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1},
                                                    "indices": 2, "material": 0, "mode": 4}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [1, 0.5, 0.5, 1],
                                                "baseColorTexture": {"index": 0},
                                                "metallicFactor": 0.2, "roughnessFactor": 0.5}}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"wrapS": 10497, "wrapT": 33071, "minFilter": 9987}],
        "images": [{"uri": "x.png"}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5125, "count": 6, "type": "SCALAR"}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                        {"buffer": 0, "byteOffset": 48, "byteLength": 32},
                        {"buffer": 0, "byteOffset": 80, "byteLength": 24}],
        "buffers": [{"byteLength": len(blob), "uri": "b.bin"}],
    }
    if rng.random() < 0.3:
        doc["cameras"] = [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}}]
        doc["nodes"].append({"camera": 0, "translation": [0.5, 0.5, 3.0]})
        doc["scenes"][0]["nodes"].append(2)
    if rng.random() < 0.3:
        doc["extensions"] = {"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": 5.0}]}}
        doc["nodes"][0]["extensions"] = {"KHR_lights_punctual": {"light": 0}}
    return doc, blob


def glb_bytes(doc: dict, blob: bytes) -> bytes:
    doc = dict(doc, buffers=[{"byteLength": len(blob)}])
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    blob += b"\0" * (-len(blob) % 4)
    body = struct.pack("<I4s", len(js), b"JSON") + js + struct.pack("<I4s", len(blob), b"BIN\0") + blob
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


# ------------------------------------------------------------------------------------------------
# mutations


def mutate_text(rng, text: str) -> str:
    """Token-level and byte-level damage to an OBJ, MTL or glTF JSON text."""
    for _ in range(int(rng.integers(1, 4))):
        choice = rng.random()
        tokens = text.split(" ")
        if choice < 0.5 and len(tokens) > 1:
            k = int(rng.integers(len(tokens)))
            tokens[k] = str(rng.choice(HOSTILE_TOKENS)) + ("\n" if tokens[k].endswith("\n") else "")
            text = " ".join(tokens)
        elif choice < 0.7 and text:
            a = int(rng.integers(len(text)))
            b = min(len(text), a + int(rng.integers(1, 40)))
            text = text[:a] + text[b:]
        elif choice < 0.85 and text:
            a = int(rng.integers(len(text)))
            b = min(len(text), a + int(rng.integers(1, 80)))
            text = text[:b] + text[a:b] * int(rng.integers(1, 4)) + text[b:]
        else:
            lines = text.split("\n")
            extra = ["usemtl nowhere", "mtllib ../outside.mtl", "map_Kd /dev/zero", "f 1 2 3 4 5 6",
                     "f -1 -2 -3", "v 1 2", "f 1/9/9 2/9/9 3/9/9", "l 1 2", "vp 1 2", "g", "s off"]
            lines.insert(int(rng.integers(len(lines) + 1)), str(rng.choice(extra)))
            text = "\n".join(lines)
    return text


def _containers(value, out):
    if isinstance(value, dict):
        out.append(value)
        for v in value.values():
            _containers(v, out)
    elif isinstance(value, list):
        out.append(value)
        for v in value:
            _containers(v, out)
    return out


def mutate_doc(rng, doc: dict) -> dict:
    """Replace, delete or add values anywhere in a glTF document."""
    doc = copy.deepcopy(doc)
    for _ in range(int(rng.integers(1, 4))):
        containers = _containers(doc, [])
        target = containers[int(rng.integers(len(containers)))]
        value = copy.deepcopy(HOSTILE_VALUES[int(rng.integers(len(HOSTILE_VALUES)))])
        if isinstance(target, dict) and target:
            key = list(target)[int(rng.integers(len(target)))]
            if rng.random() < 0.2:
                del target[key]
            else:
                target[key] = value
        elif isinstance(target, list) and target:
            target[int(rng.integers(len(target)))] = value
        elif rng.random() < 0.3:
            doc["extensionsRequired"] = [str(rng.choice(["EXT_foo", "KHR_draco_mesh_compression",
                                                         "KHR_texture_transform"]))]
    if rng.random() < 0.1:  # a deep chain
        depth = int(rng.integers(100, 3000))
        doc["nodes"] = [{"children": [i + 1]} for i in range(depth)] + [{"mesh": 0}]
        doc["scenes"] = [{"nodes": [0]}]
    if rng.random() < 0.1:
        prims = doc.get("meshes", [{}])[0].get("primitives") if isinstance(doc.get("meshes"), list) and \
            doc["meshes"] and isinstance(doc["meshes"][0], dict) else None
        if isinstance(prims, list) and prims and isinstance(prims[0], dict):
            prims[0]["mode"] = int(rng.integers(0, 8))
    return doc


def mutate_bytes(rng, data: bytes) -> bytes:
    data = bytearray(data)
    for _ in range(int(rng.integers(1, 6))):
        if not data:
            break
        k = int(rng.integers(len(data)))
        if rng.random() < 0.7:
            data[k] = int(rng.integers(256))
        else:
            del data[k:k + int(rng.integers(1, 64))]
    return bytes(data)


# ------------------------------------------------------------------------------------------------
# the cases


def write_case(folder, kind: str, rng) -> str:
    os.makedirs(folder, exist_ok=True)
    Image.new("RGB", (4, 4), (200, 40, 40)).save(os.path.join(folder, "x.png"))
    if not os.path.exists(os.path.join(folder, "fifo")):
        os.mkfifo(os.path.join(folder, "fifo"))
    if kind == "obj":
        obj, mtl = obj_seed(rng)
        if rng.random() < 0.6:
            obj = mutate_text(rng, obj)
        if rng.random() < 0.6:
            mtl = mutate_text(rng, mtl)
        with open(os.path.join(folder, "s.obj"), "w") as fh:
            fh.write(obj)
        with open(os.path.join(folder, "m.mtl"), "w") as fh:
            fh.write(mtl)
        return os.path.join(folder, "s.obj")
    doc, blob = gltf_seed(rng)
    if rng.random() < 0.8:
        doc = mutate_doc(rng, doc)
    if kind == "gltf":
        with open(os.path.join(folder, "b.bin"), "wb") as fh:
            fh.write(blob if rng.random() < 0.8 else mutate_bytes(rng, blob))
        text = json.dumps(doc)
        if rng.random() < 0.3:
            text = mutate_text(rng, text)
        with open(os.path.join(folder, "s.gltf"), "w") as fh:
            fh.write(text)
        return os.path.join(folder, "s.gltf")
    data = glb_bytes(doc, blob)
    if rng.random() < 0.4:
        data = mutate_bytes(rng, data)
    with open(os.path.join(folder, "s.glb"), "wb") as fh:
        fh.write(data)
    return os.path.join(folder, "s.glb")


def check_contract(code: int, err: str, out: str, label: str) -> None:
    lines = [ln for ln in err.splitlines()
             if ln.strip() and not ln.startswith(("renderer: compiling ", "renderer: compiled "))]
    assert "Traceback" not in err, f"{label}: {err}"
    assert code in (0, 2), f"{label}: exit {code}: {err}"
    assert all(ln.startswith(("renderer: warning: ", "renderer: error: ")) for ln in lines), f"{label}: {err}"
    if code == 0:
        assert not any(ln.startswith("renderer: error: ") for ln in lines), f"{label}: {err}"
        with Image.open(out) as im:
            assert im.size == (32, 32) and im.format == "PNG", label
    else:
        errors = [ln for ln in lines if ln.startswith("renderer: error: ")]
        assert len(errors) == 1 and lines[-1] == errors[0], f"{label}: {err}"
        assert not os.path.exists(out), f"{label}: an output file was left"


class _Hang(Exception):
    pass


def _alarm(signum, frame):
    raise _Hang()


@pytest.mark.parametrize("kind", ["obj", "gltf", "glb"])
def test_fuzz_in_process(tmp_path, capsys, kind):
    rng = np.random.default_rng([SEED, ["obj", "gltf", "glb"].index(kind)])
    previous = signal.signal(signal.SIGALRM, _alarm)
    outcomes = {0: 0, 2: 0}
    try:
        for case in range(CASES_PER_KIND):
            scene = write_case(str(tmp_path / f"c{case}"), kind, rng)
            out = str(tmp_path / f"c{case}" / "out.png")
            label = f"{kind} case {case} ({scene})"
            signal.alarm(CASE_SECONDS)
            try:
                code = main(["render", scene, "-o", out, "--size", SIZE])
            except _Hang:
                pytest.fail(f"{label}: no answer within {CASE_SECONDS} s")
            finally:
                signal.alarm(0)
            _, err = capsys.readouterr()
            check_contract(code, err, out, label)
            outcomes[code] += 1
    finally:
        signal.signal(signal.SIGALRM, previous)
    # the campaign exercises both outcomes: the mutations neither all fail nor all pass
    assert outcomes[0] > 0 and outcomes[2] > 0, outcomes


def test_fuzz_in_subprocesses(tmp_path):
    """A few cases as real processes: the same contract, with a wall-clock timeout."""
    rng = np.random.default_rng([SEED, 99])
    for case, kind in enumerate(["obj", "gltf", "glb"]):
        scene = write_case(str(tmp_path / f"p{case}"), kind, rng)
        out = str(tmp_path / f"p{case}" / "out.png")
        proc = subprocess.run([sys.executable, "-m", "renderer", "render", scene, "-o", out, "--size", SIZE],
                              capture_output=True, text=True, timeout=120)
        check_contract(proc.returncode, proc.stderr, out, f"subprocess {kind} case {case}")
