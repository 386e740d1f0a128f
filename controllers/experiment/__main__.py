"""``python -m controllers.experiment``: see `controllers.experiment.cli`."""
import os
import sys

from .cli import main

if __name__ == "__main__":
    status = main()
    # Leave without interpreter teardown: pythonfmu 0.7.0's export library can abort there
    # ("corrupted double-linked list") after every FMU instance has been freed and all results
    # are written, which would turn a finished run into a crash exit status.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)
