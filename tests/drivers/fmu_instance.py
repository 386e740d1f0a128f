"""Driver side of the FMU tests, imported only inside a fresh driver process (tests/drivers).

Imports nothing of fmu_pendulum. `Instance` is a small fmpy `FMU2Slave` wrapper that captures the
FMI log through fmpy's printf proxy (as a C host would see it) and returns statuses instead of
raising; `extracted` gives the one folder this process extracts the .fmu to.
"""
from __future__ import annotations

import atexit
import functools
import shutil

from fmpy.fmi1 import FMICallException


@functools.lru_cache(maxsize=None)
def _unpacked(fmu: str):
    from fmpy import extract, read_model_description
    md = read_model_description(fmu)
    d = extract(fmu)
    atexit.register(shutil.rmtree, d, ignore_errors=True)
    return md, d


def extracted(fmu: str) -> str:
    """The one folder this process extracts the .fmu to; pass it (not the .fmu) to fmpy calls
    that would extract their own copy, e.g. `fmpy.simulate_fmu(extracted(fmu), ...)`.

    Every instance in a driver process shares this copy: extracting is paid once, and the
    packaged modules are imported from one folder only (a second copy's instances would run the
    first copy's modules anyway; Python imports a module once per process).
    """
    return str(_unpacked(fmu)[1])


class Instance:
    """One FMU instance in this process; `log` collects (status, message) from the FMI logger."""

    def __init__(self, fmu: str, name: str = "pendulum", unzipdir: str | None = None):
        from ctypes import byref
        from fmpy import calloc, free
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                               fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                               fmi2CallbackLoggerTYPE)
        from fmpy.logging import addLoggerProxy

        self.md, shared = _unpacked(fmu)
        unzipdir = unzipdir or shared  # another extracted copy only if the caller made one
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.output_names = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.log: list[tuple[int, str]] = []

        def logger(component, instance, status, category, message):
            self.log.append((int(status), message.decode("utf-8", "replace")))

        self._cb = fmi2CallbackFunctions()
        self._cb_logger = fmi2CallbackLoggerTYPE(logger)  # keep alive: C holds the pointer
        self._cb.logger = self._cb_logger
        self._cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self._cb))  # printf-format the message like a C host does
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(callbacks=self._cb, loggingOn=True)
        self.t = 0.0

    # -- parameters and variables
    def set(self, **values):
        for name, value in values.items():
            v = self.vars[name]
            vr = [v.valueReference]
            if v.type == "Real":
                self.fmu.setReal(vr, [float(value)])
            elif v.type == "Integer":
                self.fmu.setInteger(vr, [int(value)])
            elif v.type == "Boolean":
                self.fmu.setBoolean(vr, [bool(value)])
            else:
                self.fmu.setString(vr, [str(value)])

    def get(self, *names):
        out = []
        for name in names:
            v = self.vars[name]
            vr = [v.valueReference]
            getter = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger,
                      "Boolean": self.fmu.getBoolean, "String": self.fmu.getString}[v.type]
            val = getter(vr)[0]
            out.append(val.decode() if isinstance(val, bytes) else val)
        return out[0] if len(out) == 1 else out

    def outputs(self) -> dict:
        """Every output variable, Reals as float.hex: equal dicts are the same outputs bit for
        bit (NaN equal to NaN, −0.0 not equal to 0.0). Reading computes the lazy ones."""
        out = {}
        for name in self.output_names:
            v = self.get(name)
            out[name] = v.hex() if isinstance(v, float) else v
        return out

    def state_bytes(self) -> bytes:
        """The FMU's whole state as serializeFMUstate gives it (model state, time, input,
        parameters)."""
        s = self.fmu.getFMUstate()
        try:
            return bytes(self.fmu.serializeFMUstate(s))
        finally:
            self.fmu.freeFMUstate(s)

    def status(self, fn, *args):
        """Call fn; return (FMI status, value): fmpy raises for status > Warning."""
        try:
            return 0, fn(*args)
        except FMICallException as e:
            return int(e.status), None

    # -- lifecycle
    def init(self, start_time: float = 0.0, tolerance: float | None = None,
             stop_time: float | None = None, **params):
        """setupExperiment (with a tolerance and a stop time if given), parameters, enter/exit
        initialization; returns the exit status."""
        self.fmu.setupExperiment(tolerance=tolerance, startTime=start_time, stopTime=stop_time)
        self.t = start_time
        self.fmu.enterInitializationMode()
        self.set(**params)
        return self.status(self.fmu.exitInitializationMode)[0]

    def step(self, h: float, Mz: float | None = None, t: float | None = None) -> int:
        """doStep from the instance's time (or t); advances the time only on success."""
        if Mz is not None:
            self.set(Mz=Mz)
        t = self.t if t is None else t
        st = self.status(self.fmu.doStep, t, h)[0]
        if st == 0:
            self.t = t + h
        return st

    def run(self, Mz: float, h: float, n: int):
        """n steps of h at constant Mz; [θ, ω] after each."""
        out = []
        for _ in range(n):
            assert self.step(h, Mz) == 0, self.log[-3:]
            out.append(self.get("theta", "omega"))
        return out

    def trace(self, Mz: float, h: float, n: int):
        """n steps of h at constant Mz; every output after each (`outputs`)."""
        out = []
        for _ in range(n):
            assert self.step(h, Mz) == 0, self.log[-3:]
            out.append(self.outputs())
        return out

    def errors(self):
        return [m for s, m in self.log if s >= 2]

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
