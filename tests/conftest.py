import os
import sys

# Tests import the helpers that live beside them (the reference renderer, gl_matrices).
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
