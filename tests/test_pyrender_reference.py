"""The facade against pyrender 0.1.45 on Mesa llvmpipe (issue 14's acceptance test): the scene
of pyrender's test_offscreen.py (with the stand-in models of tests/pyrender_upstream/models.py)
gives the same depth (within 1e-3 relative) and the same SEG mask on at least 98 % of the
pixels, with its PerspectiveCamera and with an IntrinsicsCamera. The reference images were
recorded once by bench/pyrender_reference.py; pyrender and OpenGL are not needed here."""
import os

import numpy as np
import pytest

import renderer.pyrender as pr
from pyrender_upstream import models

REFERENCE = os.path.join(os.path.dirname(__file__), "data", "pyrender_reference")


def depth_agreement(depth, reference, rtol=1e-3) -> float:
    """Share of pixels where both are background, or both drawn within rtol relative."""
    drawn, ref_drawn = depth > 0, reference > 0
    close = np.abs(depth - reference) <= rtol * np.maximum(reference, 1e-12)
    return float(np.mean(np.where(drawn & ref_drawn, close, drawn == ref_drawn)))


@pytest.fixture(scope="module")
def model_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("models")
    models.write_models(str(root))
    return str(root)


@pytest.mark.parametrize("camera", ["perspective", "intrinsics"])
def test_depth_and_seg_match_pyrender(model_root, camera):
    ref = np.load(os.path.join(REFERENCE, f"offscreen_{camera}.npz"))
    scene, nodes = models.offscreen_scene(pr, model_root, camera)
    r = pr.OffscreenRenderer(640, 480)
    seg, seg_depth = r.render(scene, pr.RenderFlags.SEG, {n: (i + 1, 0, 0) for i, n in enumerate(nodes)})
    depth = r.render(scene, pr.RenderFlags.DEPTH_ONLY)
    assert np.mean(seg[..., 0] == ref["seg"]) >= 0.98
    assert depth_agreement(seg_depth, ref["seg_depth"]) >= 0.98
    assert depth_agreement(depth, ref["seg_depth"]) >= 0.98
    # The default render's depth: pyrender's is one sample of its 4x multisampled depth buffer
    # (a sample up to 3/8 pixel off the centre: about 1e-3 relative on the steep floor), ours
    # the pixel centre's; measured agreement 92-93 % within 1e-3 (docs/pyrender.md).
    _, color_depth = r.render(scene)
    assert depth_agreement(color_depth, ref["depth"], rtol=1e-2) >= 0.98
    # Every mesh node shows up, and only where pyrender shows it.
    assert set(np.unique(seg[..., 0])) == set(np.unique(ref["seg"]))
