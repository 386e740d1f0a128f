"""Test helpers for the FMU (pytest side): build it, drive it in a fresh Python process.

* `build_fmu(dest)` runs `python build_fmu.py --dest <dest>` in a subprocess, exactly as a user
  would; `tests/conftest.py` turns it into the session fixture `fmu_path`.
* `run_drivers(fmu, [DriverCall("module.function", kwargs), ...])` calls driver functions of
  `tests/drivers/` one after another in ONE FRESH interpreter whose only view of the model is
  the built .fmu through fmpy, and returns each function's JSON-able dict (or the DriverError of
  a call that failed: its traceback, its own). `run_driver(fmu, "module.function", **kwargs)` is
  one call alone, raising its DriverError; the `fmu_check` fixture of conftest.py batches the
  calls of one fidelity through `run_drivers`. A fresh process is required: loading the FMU in
  the process that imported fmu_pendulum would run the repository's modules instead of the
  packaged copy and hide missing files. The driver side (`drivers/fmu_instance.py`: `Instance`,
  `extracted`) imports nothing of fmu_pendulum; every instance of a process shares one
  extraction of the .fmu.
"""
from __future__ import annotations

import atexit
import contextlib
import functools
import json
import os
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

TESTS = Path(__file__).resolve().parent
REPO = TESTS.parent
DRIVERS = TESTS / "drivers"
MARK = "@@RESULT@@"  # the line prefix drivers/_runner.py prints the result after
# every model fidelity the FMU offers; the FMU behaviours must hold for each (issue 6)
FIDELITIES = ("full", "reduced", "rigid", "auto")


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


@dataclass(frozen=True)
class DriverCall:
    """One call of tests/drivers/<module>.py's <function>(fmu, **kwargs); `timeout` [s] bounds
    this call alone (the process is killed when its result is not back in time)."""
    driver: str
    kwargs: dict = field(default_factory=dict)
    timeout: float = 120


class DriverError(AssertionError):
    """A driver call raised (its traceback), timed out, or its process died (the output)."""


def _clean_env(tmp: str, env: dict | None) -> dict:
    env = {**{k: v for k, v in os.environ.items() if k != "PYTHONPATH"}, **(env or {})}
    env["TMPDIR"] = tmp
    return env


class _Lines:
    """The lines of a process's stdout, each waited for until a deadline."""

    def __init__(self, stream):
        self.stream, self.buf, self.lines = stream, b"", []

    def next(self, deadline: float) -> bytes | None:
        """The next line (with its newline); None at the deadline, b"" at the end."""
        while not self.lines:
            wait = max(0.0, deadline - time.monotonic())
            ready, _, _ = select.select([self.stream], [], [], wait)
            if not ready:
                return None
            chunk = os.read(self.stream.fileno(), 1 << 16)
            if not chunk:
                rest, self.buf = self.buf, b""
                return rest
            *lines, self.buf = (self.buf + chunk).split(b"\n")
            self.lines += [ln + b"\n" for ln in lines]
        return self.lines.pop(0)


def _tail(text: list[bytes], limit: int = 4000) -> str:
    return b"".join(text)[-limit:].decode(errors="replace")


def _one_process(fmu: str, calls: list[DriverCall], env: dict | None) -> list:
    """Run `calls` in order in ONE fresh process; the outcome of each call that got one
    (a result dict or a DriverError), in order. Stops at the first call that times out or during
    which the process dies: that call gets the DriverError, the later ones no outcome."""
    outcomes: list = []
    with tempfile.TemporaryDirectory(prefix="fmu_run_") as tmp:
        args = Path(tmp) / "args.json"
        args.write_text(json.dumps({"fmu": str(fmu), "calls": [
            {"id": i, "driver": c.driver, "kwargs": c.kwargs} for i, c in enumerate(calls)]}))
        with open(Path(tmp) / "stderr.txt", "w+") as err:
            proc = subprocess.Popen([sys.executable, str(DRIVERS / "_runner.py"), str(args)],
                                    cwd=tmp, env=_clean_env(tmp, env), stdout=subprocess.PIPE,
                                    stderr=err, start_new_session=True)
            lines, text = _Lines(proc.stdout), []  # text: the current call's own prints
            while len(outcomes) < len(calls):
                call = calls[len(outcomes)]
                deadline = time.monotonic() + call.timeout
                while (line := lines.next(deadline)) and not line.startswith(MARK.encode()):
                    text.append(line)
                if not line:  # the deadline (None) or the end of the output (b"")
                    if line is None:
                        with contextlib.suppress(ProcessLookupError):
                            os.killpg(proc.pid, signal.SIGKILL)
                    rc = proc.wait()
                    err.seek(0)
                    why = (f"timed out after {call.timeout} s" if line is None
                           else f"its process ended (rc {rc}) before the result")
                    outcomes.append(DriverError(f"FMU driver {call.driver} {why}:\n"
                                                f"{_tail(text)}\n{err.read()[-4000:]}"))
                    return outcomes
                out = json.loads(line[len(MARK):])
                outcomes.append(out["result"] if "result" in out else DriverError(
                    f"FMU driver {call.driver} failed:\n{_tail(text)}\n{out['error']}"))
                text = []
            proc.stdout.close()
            rc = proc.wait()
            if rc != 0:  # the interpreter's exit failed after the calls: every call is suspect
                err.seek(0)
                outcomes = [DriverError(f"FMU driver process of {[c.driver for c in calls]} "
                                        f"exited with rc {rc} after its calls:\n"
                                        f"{err.read()[-4000:]}")] * len(outcomes)
    return outcomes


def driver_process(fmu: str, driver: str, *, timeout: float = 120, **kwargs
                   ) -> subprocess.CompletedProcess:
    """Run one driver call alone in a fresh process (as `run_drivers`) and return the finished
    process, whatever happened: for tests of the process itself (its exit status, what it
    printed after the call). The call's line is MARK + {"id": 0, "result" | "error": ...}."""
    with tempfile.TemporaryDirectory(prefix="fmu_run_") as tmp:
        args = Path(tmp) / "args.json"
        args.write_text(json.dumps({"fmu": str(fmu), "calls": [
            {"id": 0, "driver": driver, "kwargs": kwargs}]}))
        return subprocess.run([sys.executable, str(DRIVERS / "_runner.py"), str(args)], cwd=tmp,
                              env=_clean_env(tmp, None), capture_output=True, text=True,
                              timeout=timeout)


def run_drivers(fmu: str, calls: list[DriverCall], *, env: dict | None = None) -> list:
    """Run the driver calls one after another in one fresh process (a new one only after a call
    that killed its process or timed out); for each call its JSON-able result dict, or the
    DriverError that says why it has none (its traceback: one failing call fails only itself).

    The process runs drivers/_runner.py with cwd and TMPDIR in an empty temp folder (so neither
    the repository nor a stray file is importable by accident, and fmpy's extraction folder is
    removed with it) and without PYTHONPATH; its sys.path gets only the drivers' folder (as the
    script's folder). It ends with a normal interpreter exit, which must give status 0: an abort
    at exit fails every call of that process. `env` adds environment variables.
    """
    outcomes: list = []
    while len(outcomes) < len(calls):
        outcomes += _one_process(fmu, calls[len(outcomes):], env)
    return outcomes


def run_driver(fmu: str, driver: str, *, timeout: float = 120, env: dict | None = None,
               **kwargs) -> dict:
    """Run tests/drivers/<module>.py's <function>(fmu, **kwargs) alone in a fresh process (as
    `run_drivers`); kwargs must be JSON-able, and so must the returned dict (NaN passes as in
    json). Raises DriverError (an AssertionError) with the driver's output if it fails."""
    (out,) = run_drivers(fmu, [DriverCall(driver, kwargs, timeout)], env=env)
    if isinstance(out, DriverError):
        raise out
    return out
