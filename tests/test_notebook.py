"""Frames in notebooks: `Frame._repr_png_` is the image `Frame.save` writes, `Frame.show` draws
each buffer a frame has, and examples/quickstart.ipynb runs in a real Jupyter kernel.

The notebook tools (nbclient, nbformat, ipykernel) and matplotlib come with the `test` extra;
without them these tests skip, except under CI (the environment variable CI set), where
.ci/run installs them and a missing one is a failure.

The renders ask for the default options (and the masks, which add no kernel variant), so that
they share compiled kernels with the rest of the suite.
"""
from __future__ import annotations

import base64
import importlib
import io
import os
import pathlib
import sys

import numpy as np
import pytest
from PIL import Image

import renderer as rd
from renderer.frame_display import id_pixels
from renderer.headlight import headlight

ROOT = pathlib.Path(__file__).resolve().parent.parent
NOTEBOOK = ROOT / "examples" / "quickstart.ipynb"
SPOT = ROOT / "scenes" / "spot" / "spot.obj"
CELL_TIMEOUT = 300  # seconds: the first render in a cold Numba cache compiles its kernels
NOTEBOOK_SIZE = (256, 256)  # (width, height) the notebook renders at
ALL_AOVS = ("depth", "normal", "triangle_id", "instance", "label")


def _require(module: str):
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        if os.environ.get("CI"):
            pytest.fail(f"CI must run the notebook tests, but {module} is missing: {exc}", pytrace=False)
        pytest.skip(f"{module} is not installed (the test extra installs it)")


@pytest.fixture
def plt():
    """pyplot on the Agg backend: what a headless machine draws with."""
    _require("matplotlib")
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    yield plt
    plt.close("all")


@pytest.fixture(scope="module")
def spot_frame():
    """Spot as the notebook frames her, at 64 x 48 (not square: a transposed buffer shows),
    with every buffer, and labelled 5 (label 0 is the background's)."""
    scene = rd.Scene.load(SPOT)
    scene.labels = [5] * len(scene.meshes)
    camera = rd.Camera.for_bounds(scene.bounds(), 64 / 48, direction=rd.camera.view_direction(145, 20))
    scene.add(headlight(camera, scene.bounds()))
    return rd.render(scene, camera, 64, 48, aovs=ALL_AOVS)


def _decode(png: bytes) -> np.ndarray:
    assert png.startswith(b"\x89PNG\r\n\x1a\n")
    return np.asarray(Image.open(io.BytesIO(png)))


def _saved(frame, tmp_path) -> np.ndarray:
    path = tmp_path / "saved.png"
    frame.save(path)
    return np.asarray(Image.open(path))


# --- _repr_png_ --------------------------------------------------------------------------------

def test_repr_png_is_the_image_save_writes(spot_frame, tmp_path):
    pixels = _decode(spot_frame._repr_png_())
    assert pixels.shape == (48, 64, 3) and pixels.dtype == np.uint8
    assert np.array_equal(pixels, _saved(spot_frame, tmp_path))
    assert 0.05 < (pixels.max(axis=2) > 0).mean() < 0.9  # Spot, not an empty or a flat image


def test_repr_png_encodes_out_of_range_values_as_save_does(tmp_path):
    """Negative, above-one, infinite and NaN colour, and the sRGB curve's both pieces."""
    color = np.linspace(-0.5, 1.5, 4 * 5 * 3, dtype=np.float32).reshape(4, 5, 3)
    color[0, 0] = (np.nan, np.inf, -np.inf)
    color[1, 1] = (0.001, 0.0031308, 0.01)
    frame = rd.Frame(color, None, None, None)
    assert np.array_equal(_decode(frame._repr_png_()), _saved(frame, tmp_path))


def test_repr_png_of_a_frame_with_alpha_is_rgba(tmp_path):
    rng = np.random.default_rng(7)
    straight = rng.random((6, 5, 3), dtype=np.float32)
    alpha = np.array([0.0, 0.25, 0.5, 1.0, 1.0], np.float32)[None, :].repeat(6, axis=0)
    background = np.array([0.2, 0.7, 0.1], np.float32)
    # composited over the background, as a render with the "alpha" AOV returns it
    color = straight * alpha[..., None] + (1 - alpha[..., None]) * background
    frame = rd.Frame(color.astype(np.float32), None, None, None, alpha=alpha, background=background)
    pixels = _decode(frame._repr_png_())
    assert pixels.shape == (6, 5, 4)
    assert np.array_equal(pixels[..., 3], np.round(alpha * 255))  # alpha is linear in PNG
    # the colour channels: the straight colour, sRGB-encoded as save encodes colour; none where
    # nothing is covered
    expected = _saved(rd.Frame(straight, None, None, None), tmp_path).astype(int)
    expected[alpha == 0] = 0
    assert np.abs(pixels[..., :3].astype(int) - expected).max() <= 1  # float32 un-compositing
    assert np.array_equal(pixels, _saved(frame, tmp_path))  # what save writes (RGBA too)


def test_a_frame_without_alpha_gives_rgb():
    frame = rd.Frame(np.zeros((2, 3, 3), np.float32), None, None, None)
    assert _decode(frame._repr_png_()).shape == (2, 3, 3)


# --- show --------------------------------------------------------------------------------------

def _image_axes(figure):
    return [ax for ax in figure.axes if ax.get_label() != "<colorbar>"]


def test_show_draws_every_buffer_with_a_depth_colour_bar(spot_frame, plt):
    from matplotlib.figure import Figure

    figure = spot_frame.show()
    assert isinstance(figure, Figure)
    titles = [ax.get_title() for ax in _image_axes(figure)]
    assert titles == ["colour", "depth", "normal", "triangle_id", "instance_id", "label"]
    colour_bars = [ax for ax in figure.axes if ax.get_label() == "<colorbar>"]
    assert len(colour_bars) == 1 and len(figure.axes) == 7
    assert colour_bars[0].get_ylabel() == "eye depth"
    assert not plt.get_fignums()  # pyplot keeps no reference: a loop of show() does not leak

    panels = {ax.get_title(): ax.get_images()[0].get_array() for ax in _image_axes(figure)}
    assert np.array_equal(panels["colour"], _decode(spot_frame._repr_png_()))
    drawn = spot_frame.depth > 0
    depth = panels["depth"]
    assert np.array_equal(np.ma.getmaskarray(depth), ~drawn)  # background masked out
    assert np.allclose(depth[drawn], spot_frame.depth[drawn])
    lo, hi = colour_bars[0].get_ylim()
    assert np.isclose(lo, spot_frame.depth[drawn].min()) and np.isclose(hi, spot_frame.depth[drawn].max())
    normal = np.asarray(panels["normal"])
    assert np.allclose(normal[drawn], spot_frame.normal[drawn] * 0.5 + 0.5, atol=1e-6)
    assert not normal[~drawn].any()  # background black
    for title in ("triangle_id", "instance_id", "label"):
        ids = np.asarray(panels[title])
        assert ids.shape == (48, 64, 3)
        assert not ids[~drawn].any()  # background black, a colour the palette does not have
        assert (ids[drawn].max(axis=1) > 0).all()
    # twenty ids, twenty colours, none of them the background's
    palette = id_pixels(np.arange(20)[None, :], -1)[0]
    assert len(np.unique(palette, axis=0)) == 20 and palette.max(axis=1).min() > 0
    figure.savefig(io.BytesIO(), format="png")  # it draws under Agg


def test_show_without_aovs_draws_colour_alone(spot_frame, plt):
    figure = spot_frame.show(aovs=False)
    assert [ax.get_title() for ax in figure.axes] == ["colour"]
    figure.savefig(io.BytesIO(), format="png")


def test_show_draws_only_the_buffers_the_frame_has(spot_frame, plt):
    colour_only = rd.Frame(spot_frame.color, None, None, None)
    assert [ax.get_title() for ax in colour_only.show().axes] == ["colour"]
    depth_only = rd.Frame(spot_frame.color, spot_frame.depth, None, None)
    assert [ax.get_title() for ax in _image_axes(depth_only.show())] == ["colour", "depth"]
    ids = rd.Frame(spot_frame.color, None, None, spot_frame.triangle_id)
    assert [ax.get_title() for ax in ids.show().axes] == ["colour", "triangle_id"]


def test_show_of_an_empty_frame(plt):
    """All background: the depth panel is all masked, and still has a colour bar."""
    empty = rd.Frame(np.zeros((4, 4, 3), np.float32), np.zeros((4, 4), np.float32),
                     np.zeros((4, 4, 3), np.float32), np.full((4, 4), -1, np.int32))
    figure = empty.show()
    assert len(figure.axes) == 5
    figure.savefig(io.BytesIO(), format="png")


def test_show_without_matplotlib_names_the_extra(spot_frame, monkeypatch):
    # None in sys.modules makes an import fail as if the package were not installed
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", None)
    with pytest.raises(ImportError) as info:
        spot_frame.show()
    message = str(info.value)
    assert "pip install 'renderer[notebook]'" in message and "\n" not in message


# --- the example notebook ----------------------------------------------------------------------

def _code_cells(notebook):
    return [cell for cell in notebook.cells if cell.cell_type == "code"]


@pytest.fixture(scope="module")
def nbformat():
    return _require("nbformat")


def test_the_notebook_is_stored_without_outputs(nbformat):
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(notebook)
    for cell in _code_cells(notebook):
        assert cell.outputs == [] and cell.execution_count is None, cell.source


def test_the_notebook_finds_spot_from_the_root_of_the_clone(nbformat, monkeypatch):
    """Jupyter started at the clone's root instead of examples/: the scene-finding cell alone,
    in this process (a second kernel for the same picture would only cost time)."""
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    monkeypatch.chdir(ROOT)
    namespace: dict = {}
    exec(_code_cells(notebook)[0].source, namespace)
    assert namespace["found"][0].resolve() == SPOT


def _png_outputs(cell) -> list[bytes]:
    return [base64.b64decode(out["data"]["image/png"]) for out in cell.outputs
            if "image/png" in out.get("data", {})]


def test_the_notebook_runs_in_a_jupyter_kernel(nbformat):
    nbclient = _require("nbclient")
    _require("ipykernel")
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    env = dict(os.environ)
    # a backend forced from outside (MPLBACKEND=Agg) would keep the kernel from drawing inline
    env.pop("MPLBACKEND", None)
    client = nbclient.NotebookClient(notebook, kernel_name="python3", timeout=CELL_TIMEOUT,
                                     resources={"metadata": {"path": str(NOTEBOOK.parent)}})
    client.execute(env=env)  # raises CellExecutionError naming the cell when one fails

    cells = _code_cells(notebook)
    assert not [out for cell in cells for out in cell.outputs if out.output_type == "error"]
    by_source = {cell.source.strip(): cell for cell in cells}
    frame_pngs = _png_outputs(by_source["frame"])
    assert len(frame_pngs) == 1
    pixels = _decode(frame_pngs[0])
    assert pixels.shape == (NOTEBOOK_SIZE[1], NOTEBOOK_SIZE[0], 3)
    assert 0.05 < (pixels.max(axis=2) > 0).mean() < 0.9  # Spot in the picture
    # show()'s figure is drawn once: as the cell's value, not again when the cell ends
    assert len(_png_outputs(by_source["frame.show()"])) == 1
    printed = "".join(out.get("text", "") for out in cells[-1].outputs)
    assert "Spot covers" in printed and "triangles are visible" in printed
