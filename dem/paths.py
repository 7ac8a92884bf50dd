"""Where the project's folders are (absolute paths), for every layer that reads or writes them."""
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent   # the project: README.md, data/, figures/, build/
DATA = ROOT / "data"                            # shipped inputs and the run cache
FIGURES = ROOT / "figures"                      # what make reproduce and make bench write
BUILD = ROOT / "build"                          # build products (git-ignored)


def user_cache(env=os.environ) -> Path:
    """The project's folder in the user's cache, shared by every clone and kept by ``make
    clean``: ``$XDG_CACHE_HOME/banana-dem`` (an absolute path), else ``~/.cache/banana-dem``."""
    xdg = env.get("XDG_CACHE_HOME", "")
    home = Path(env["HOME"]) if env.get("HOME") else Path.home()
    return (Path(xdg) if os.path.isabs(xdg) else home / ".cache") / "banana-dem"
