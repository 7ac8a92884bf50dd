"""Shared set-up of the test suite: the closed-form helpers in ``_dem_theory`` are importable
from every test module whatever pytest's import mode; the longest modules start first."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

#: modules that take longest (every notebook executed twice, a threaded run on more threads
#: than cores, golden runs): run first, so that under ``make test``'s parallel workers the
#: others run beside them
FIRST = ("test_stable_outputs.py", "test_threads.py", "test_golden.py")


def pytest_collection_modifyitems(items):
    """The ``FIRST`` modules' tests first, in that order, every other in its collected order."""
    items.sort(key=lambda item: FIRST.index(item.path.name) if item.path.name in FIRST else len(FIRST))
