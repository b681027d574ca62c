"""Texture input (renderer.texture.Texture): image formats, bit depths, alpha, caching, argument
checks, and bad or absurd files, directly and through the scene loaders and the command line.

Expected texels are computed here from the pixel codes written, with the sRGB curve of
IEC 61966-2-1 written in this file (not the renderer's), and a few codes are checked against
decoded values typed in: texels are (H, W, 3) float32 linear with row 0 at the bottom of the
image (v = 0).
"""
from __future__ import annotations

import os
import resource
import struct
import subprocess
import sys
import warnings
import zlib

import imageio.v3 as iio
import numpy as np
import pytest

import renderer as rd
from renderer.cli import main
from renderer.loading import SceneLoadError, load_scene

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


# ------------------------------------------------------------------------------------------------
# helpers


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def png_bytes(width, height, bit_depth, colour_type, raw=b"\0"):
    """A PNG written by hand: signature, IHDR, one IDAT holding zlib(`raw`), IEND. `raw` need not
    match the header (to claim a size that is never stored)."""
    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, colour_type, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", ihdr) + _chunk(b"IDAT", zlib.compress(raw))
            + _chunk(b"IEND", b""))


def png_from_array(a) -> bytes:
    """A valid PNG of an (H, W[, C]) uint8 or uint16 array, filter type 0 on every row."""
    a = np.asarray(a)
    h, w = a.shape[:2]
    channels = 1 if a.ndim == 2 else a.shape[2]
    colour_type = {1: 0, 2: 4, 3: 2, 4: 6}[channels]
    depth = 8 * a.dtype.itemsize
    rows = a.astype(">u2" if depth == 16 else "u1").reshape(h, -1)
    return png_bytes(w, h, depth, colour_type, b"".join(b"\0" + r.tobytes() for r in rows))


def srgb_decode(c):
    """IEC 61966-2-1: linear = c / 12.92 up to c = 0.04045, else ((c + 0.055) / 1.055) ** 2.4."""
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def expected_srgb(codes, top):
    """Texels (rows bottom-up) of integer `codes` (rows top-down) decoded as sRGB."""
    codes = np.asarray(codes, dtype=np.float64)
    if codes.ndim == 2:
        codes = np.repeat(codes[:, :, None], 3, axis=2)
    return srgb_decode(codes[:, :, :3] / top)[::-1]


def codes8(h, w, c, seed=0):
    return np.random.default_rng(seed).integers(0, 256, size=(h, w, c) if c else (h, w), dtype=np.uint8)


# ------------------------------------------------------------------------------------------------
# formats and bit depths


def test_rgb_png_8bit(tmp_path):
    img = codes8(3, 5, 3)
    iio.imwrite(tmp_path / "rgb.png", img)
    tex = rd.Texture(tmp_path / "rgb.png")
    assert tex.texels.dtype == np.float32 and tex.texels.shape == (3, 5, 3)
    assert (tex.width, tex.height) == (5, 3)
    np.testing.assert_allclose(tex.texels, expected_srgb(img, 255), rtol=0, atol=1e-6)
    assert tex.alpha is None
    # bottom-up: texel row 0 is the image's last row
    np.testing.assert_allclose(tex.texels[0, 0], srgb_decode(img[-1, 0] / 255.0), atol=1e-6)


# Decoded by hand from the sRGB formula, to 7 digits: 10 and 11 straddle the linear segment's
# end (0.04045 * 255 = 10.3); a gamma of 2.2 instead gives 0.2195 for 128 and 0.00080 for 10.
SRGB8 = {0: 0.0, 1: 0.0003035270, 10: 0.003035270, 11: 0.003346536, 64: 0.05126946,
         128: 0.2158605, 200: 0.5775804, 254: 0.9911021, 255: 1.0}
SRGB16 = {0: 0.0, 1: 1.181039e-06, 257: 0.0003035270, 32768: 0.2140482, 65535: 1.0}


@pytest.mark.parametrize("table, dtype", [(SRGB8, np.uint8), (SRGB16, np.uint16)])
def test_srgb_codes_decode_to_the_standard_values(table, dtype):
    codes = np.array(list(table), dtype)
    tex = rd.Texture(np.repeat(codes[None, :, None], 3, axis=2))
    want = np.array(list(table.values()))
    # float32 texels: within a float32 rounding of the 7-digit values (plus their own rounding).
    np.testing.assert_allclose(tex.texels[0, :, 0], want, rtol=6e-7, atol=1e-12)
    np.testing.assert_array_equal(tex.texels[0, :, 1], tex.texels[0, :, 0])


def test_rgba_png_keeps_linear_alpha(tmp_path):
    img = codes8(4, 6, 4, seed=1)
    img[0, 0, 3], img[1, 1, 3] = 0, 255
    iio.imwrite(tmp_path / "rgba.png", img)
    tex = rd.Texture(tmp_path / "rgba.png")
    np.testing.assert_allclose(tex.texels, expected_srgb(img, 255), rtol=0, atol=1e-6)
    assert tex.alpha is not None and tex.alpha.dtype == np.float32 and tex.alpha.shape == (4, 6)
    # coverage, not sRGB-decoded: code 128 -> 128/255, not 0.216
    np.testing.assert_allclose(tex.alpha, (img[:, :, 3] / 255.0)[::-1], rtol=0, atol=1e-7)


def test_colorspace_linear_is_not_decoded(tmp_path):
    img = codes8(2, 3, 3, seed=2)
    iio.imwrite(tmp_path / "data.png", img)
    tex = rd.Texture(tmp_path / "data.png", colorspace="linear")
    np.testing.assert_allclose(tex.texels, (img / 255.0)[::-1], rtol=0, atol=1e-7)
    assert rd.Texture(tmp_path / "data.png").texels is not tex.texels  # cached per colorspace


def test_greyscale_png_8bit(tmp_path):
    img = codes8(3, 4, 0, seed=3)
    iio.imwrite(tmp_path / "g.png", img)
    tex = rd.Texture(tmp_path / "g.png")
    assert tex.texels.shape == (3, 4, 3) and tex.alpha is None
    np.testing.assert_allclose(tex.texels, expected_srgb(img, 255), rtol=0, atol=1e-6)


def test_grey_alpha_png(tmp_path):
    img = codes8(3, 4, 2, seed=4)
    iio.imwrite(tmp_path / "ga.png", img)
    assert iio.imread(tmp_path / "ga.png").shape == (3, 4, 2)
    tex = rd.Texture(tmp_path / "ga.png")
    np.testing.assert_allclose(tex.texels, expected_srgb(img[:, :, 0], 255), rtol=0, atol=1e-6)
    np.testing.assert_allclose(tex.alpha, (img[:, :, 1] / 255.0)[::-1], rtol=0, atol=1e-7)


def test_greyscale_png_16bit(tmp_path):
    img = np.array([[0, 1, 257, 32768, 65535], [1000, 20000, 40000, 60000, 65534],
                    [7, 70, 700, 7000, 65000]], dtype=np.uint16)
    iio.imwrite(tmp_path / "g16.png", img)
    assert iio.imread(tmp_path / "g16.png").dtype == np.uint16  # really 16 bits on disk
    tex = rd.Texture(tmp_path / "g16.png")
    np.testing.assert_allclose(tex.texels, expected_srgb(img, 65535), rtol=0, atol=1e-6)
    # distinguishable from the 8-bit truncation of the same codes
    assert tex.texels[::-1][0, 1, 0] > 0 and tex.texels[::-1][0, 2, 0] != tex.texels[::-1][0, 1, 0]


def test_16bit_arrays_and_rgba16_alpha():
    # imageio (Pillow) cannot write 16-bit RGB(A) PNGs here; the same data as an array
    rng = np.random.default_rng(5)
    img = rng.integers(0, 65536, size=(3, 5, 4), dtype=np.uint16)
    tex = rd.Texture(img)
    np.testing.assert_allclose(tex.texels, expected_srgb(img, 65535), rtol=0, atol=1e-6)
    np.testing.assert_allclose(tex.alpha, (img[:, :, 3] / 65535.0)[::-1], rtol=0, atol=1e-7)


def test_rgb_png_16bit_keeps_16_bits(tmp_path):
    img = (np.arange(3 * 5 * 3, dtype=np.uint16).reshape(3, 5, 3) * 1000 + 7)
    (tmp_path / "rgb16.png").write_bytes(png_from_array(img))
    tex = rd.Texture(tmp_path / "rgb16.png")
    np.testing.assert_allclose(tex.texels, expected_srgb(img, 65535), rtol=0, atol=1e-6)


def test_float32_array_npy_is_linear_as_is(tmp_path):
    rng = np.random.default_rng(6)
    data = rng.uniform(0, 4, size=(3, 5, 3)).astype(np.float32)  # HDR values above 1 kept
    np.save(tmp_path / "f.npy", data)
    loaded = np.load(tmp_path / "f.npy")
    tex = rd.Texture(loaded)  # colorspace "srgb" does not decode floats
    np.testing.assert_array_equal(tex.texels, data[::-1])
    assert tex.path is None and tex.alpha is None
    rgba = np.concatenate([data, np.full((3, 5, 1), 0.25, np.float32)], axis=2)
    tex = rd.Texture(rgba)
    np.testing.assert_array_equal(tex.texels, data[::-1])
    np.testing.assert_array_equal(tex.alpha, np.full((3, 5), 0.25, np.float32))


def test_float_non_finite_texels_become_zero():
    data = np.array([[[np.nan, np.inf, -np.inf], [1.0, 2.0, 3.0]]], dtype=np.float32)
    tex = rd.Texture(data)
    assert np.all(np.isfinite(tex.texels))
    np.testing.assert_array_equal(tex.texels[0, 0], [0, 0, 0])
    np.testing.assert_array_equal(tex.texels[0, 1], [1, 2, 3])


@pytest.mark.parametrize("shape", [(3, 5, 3), (3, 5)])
def test_float_tiff(tmp_path, shape):
    data = np.random.default_rng(7).uniform(0, 3, size=shape).astype(np.float32)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            iio.imwrite(tmp_path / "f.tiff", data)
            assert iio.imread(tmp_path / "f.tiff").dtype == np.float32
    except (OSError, ImportError, TypeError, ValueError, AssertionError) as exc:
        pytest.skip(f"no imageio plugin here writes float32 TIFF: {exc}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        tex = rd.Texture(tmp_path / "f.tiff")
    expected = data if data.ndim == 3 else np.repeat(data[:, :, None], 3, axis=2)
    np.testing.assert_array_equal(tex.texels, expected[::-1])


@pytest.mark.parametrize("dtype", [np.float32, np.float16])
@pytest.mark.parametrize("alpha", [False, True])
def test_float_exr(tmp_path, dtype, alpha):
    import OpenEXR

    data = np.random.default_rng(8).uniform(0, 3, size=(3, 5, 4)).astype(dtype)
    names = "RGBA" if alpha else "RGB"
    OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
                 {c: np.ascontiguousarray(data[:, :, k]) for k, c in enumerate(names)}
                 ).write(str(tmp_path / "f.exr"))
    tex = rd.Texture(tmp_path / "f.exr")  # floats are linear: no sRGB decoding, half widened
    np.testing.assert_array_equal(tex.texels, data[::-1, :, :3].astype(np.float32))
    if alpha:
        np.testing.assert_array_equal(tex.alpha, data[::-1, :, 3].astype(np.float32))
    else:
        assert tex.alpha is None


def test_grey_exr_is_grey_rgb(tmp_path):
    import OpenEXR

    y = np.array([[0.5, 2.0, 0.0], [4.0, 0.25, 1.0]], np.float16)
    OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
                 {"Y": y}).write(str(tmp_path / "y.exr"))
    tex = rd.Texture(tmp_path / "y.exr")
    np.testing.assert_array_equal(tex.texels, np.repeat(y[::-1, :, None], 3, axis=2))
    assert tex.alpha is None


def test_hdr_texture(tmp_path):
    # One flat RGBE scanline: (128, 64, 32, e=129) is (1, 0.5, 0.25); e = 0 is black.
    pixels = bytes([128, 64, 32, 129, 255, 0, 1, 136, 9, 9, 9, 0])
    (tmp_path / "t.hdr").write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 3\n" + pixels)
    tex = rd.Texture(tmp_path / "t.hdr")  # linear values: no sRGB decoding
    np.testing.assert_array_equal(tex.texels[0], [[1.0, 0.5, 0.25], [255.0, 0.0, 1.0], [0, 0, 0]])


def test_pil_image_with_alpha():
    from PIL import Image

    img = codes8(2, 3, 4, seed=9)
    tex = rd.Texture(Image.fromarray(img, "RGBA"))
    np.testing.assert_allclose(tex.texels, expected_srgb(img, 255), rtol=0, atol=1e-6)
    np.testing.assert_allclose(tex.alpha, (img[:, :, 3] / 255.0)[::-1], rtol=0, atol=1e-7)


@pytest.mark.parametrize("h, w", [(3, 5), (1, 7), (13, 1), (6, 10)])
def test_non_power_of_two_sizes_are_kept(tmp_path, h, w):
    img = codes8(h, w, 3, seed=h * 100 + w)
    iio.imwrite(tmp_path / "npot.png", img)
    tex = rd.Texture(tmp_path / "npot.png")
    assert (tex.height, tex.width) == (h, w) and tex.texels.shape == (h, w, 3)
    np.testing.assert_allclose(tex.texels, expected_srgb(img, 255), rtol=0, atol=1e-6)
    levels = tex.pyramid()
    assert levels[0].shape == (h, w, 3) and levels[-1].shape[:2] == (1, 1)
    assert len(levels) == tex.level_count == int(np.floor(np.log2(max(h, w)))) + 1


# ------------------------------------------------------------------------------------------------
# caching


def test_texture_files_are_decoded_once_and_the_pyramid_built_once(tmp_path):
    iio.imwrite(tmp_path / "c.png", codes8(8, 4, 3, seed=10))
    a = rd.Texture(tmp_path / "c.png")
    b = rd.Texture(str(tmp_path / "c.png"), wrap=("clamp", "mirror"), filter="nearest")
    assert a is not b and a.texels is b.texels
    assert not a.has_pyramid and not b.has_pyramid
    pyramid = a.pyramid()
    assert a.has_pyramid and b.has_pyramid
    assert b.pyramid() is pyramid and a.pyramid() is pyramid
    assert pyramid[0] is a.texels or np.array_equal(pyramid[0], a.texels)
    # different settings, same decoded image
    assert (a.wrap, b.wrap, b.filter) == ("repeat", ("clamp", "mirror"), "nearest")


def test_a_changed_file_is_decoded_again(tmp_path):
    path = tmp_path / "ch.png"
    iio.imwrite(path, np.zeros((2, 2, 3), np.uint8))
    a = rd.Texture(path)
    iio.imwrite(path, np.full((2, 2, 3), 255, np.uint8))
    st = os.stat(path)
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))  # a distinct mtime
    b = rd.Texture(path)
    assert a.texels is not b.texels
    np.testing.assert_allclose(b.texels, 1.0)


# ------------------------------------------------------------------------------------------------
# arguments


def test_wrap_single_and_pairs():
    img = np.zeros((2, 2, 3), np.uint8)
    tex = rd.Texture(img, wrap="mirror")
    assert (tex.wrap, tex.wrap_s, tex.wrap_t) == ("mirror", "mirror", "mirror")
    tex = rd.Texture(img, wrap=("clamp", "repeat"))
    assert (tex.wrap, tex.wrap_s, tex.wrap_t) == (("clamp", "repeat"), "clamp", "repeat")
    tex = rd.Texture(img, wrap=["repeat", "repeat"])
    assert tex.wrap == "repeat"
    assert rd.Texture(img).filter is None
    for f in ("nearest", "bilinear", "bicubic", "trilinear", "anisotropic", "ewa"):
        assert rd.Texture(img, filter=f).filter == f


@pytest.mark.parametrize("kwargs", [
    dict(wrap="wrap"), dict(wrap=("clamp",)), dict(wrap=("clamp", "repeat", "mirror")),
    dict(wrap=("clamp", "border")), dict(wrap=""), dict(wrap="CLAMP"),
    dict(filter="linear"), dict(filter="Trilinear"), dict(filter=""),
    dict(colorspace="sRGB"), dict(colorspace="rgb"), dict(colorspace=None),
    dict(lod_bias=float("nan")), dict(lod_bias="1"), dict(min_lod=float("nan")), dict(max_lod=None),
    dict(min_lod=3.0, max_lod=1.0),
])
def test_invalid_arguments_raise_value_error(kwargs):
    with pytest.raises(ValueError):
        rd.Texture(np.zeros((2, 2, 3), np.uint8), **kwargs)


def test_lod_parameters_are_kept():
    tex = rd.Texture(np.zeros((2, 2, 3), np.uint8), lod_bias=-0.5, min_lod=1, max_lod=3)
    assert (tex.lod_bias, tex.min_lod, tex.max_lod) == (-0.5, 1.0, 3.0)


@pytest.mark.parametrize("array", [np.zeros((0, 4, 3), np.uint8), np.zeros((4, 0), np.uint8),
                                   np.zeros((2, 2, 3), np.uint32), np.zeros((2, 2, 3), bool),
                                   np.zeros((2,), np.uint8), np.zeros((2, 2, 0), np.uint8)])
def test_unusable_arrays_raise_value_error(array):
    with pytest.raises(ValueError):
        rd.Texture(array)


def test_huge_array_is_refused_before_any_work():
    # a 16000 x 16000 RGBA float32 view of one texel: 4 GB if it were decoded, nothing allocated
    # (How long the refusal takes is measured in bench/test_bench_loading.py.)
    view = np.broadcast_to(np.zeros((1, 1, 4), np.float32), (16000, 16000, 4))
    rss = _max_rss_bytes()
    with pytest.raises(ValueError, match="1 GiB"):
        rd.Texture(view)
    assert _max_rss_bytes() - rss < 256 << 20  # no gigabytes allocated
    with pytest.raises(ValueError, match="16384"):
        rd.Texture(np.broadcast_to(np.zeros((1, 1, 3), np.uint8), (1, 16385, 3)))


# ------------------------------------------------------------------------------------------------
# bad files


BAD_FILES = {
    "corrupt.png": png_from_array(np.zeros((4, 4, 3), np.uint8))[:41] + b"garbage!" * 16,
    "garbage.png": b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 4,
    "zero.png": b"",
    "text.png": b"this is a text file, renamed\n",
    "truncated.png": png_from_array(np.zeros((64, 64, 3), np.uint8))[:60],
}


@pytest.mark.parametrize("name", BAD_FILES)
def test_bad_image_files_raise_value_error_naming_the_file(tmp_path, name):
    path = tmp_path / name
    path.write_bytes(BAD_FILES[name])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # imageio probing its legacy plugins
        with pytest.raises(ValueError) as info:
            rd.Texture(path)
    assert str(path) in str(info.value)


def test_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing.png"):
        rd.Texture(tmp_path / "nothing.png")


@pytest.mark.parametrize("w, h", [(16385, 1), (1, 16385)])
def test_image_over_16384_on_a_side(tmp_path, w, h):
    path = tmp_path / "long.png"
    path.write_bytes(png_from_array(np.zeros((h, w), np.uint8)))
    with pytest.raises(ValueError) as info:
        rd.Texture(path)
    assert "16384" in str(info.value) and str(path) in str(info.value)


def test_16384_on_a_side_is_allowed(tmp_path):
    path = tmp_path / "edge.png"
    path.write_bytes(png_from_array(np.zeros((1, 16384), np.uint8)))
    assert rd.Texture(path).width == 16384


def _max_rss_bytes():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # kilobytes on Linux


def test_absurd_header_fails_before_decoding(tmp_path):
    # IHDR claims 16000 x 16000 RGBA at 16 bits (2 GB decoded); the IDAT holds one byte
    path = tmp_path / "bomb.png"
    path.write_bytes(png_bytes(16000, 16000, 16, 6))
    assert path.stat().st_size < 100
    rss = _max_rss_bytes()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ValueError) as info:
            rd.Texture(path)
    assert _max_rss_bytes() - rss < 256 << 20  # no gigabytes allocated
    message = str(info.value)
    assert str(path) in message and "exceeds" in message, message


# ------------------------------------------------------------------------------------------------
# through the scene loaders and the command line


def _textured_obj(folder, texture_bytes, name="bad.png"):
    (folder / name).write_bytes(texture_bytes)
    (folder / "m.mtl").write_text(f"newmtl painted\nKd 0.2 0.4 0.6\nmap_Kd {name}\n")
    obj = folder / "m.obj"
    obj.write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
                   "usemtl painted\nf 1/1 2/2 3/3\n")
    return obj


@pytest.mark.parametrize("name", ["corrupt.png", "zero.png", "text.png"])
def test_obj_with_an_unusable_texture_is_a_scene_load_error(tmp_path, name):
    obj = _textured_obj(tmp_path, BAD_FILES[name], name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        with pytest.raises(SceneLoadError) as info:
            load_scene(obj)
    message = str(info.value)
    assert str(tmp_path / name) in message and "'painted'" in message and "m.mtl" in message, message
    assert "\n" not in message


def test_obj_with_a_texture_over_16384_is_a_scene_load_error(tmp_path):
    obj = _textured_obj(tmp_path, png_from_array(np.zeros((1, 16385), np.uint8)), "wide.png")
    with pytest.raises(SceneLoadError, match="16384") as info:
        load_scene(obj)
    assert str(tmp_path / "wide.png") in str(info.value)


def test_obj_with_an_absurd_texture_header_fails_fast(tmp_path):
    obj = _textured_obj(tmp_path, png_bytes(16000, 16000, 16, 6), "bomb.png")
    rss = _max_rss_bytes()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(SceneLoadError) as info:
            load_scene(obj)
    assert _max_rss_bytes() - rss < 256 << 20  # no gigabytes allocated
    assert str(tmp_path / "bomb.png") in str(info.value)


def test_cli_render_with_a_corrupt_texture_exits_non_zero_with_one_line(tmp_path, capsys):
    obj = _textured_obj(tmp_path, BAD_FILES["corrupt.png"], "corrupt.png")
    out = tmp_path / "out.png"
    code = main(["render", str(obj), "-o", str(out), "--size", "16x16"])
    _, err = capsys.readouterr()
    assert code != 0
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("renderer: error: ") and str(tmp_path / "corrupt.png") in lines[0], err
    assert "Traceback" not in err
    assert not out.exists()
    code = main(["info", str(obj)])
    _, err = capsys.readouterr()
    assert code != 0 and len(err.splitlines()) == 1 and "corrupt.png" in err


def test_cli_subprocess_with_a_zero_byte_texture(tmp_path):
    obj = _textured_obj(tmp_path, b"", "empty.png")
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-m", "renderer", "render", str(obj), "-o", "out.png",
                           "--size", "16x16"], capture_output=True, text=True, timeout=240,
                          cwd=tmp_path, env=env)
    assert proc.returncode != 0
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("renderer: error: ") and "empty.png" in lines[0], proc.stderr
    assert not (tmp_path / "out.png").exists()


def _one_textured_quad(texels):
    mat = rd.Material(ambient=(0, 0, 0), diffuse=(1, 1, 1), specular=(0, 0, 0), shininess=1,
                      diffuse_texture=rd.Texture(texels, colorspace="linear"))
    scene = rd.Scene(ambient=(0, 0, 0), background=(0, 0, 0))
    scene.add(rd.Mesh([(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1)], [(0, 1, 2), (0, 2, 3)],
                      normals=[(0, 0, 1)] * 4, uvs=[(0, 0), (1, 0), (1, 1), (0, 1)], material=mat))
    scene.add(rd.DirectionalLight(direction=(0, 0, -1), intensity=(1, 1, 1)))
    return scene, mat.diffuse_texture


def test_a_new_texture_never_gets_a_dead_textures_packed_texels():
    """The packed-texel cache is keyed by the images' ids. A key is only safe while its image
    lives (CPython reuses a dead object's id for the next object of its size, which would then
    be handed the stale texels: a full-suite run once drew one test's texture in another), so
    the cache must hold its images: they outlive their scene while cached and are released
    when the next scene's textures take the cache."""
    import gc
    import weakref

    cam = rd.Camera(pose=np.eye(4), yfov=np.radians(90), znear=0.1, zfar=10)
    rng = np.random.default_rng(12)
    first = rng.random((4, 4, 3)).astype(np.float32)
    scene, tex = _one_textured_quad(first)
    frame = rd.render(scene, cam, 4, 4, texture_filter="nearest", aovs=())
    # The array is an image (row 0 at the top, v = 1), as the frame is: pixel = texel.
    np.testing.assert_allclose(frame.color, first, rtol=0, atol=1e-6)
    image = weakref.ref(tex._image)
    del scene, tex, frame
    gc.collect()
    assert image() is not None  # held by the cache: its id cannot be reused meanwhile
    second = rng.random((4, 4, 3)).astype(np.float32)
    scene, _ = _one_textured_quad(second)
    frame = rd.render(scene, cam, 4, 4, texture_filter="nearest", aovs=())
    np.testing.assert_allclose(frame.color, second, rtol=0, atol=1e-6)
    gc.collect()
    assert image() is None  # released once another scene's textures are packed
