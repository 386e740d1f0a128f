"""``python -m controllers.sweep``: see `controllers.sweep.cli`."""
import os
import sys

from .cli import main

if __name__ == "__main__":
    status = main()
    # leave without interpreter teardown, as controllers.experiment does: pythonfmu 0.7.0 can
    # abort there after FMU instances were freed (a --serial run loads the FMU here)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)
