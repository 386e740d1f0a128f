"""``python -m controllers.experiment``: see `controllers.experiment.cli`."""
import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
