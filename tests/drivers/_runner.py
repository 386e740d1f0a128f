"""Entry point of a fresh driver process: `python _runner.py ARGS.json`.

ARGS.json holds {"fmu": path of the built .fmu, "driver": "module.function", "kwargs": {...}}.
The function is called as function(fmu, **kwargs) and must return a JSON-able dict, which is
printed on one line after MARK. The process is started by `fmu_helpers.run_driver` with cwd in an
empty temporary folder and PYTHONPATH removed; Python puts this script's folder (tests/drivers)
first on sys.path, so the drivers and `fmu_instance` are importable and nothing of the repository
is: the only view of the model is the built .fmu (loading the FMU in a process that can import
the repository's fmu_pendulum would run those modules instead of the packaged copy and hide files
missing from the archive).
"""
import importlib
import json
import os
import sys
import traceback

MARK = "@@RESULT@@"


def main(args_path: str) -> int:
    with open(args_path) as f:
        args = json.load(f)
    module, function = args["driver"].rsplit(".", 1)
    try:
        result = getattr(importlib.import_module(module), function)(args["fmu"], **args["kwargs"])
        print(MARK + json.dumps(result))
        rc = 0
    except BaseException:  # noqa: BLE001 - reported to the test through stderr and the rc
        traceback.print_exc()
        rc = 1
    return rc


if __name__ == "__main__":
    code = main(sys.argv[1])
    # skip interpreter teardown: pythonfmu 0.7.0 can abort there after all FMU work is done
    # (docs: known problems); what is tested has been printed by then
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
