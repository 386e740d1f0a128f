"""FMI 2 helpers shared by the plants: logging callbacks, one extracted copy per FMU and process,
and parameter values in their variable's type."""
from __future__ import annotations

import atexit
import functools
import shutil
from ctypes import byref

FMI2_ERROR = 3  # fmi2Status: OK 0, Warning 1, Discard 2, Error 3, Fatal 4


def fmi_callbacks(log: list):
    """FMI 2 callbacks that log into `log`, with fmpy's allocator.

    The C proxy of fmpy formats the printf-style message as a C host would.

    Parameters
    ----------
    log : list
        Receives (status, category, message) per message of the FMU.

    Returns
    -------
    fmpy.fmi2.fmi2CallbackFunctions
        Keep it referenced for the lifetime of the instance.
    """
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
    from fmpy.logging import addLoggerProxy

    def logger(component, instance_name, status, category, message):
        log.append((int(status), (category or b"").decode("utf-8", "replace"),
                    (message or b"").decode("utf-8", "replace")))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(cb))
    return cb


@functools.lru_cache(maxsize=None)
def extracted_copy(fmu_path: str) -> str:
    """The folder this process extracted `fmu_path` into (once; removed at exit).

    Parameters
    ----------
    fmu_path : str
        The .fmu file.

    Returns
    -------
    str
        The extraction folder.
    """
    from fmpy import extract

    folder = extract(fmu_path)
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    return folder


def convert_value(var, value):
    """A parameter value in the Python type of its FMU variable.

    Parameters
    ----------
    var : fmpy.model_description.ScalarVariable
        The variable (its ``type``: Real, Integer, Enumeration, Boolean or String).
    value : float, int, bool or str
        A number, a bool, or a string from a command line ("0.06", "false").

    Returns
    -------
    float, int, bool or str
    """
    if var.type == "Real":
        return float(value)
    if var.type in ("Integer", "Enumeration"):
        if isinstance(value, str):
            value = float(value)
        if int(value) != value:
            raise ValueError(f"parameter {var.name} must be an integer, got {value!r}")
        return int(value)
    if var.type == "Boolean":
        return _as_bool(value)
    return str(value)


def _as_bool(value) -> bool:
    if isinstance(value, str):
        v = value.strip().lower()
        if v in ("true", "1", "yes", "on"):
            return True
        if v in ("false", "0", "no", "off"):
            return False
        raise ValueError(f"not a Boolean: {value!r}")
    return bool(value)
