"""renderer.image_decode: the Radiance RGBE decoder against values worked out by hand from the
format's formula (value = mantissa * 2^(exponent - 136), exponent 0 is black) on files written
byte by byte here, the committed sky against a reference decode, and the OpenEXR reader on
files that the OpenEXR library itself writes.

The sky's reference is the SHA-256 of its float32 RGB pixels as OpenCV 4.14 decoded them
(renderer's reader until it was replaced); imagecodecs 2026.3 decodes the file to the same
bytes.
"""
from __future__ import annotations

import ast
import hashlib
import os
import subprocess
import sys

import numpy as np
import pytest

from renderer import image_decode as dec

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SKY = os.path.join(ROOT, "scenes", "sky", "sky_latlong.hdr")
SKY_SHA256 = "08a50769ea0446e79f99b93cd870de9f0f629e4d2edb4d51784b7871996305de"
HEADER = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n"

# Pixels (R, G, B, E) and their values by hand: 2^(129 - 136) = 1/128, 2^0 = 1, and so on.
TABLE = [
    ((128, 64, 32, 129), (1.0, 0.5, 0.25)),
    ((255, 0, 1, 136), (255.0, 0.0, 1.0)),
    ((200, 100, 7, 0), (0.0, 0.0, 0.0)),                # exponent 0: black, whatever the mantissa
    ((1, 2, 3, 1), (2.0 ** -135, 2.0 ** -134, 3 * 2.0 ** -135)),   # float32 subnormals, exact
    ((255, 128, 1, 255), (255 * 2.0 ** 119, 2.0 ** 126, 2.0 ** 119)),
    ((16, 48, 80, 140), (256.0, 768.0, 1280.0)),
    ((3, 5, 9, 128), (3 / 256, 5 / 256, 9 / 256)),
    ((0, 0, 0, 0), (0.0, 0.0, 0.0)),
]


def rle_scanline(rgbe_row, runs_of):
    """One run-length-encoded scanline of (W, 4) RGBE bytes; `runs_of(channel)` gives that
    channel's runs as (kind, length): "same" repeats one byte, "copy" copies bytes as they are."""
    w = len(rgbe_row)
    out = bytearray([2, 2, w >> 8, w & 0xFF])
    for c in range(4):
        values, at = [int(v) for v in rgbe_row[:, c]], 0
        for kind, n in runs_of(c):
            chunk = values[at:at + n]
            if kind == "same":
                assert len(set(chunk)) == 1 and 1 <= n <= 127
                out += bytes([128 + n, chunk[0]])
            else:
                assert 1 <= n <= 128
                out += bytes([n] + chunk)
            at += n
        assert at == w
    return bytes(out)


def write(tmp_path, name, body, resolution):
    path = tmp_path / name
    path.write_bytes(HEADER + resolution + b"\n" + body)
    return str(path)


def table_image(width):
    """(2, width, 4) RGBE pixels: row 0 the TABLE repeated, row 1 the TABLE reversed."""
    pix = np.array([p for p, _ in TABLE], np.uint8)
    val = np.array([v for _, v in TABLE], np.float64)
    k = np.arange(width) % len(TABLE)
    return (np.stack([pix[k], pix[::-1][k]]), np.stack([val[k], val[::-1][k]]))


# ------------------------------------------------------------------------------------------------
# Radiance RGBE


def test_flat_pixels_decode_to_the_hand_table(tmp_path):
    rgbe, want = table_image(len(TABLE))
    path = write(tmp_path, "flat.hdr", rgbe.tobytes(), b"-Y 2 +X 8")
    got = dec.read_radiance(path)
    assert got.dtype == np.float32 and got.shape == (2, 8, 3)
    np.testing.assert_array_equal(got, want.astype(np.float32))  # exact, row 0 first
    np.testing.assert_array_equal(by_formula(rgbe), want)  # the helper the other tests use
    assert got[1, 3, 2] == np.float32(2.0 ** 119) and got[0, 3, 0] == np.float32(2.0 ** -135)


def by_formula(rgbe):
    """RGBE bytes (..., 4) -> float64 values by the formula, for pixels not in TABLE."""
    rgbe = np.asarray(rgbe, np.float64)
    scale = np.where(rgbe[..., 3] == 0, 0.0, 2.0 ** (rgbe[..., 3] - 136))
    return rgbe[..., :3] * scale[..., None]


def test_run_length_encoded_scanlines(tmp_path):
    # 40 pixels wide; each channel a mix of repeats and copies.
    rgbe, _ = table_image(40)
    rgbe[:, 2:32, 3] = 136  # a run of 30 equal exponents
    rgbe[0, :, 1] = 7       # row 0's green: one repeat of the whole width

    def runs_row0(c):
        return {1: [("same", 40)], 3: [("copy", 1), ("copy", 1), ("same", 30), ("copy", 8)]}.get(
            c, [("copy", 40)])

    def runs_row1(c):
        return [("copy", 2), ("same", 30), ("copy", 8)] if c == 3 else [("copy", 20), ("copy", 20)]

    body = rle_scanline(rgbe[0], runs_row0) + rle_scanline(rgbe[1], runs_row1)
    got = dec.read_radiance(write(tmp_path, "rle.hdr", body, b"-Y 2 +X 40"))
    np.testing.assert_array_equal(got, by_formula(rgbe).astype(np.float32))
    flat = dec.read_radiance(write(tmp_path, "flat.hdr", rgbe.tobytes(), b"-Y 2 +X 40"))
    np.testing.assert_array_equal(got, flat)


def test_literal_of_128_and_repeat_of_127(tmp_path):
    width = 255
    rgbe = np.zeros((1, width, 4), np.uint8)
    rgbe[0, :, 0] = np.arange(width)           # 128 copied bytes, then 127 more
    rgbe[0, :128, 1], rgbe[0, 128:, 1] = 10, 20  # two repeats: 127 + 1, then 127
    rgbe[0, :, 3] = 136
    runs = {0: [("copy", 128), ("copy", 127)], 1: [("same", 127), ("same", 1), ("same", 127)],
            2: [("same", 127), ("same", 127), ("same", 1)], 3: [("same", 127), ("same", 127),
                                                                 ("copy", 1)]}
    got = dec.read_radiance(write(tmp_path, "long.hdr", rle_scanline(rgbe[0], runs.get),
                                  b"-Y 1 +X 255"))
    np.testing.assert_array_equal(got[0, :, 0], np.arange(width, dtype=np.float32))
    np.testing.assert_array_equal(got[0, :, 1], np.where(np.arange(width) < 128, 10, 20))
    assert not got[0, :, 2].any()


def test_flat_after_an_encoded_scanline_and_narrow_images(tmp_path):
    # As in Radiance's reader: the first scanline without the 2, 2 header starts flat pixels.
    rgbe, want = table_image(8)
    body = rle_scanline(rgbe[0], lambda c: [("copy", 8)]) + rgbe[1].tobytes()
    got = dec.read_radiance(write(tmp_path, "mixed.hdr", body, b"-Y 2 +X 8"))
    np.testing.assert_array_equal(got, want.astype(np.float32))
    # Below 8 pixels wide scanlines are always flat, even when they start with 2, 2.
    narrow = np.array([[[2, 2, 0, 136], [1, 1, 1, 137]]], np.uint8)
    got = dec.read_radiance(write(tmp_path, "narrow.hdr", narrow.tobytes(), b"-Y 1 +X 2"))
    np.testing.assert_array_equal(got, [[[2, 2, 0], [2, 2, 2]]])


def test_header_variants(tmp_path):
    rgbe, want = table_image(8)
    path = tmp_path / "h.hdr"
    path.write_bytes(b"#?RGBE\n# a comment\nEXPOSURE=2.0\nGAMMA=1.0\nFORMAT=32-bit_rle_rgbe\n\n"
                     b"-Y 2 +X 8\n" + rgbe.tobytes())
    # EXPOSURE is not applied, as before.
    np.testing.assert_array_equal(dec.read_radiance(str(path)), want.astype(np.float32))


@pytest.mark.parametrize("body, resolution, match", [
    (lambda r: r.tobytes()[:-5], b"-Y 2 +X 8", "truncated at scanline 1"),
    (lambda r: rle_scanline(r[0], lambda c: [("copy", 8)])[:-3], b"-Y 2 +X 8", "truncated"),
    (lambda r: bytes([2, 2, 0, 9]) + r.tobytes(), b"-Y 2 +X 8", "scanline 0 is 9 wide, not 8"),
    (lambda r: bytes([2, 2, 0, 8, 0]) + (bytes([8]) + bytes(8)) * 4, b"-Y 1 +X 8", "length 0"),
    (lambda r: bytes([2, 2, 0, 8, 128 + 12, 1, 128 + 20, 1]), b"-Y 1 +X 8", "crosses a channel"),
    (lambda r: bytes([2, 2, 0, 8, 128 + 127, 1]), b"-Y 1 +X 8", "overflows scanline 0"),
    (lambda r: r.tobytes(), b"+Y 2 +X 8", "orientation '\\+Y 2 \\+X 8' is not supported"),
    (lambda r: r.tobytes(), b"-Y 8 -X 2", "orientation"),
    (lambda r: r.tobytes(), b"+X 8 -Y 2", "orientation"),
])
def test_corrupt_or_unsupported_pixels(tmp_path, body, resolution, match):
    rgbe, _ = table_image(8)
    path = write(tmp_path, "bad.hdr", body(rgbe), resolution)
    with pytest.raises(ValueError, match=f"cannot read image {path}: .*{match}"):
        dec.read_radiance(path)


def test_committed_sky_matches_the_reference_decode():
    sky = dec.read_radiance(SKY)
    assert sky.dtype == np.float32 and sky.shape == (512, 1024, 3) and sky.flags.c_contiguous
    assert hashlib.sha256(sky.tobytes()).hexdigest() == SKY_SHA256
    # The first scanline's first runs (bytes ff 26, ff 59, ff d9, ff 80 after the 02 02 04 00
    # header) are R = 0x26 = 38, G = 0x59 = 89, B = 0xd9 = 217 with exponent 0x80 = 128.
    np.testing.assert_array_equal(sky[0, 0], np.array([38, 89, 217]) / 256.0)
    assert sky.max() == 41.75 and sky.min() == np.float32(0.079589844)


def test_sky_through_environment_and_texture():
    import renderer as rd

    sky = dec.read_radiance(SKY)
    env = rd.Environment(SKY, format="latlong")
    np.testing.assert_array_equal(env.image, sky)
    np.testing.assert_array_equal(rd.Texture(SKY).texels, sky[::-1])  # textures: bottom row first


# ------------------------------------------------------------------------------------------------
# OpenEXR, written by the OpenEXR library


def exr(tmp_path, name, channels, **header):
    import OpenEXR

    head = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    head.update(header)
    path = tmp_path / name
    OpenEXR.File(head, dict(channels)).write(str(path))  # (it turns the values into Channels)
    return str(path)


RNG = np.random.default_rng(11)
H, W = 4, 6


def plane(dtype=np.float32, scale=10.0):
    return (RNG.random((H, W)) * scale).astype(dtype)


@pytest.mark.parametrize("dtype", [np.float16, np.float32])
@pytest.mark.parametrize("names", ["RGB", "RGBA"])
def test_exr_rgb_and_rgba(tmp_path, dtype, names):
    chans = {c: plane(dtype) for c in names}
    got = dec.read_hdr(exr(tmp_path, "c.exr", chans), "OpenEXR")
    assert got.dtype == np.float32 and got.shape == (H, W, len(names))
    for k, c in enumerate(names):  # half floats widen exactly
        np.testing.assert_array_equal(got[:, :, k], chans[c].astype(np.float32))


@pytest.mark.parametrize("dtype", [np.float16, np.float32])
def test_exr_grey(tmp_path, dtype):
    y, a = plane(dtype), plane(dtype, 1.0)
    got = dec.read_openexr(exr(tmp_path, "y.exr", {"Y": y}))
    assert got.shape == (H, W)
    np.testing.assert_array_equal(got, y.astype(np.float32))
    got = dec.read_openexr(exr(tmp_path, "ya.exr", {"Y": y, "A": a}))
    np.testing.assert_array_equal(got, np.stack([y, a], axis=2).astype(np.float32))
    depth = dec.read_openexr(exr(tmp_path, "z.exr", {"Z": y}))  # a depth map reads as grey
    np.testing.assert_array_equal(depth, y.astype(np.float32))


def test_exr_luminance_chroma(tmp_path):
    y = plane(np.float16, 4.0)
    ry, by = plane(np.float16, 0.5) - 0.25, plane(np.float16, 0.5) - 0.25
    a = plane(np.float16, 1.0)
    got = dec.read_openexr(exr(tmp_path, "yc.exr", {"Y": y, "RY": ry, "BY": by, "A": a}))
    yy, r_y, b_y = (v.astype(np.float64) for v in (y, ry, by))
    r, b = (r_y + 1) * yy, (b_y + 1) * yy
    # G from Y with the Rec. 709 primaries' y chromaticities (0.33, 0.60, 0.06), as OpenCV did.
    g = (yy - b * float(np.float32(0.06)) - r * float(np.float32(0.33))) / float(np.float32(0.60))
    want = np.stack([r, g, b, a.astype(np.float64)], axis=2).astype(np.float32)
    np.testing.assert_array_equal(got, want)
    # The header's own chromaticities when it has them.
    chroma = (0.7, 0.3, 0.2, 0.75, 0.1, 0.05, 0.3127, 0.329)
    got = dec.read_openexr(exr(tmp_path, "yc2.exr", {"Y": y, "RY": ry, "BY": by},
                               chromaticities=chroma))
    c = [float(np.float32(v)) for v in chroma]
    np.testing.assert_array_equal(got[:, :, 1], ((yy - b * c[5] - r * c[1]) / c[3]).astype(np.float32))


def test_exr_subsampled_chroma_is_repeated(tmp_path):
    import OpenEXR

    y = plane(np.float16, 4.0)
    path = exr(tmp_path, "sub.exr", {"Y": OpenEXR.Channel(y),
                                     "RY": OpenEXR.Channel(plane(np.float16, 0.5), 2, 2),
                                     "BY": OpenEXR.Channel(plane(np.float16, 0.5), 2, 2)})
    with OpenEXR.File(path, separate_channels=True) as f:
        stored = f.channels()["RY"].pixels.astype(np.float64)  # (H / 2, W / 2)
    assert stored.shape == (H // 2, W // 2)
    got = dec.read_openexr(path)
    full = np.repeat(np.repeat(stored, 2, axis=0), 2, axis=1)
    np.testing.assert_array_equal(got[:, :, 0], ((full + 1) * y.astype(np.float64)).astype(np.float32))


def test_exr_channel_mapping(tmp_path):
    r, g = plane(), plane()
    got = dec.read_openexr(exr(tmp_path, "rg.exr", {"R": r, "G": g}))  # a missing B is 0
    np.testing.assert_array_equal(got, np.stack([r, g, np.zeros_like(r)], axis=2))
    u = RNG.integers(0, 2 ** 32, (H, W), dtype=np.uint64).astype(np.uint32)
    got = dec.read_openexr(exr(tmp_path, "u.exr", {"R": u, "G": u, "B": u, "Z": plane()}))
    np.testing.assert_array_equal(got, np.repeat(u.astype(np.float32)[:, :, None], 3, axis=2))
    bands = {str(i): plane() for i in range(5)}
    got = dec.read_openexr(exr(tmp_path, "bands.exr", bands))
    np.testing.assert_array_equal(got, np.stack([bands[k] for k in "21034"], axis=2))


def test_exr_specials_pass_the_decoder_and_become_zero_in_texels(tmp_path):
    import renderer as rd

    special = np.array([[np.nan, np.inf, -np.inf, -0.0, 65504.0, 6.1e-5]] * H, np.float16)
    path = exr(tmp_path, "s.exr", {"R": special, "G": special, "B": special})
    got = dec.read_openexr(path)
    np.testing.assert_array_equal(got[:, :, 0], special.astype(np.float32))  # NaN == NaN here
    tex = rd.Texture(path)
    np.testing.assert_array_equal(tex.texels[0, :, 0], [0, 0, 0, 0, 65504.0, np.float16(6.1e-5)])


@pytest.mark.parametrize("compression", ["NO", "RLE", "ZIPS", "ZIP", "PIZ", "PXR24", "B44", "DWAA"])
def test_exr_compressions_and_layouts(tmp_path, compression):
    import OpenEXR

    chans = {c: plane(np.float16) for c in "RGB"}
    path = exr(tmp_path, "c.exr", chans, compression=getattr(OpenEXR, compression + "_COMPRESSION"))
    lossless = compression not in ("PXR24", "B44", "DWAA")  # (PXR24 is lossless for halves)
    got = dec.read_openexr(path)
    if lossless or compression == "PXR24":
        np.testing.assert_array_equal(got, np.stack([chans[c] for c in "RGB"], 2).astype(np.float32))
    else:
        np.testing.assert_allclose(got, np.stack([chans[c] for c in "RGB"], 2), rtol=0.1, atol=0.1)


def test_exr_tiled_window_line_order_and_parts(tmp_path):
    import OpenEXR

    rgb = {c: plane() for c in "RGB"}
    want = np.stack([rgb[c] for c in "RGB"], axis=2)
    tiles = OpenEXR.TileDescription()
    tiles.xSize, tiles.ySize, tiles.mode = 4, 4, OpenEXR.ONE_LEVEL
    for name, header in (("tiled.exr", {"type": OpenEXR.tiledimage, "tiles": tiles}),
                         ("down.exr", {"lineOrder": OpenEXR.DECREASING_Y}),
                         ("window.exr", {"dataWindow": (np.array([3, -2], np.int32),
                                                        np.array([3 + W - 1, -2 + H - 1], np.int32))})):
        np.testing.assert_array_equal(dec.read_openexr(exr(tmp_path, name, rgb, **header)), want,
                                      err_msg=name)
    first = OpenEXR.Part({"type": OpenEXR.scanlineimage}, rgb, name="beauty")
    second = OpenEXR.Part({"type": OpenEXR.scanlineimage}, {"Z": plane()}, name="depth")
    OpenEXR.File([first, second]).write(str(tmp_path / "parts.exr"))
    np.testing.assert_array_equal(dec.read_openexr(str(tmp_path / "parts.exr")), want)


def test_exr_without_colour_channels(tmp_path):
    path = exr(tmp_path, "layer.exr", {"diffuse.R": plane(), "diffuse.G": plane()})
    with pytest.raises(ValueError, match=r"no R, G, B, Y or Z channel \(channels: diffuse.G, "
                                         r"diffuse.R\)"):
        dec.read_openexr(path)
    with pytest.raises(ValueError, match="neither RGB"):
        dec.read_openexr(exr(tmp_path, "three.exr", {str(i): plane() for i in range(3)}))


def test_exr_corrupt(tmp_path):
    good = exr(tmp_path, "good.exr", {c: plane() for c in "RGB"})
    data = open(good, "rb").read()
    for name, cut in (("cut.exr", data[:-40]), ("half.exr", data[:len(data) // 2])):
        (tmp_path / name).write_bytes(cut)
        with pytest.raises(ValueError, match=f"cannot read image .*{name}: corrupt"):
            dec.read_openexr(str(tmp_path / name))


# ------------------------------------------------------------------------------------------------
# the module


def test_decoding_is_one_leaf_module():
    """image_decode imports no package module but colorspace; texture and environment use no
    other module's private names."""
    pkg = os.path.join(ROOT, "renderer")

    def imports(name):
        tree = ast.parse(open(os.path.join(pkg, name)).read())
        return [(n.module, [a.name for a in n.names]) for n in ast.walk(tree)
                if isinstance(n, ast.ImportFrom) and n.level > 0]

    assert {m for m, _ in imports("image_decode.py")} == {"colorspace"}
    for name in ("texture.py", "environment.py"):
        for module, names in imports(name):
            assert not [n for n in names if n.startswith("_")], (name, module, names)
    assert not os.path.exists(os.path.join(pkg, "hdr_image.py"))


def test_reading_hdr_imports_neither_openexr_nor_opencv():
    code = ("import sys; from renderer.image_decode import read_image; "
            f"read_image({SKY!r}); print('OpenEXR' in sys.modules, 'cv2' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
