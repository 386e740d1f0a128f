"""Entry point of a fresh driver process: `python _runner.py ARGS.json`.

ARGS.json holds {"fmu": path of the built .fmu, "calls": [{"id": .., "driver": "module.function",
"kwargs": {...}}, ...]}. The calls run one after another in this process, each as
function(fmu, **kwargs), which must return a JSON-able dict. After each call one line is printed:
MARK + {"id": .., "result": {...}} or MARK + {"id": .., "error": the traceback}, so a call that
raises is reported as its own failure and the next call still runs.

The process is started by `fmu_helpers.run_drivers` with cwd in an empty temporary folder and
PYTHONPATH removed; Python puts this script's folder (tests/drivers) first on sys.path, so the
drivers and `fmu_instance` are importable and nothing of the repository is: the only view of the
model is the built .fmu (loading the FMU in a process that can import the repository's
fmu_pendulum would run those modules instead of the packaged copy and hide files missing from
the archive).
"""
import importlib
import json
import os
import sys
import traceback

MARK = "@@RESULT@@"


def run_call(fmu: str, call: dict) -> dict:
    module, function = call["driver"].rsplit(".", 1)
    try:
        result = getattr(importlib.import_module(module), function)(fmu, **call["kwargs"])
        return {"id": call["id"], "result": json.loads(json.dumps(result))}
    except BaseException:  # noqa: BLE001 - reported to the call's own test
        return {"id": call["id"], "error": traceback.format_exc()}


def main(args_path: str) -> int:
    with open(args_path) as f:
        args = json.load(f)
    for call in args["calls"]:
        line = MARK + json.dumps(run_call(args["fmu"], call))
        sys.stdout.flush()  # the driver's own prints before its result line
        os.write(1, (line + "\n").encode())
    return 0


if __name__ == "__main__":
    # a normal interpreter exit: an abort there (e.g. heap corruption by the FMU's export
    # library) fails the process's calls through its exit status (fmu_helpers.run_drivers)
    sys.exit(main(sys.argv[1]))
