"""Drivers of tests/test_fmu_batches.py: calls that answer, raise, die or hang (no FMU)."""
import os
import sys
import time


def answer(fmu, x):
    """What the call sees of its process."""
    return {"x": x, "fmu": fmu, "pid": os.getpid(), "cwd": os.getcwd(), "cwd_files":
            sorted(os.listdir(".")), "tmpdir": os.environ.get("TMPDIR"),
            "pythonpath": os.environ.get("PYTHONPATH"), "path": sys.path}


def raises(fmu):
    raise ValueError("raised on purpose")


def dies(fmu):
    os._exit(3)


def hangs(fmu):
    time.sleep(60)
