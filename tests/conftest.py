import os
import sys

# The accuracy tests import the reference renderer that lives beside them.
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
