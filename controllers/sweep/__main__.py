"""``python -m controllers.sweep``: see `controllers.sweep.cli`."""
import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
