"""``python -m saucepan``: the command line (what the Blender add-on runs in its own process)."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
