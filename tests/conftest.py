"""Shared set-up of the test suite: the closed-form helpers in ``_dem_theory`` are importable
from every test module whatever pytest's import mode."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
