import pathlib
import sys

# The benchmark modules import each other (scenes.py) and the test suite's reference renderer.
HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))
