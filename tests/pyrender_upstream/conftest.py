"""pyrender 0.1.45's unit tests (github.com/mmatl/pyrender, tests/unit; MIT licence in
./LICENSE), run against renderer.pyrender: `install()` makes `import pyrender` resolve to the
facade for these files, and each test runs in a folder holding stand-ins for the model files
the tests load (models.py: the sdist ships neither tests nor models). The adaptations are
marked `# ADAPTED:` in each file; README.md lists them."""
import pytest

import renderer.pyrender

from . import models

renderer.pyrender.install()  # explicit: a real pyrender is never picked up by accident


@pytest.fixture(scope="session")
def model_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("pyrender_models")
    models.write_models(str(root))
    return root


@pytest.fixture(autouse=True)
def _in_model_root(model_root, monkeypatch):
    # The upstream tests load 'examples/models/...' and 'tests/data/...' relative to the cwd.
    monkeypatch.chdir(model_root)
