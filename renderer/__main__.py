"""`python -m renderer ...` is the `renderer` command (renderer.cli)."""
import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
