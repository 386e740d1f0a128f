"""Test helpers for the FMU (pytest side): build it, drive it in a fresh Python process.

* `build_fmu(dest)` runs `python build_fmu.py --dest <dest>` in a subprocess, exactly as a user
  would; `tests/conftest.py` turns it into the session fixture `fmu_path`.
* `run_driver(fmu, "module.function", **kwargs)` calls a driver function of `tests/drivers/`
  in a FRESH interpreter whose only view of the model is the built .fmu through fmpy, and
  returns the function's JSON-able dict. A fresh process is required: loading the FMU in the
  process that imported fmu_pendulum would run the repository's modules instead of the packaged
  copy and hide missing files. The driver side (`drivers/fmu_instance.py`: `Instance`,
  `extracted`) imports nothing of fmu_pendulum.
"""
from __future__ import annotations

import atexit
import functools
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

TESTS = Path(__file__).resolve().parent
REPO = TESTS.parent
DRIVERS = TESTS / "drivers"
MARK = "@@RESULT@@"  # the line prefix drivers/_runner.py prints the result after
# every model fidelity the FMU offers; the FMU behaviours must hold for each (issue 6)
FIDELITIES = ("full", "reduced", "rigid")


def build_fmu(dest: str | os.PathLike) -> str:
    """Build FEMPendulum.fmu with build_fmu.py into `dest`; return its path."""
    proc = subprocess.run([sys.executable, str(REPO / "build_fmu.py"), "--dest", str(dest)],
                          capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:
        raise RuntimeError(f"build_fmu.py failed:\n{proc.stdout}\n{proc.stderr}")
    return proc.stdout.strip().splitlines()[-1]


@functools.lru_cache(maxsize=None)
def built_fmu() -> str:
    """The FMU of this test session: built once into a temporary folder removed at exit (the
    `fmu_path` fixture of conftest.py returns it; tests that need it outside a fixture, such as
    the sweep command lines, call it directly)."""
    dest = tempfile.mkdtemp(prefix="fmu_build_")
    atexit.register(shutil.rmtree, dest, ignore_errors=True)
    return build_fmu(dest)


def run_driver(fmu: str, driver: str, *, timeout: float = 120, env: dict | None = None,
               **kwargs) -> dict:
    """Run tests/drivers/<module>.py's <function>(fmu, **kwargs) in a fresh process.

    `driver` is "module.function"; kwargs must be JSON-able, and so must the returned dict (NaN
    passes as in json). The process runs drivers/_runner.py with cwd and TMPDIR in an empty temp
    folder (so neither the repository nor a stray file is importable by accident, and fmpy's
    extraction folder is removed with it) and without PYTHONPATH; its sys.path gets only the
    drivers' folder (as the script's folder). It leaves through os._exit after printing the result
    (see _runner.py). `env` adds environment variables. Raises AssertionError with the driver's
    output if it fails.
    """
    with tempfile.TemporaryDirectory(prefix="fmu_run_") as tmp:
        args = Path(tmp) / "args.json"
        args.write_text(json.dumps({"fmu": str(fmu), "driver": driver, "kwargs": kwargs}))
        env = {**{k: v for k, v in os.environ.items() if k != "PYTHONPATH"}, **(env or {})}
        env["TMPDIR"] = tmp
        proc = subprocess.run([sys.executable, str(DRIVERS / "_runner.py"), str(args)], cwd=tmp,
                              env=env, capture_output=True, text=True, timeout=timeout)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith(MARK)]
    if proc.returncode != 0 or not lines:
        raise AssertionError(f"FMU driver {driver} failed (rc {proc.returncode}):\n"
                             f"{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    return json.loads(lines[-1][len(MARK):])
