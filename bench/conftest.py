import pathlib
import sys

import pytest

# The benchmark modules import each other (scenes.py) and the test suite's reference renderer.
HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))


@pytest.hookimpl(tryfirst=True)
def pytest_configure(config):
    # Benchmarks time one process: the test suite's one-process-per-core setting (pyproject's
    # `-n auto`) is turned off here, before pytest-xdist and pytest-benchmark read it.
    if hasattr(config.option, "numprocesses"):
        config.option.numprocesses = 0
        config.option.dist = "no"
