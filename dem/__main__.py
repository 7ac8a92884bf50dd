"""``python -m dem``: the command line (``dem.faces.cli``)."""
import sys

from dem.faces.cli import main

sys.exit(main())
