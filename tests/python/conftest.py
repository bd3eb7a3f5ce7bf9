"""pytest setup: the package under test is the build tree's (PYTHONPATH=build/python, which the
ctest entry sets) unless BCPO_PYTHON_PATH names another."""
import os
import sys

path = os.environ.get("BCPO_PYTHON_PATH")
if path:
    sys.path.insert(0, path)
