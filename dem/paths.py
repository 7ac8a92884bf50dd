"""Where the project's folders are (absolute paths), for every layer that reads or writes them."""
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent   # the project: README.md, data/, figures/, build/
DATA = ROOT / "data"                            # shipped inputs and the run cache
FIGURES = ROOT / "figures"                      # what make reproduce and make bench write
BUILD = ROOT / "build"                          # build products (git-ignored)
