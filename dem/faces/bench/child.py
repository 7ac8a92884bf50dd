"""A measurement in a new process: what a bench needs a fresh interpreter for (an empty kernel
cache, libgomp's settings read when it loads)."""
from __future__ import annotations

import json
import os
import subprocess
import sys


def child_result(code: str, *args, **env):
    """Run ``code`` in a new Python process with ``args`` as sys.argv[1:] and ``env`` added to
    the environment; returns the JSON value its last line of output prints."""
    done = subprocess.run([sys.executable, "-c", code, *map(str, args)], env={**os.environ, **env},
                          check=True, capture_output=True, text=True)
    return json.loads(done.stdout.splitlines()[-1])
