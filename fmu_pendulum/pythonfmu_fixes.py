"""Workarounds for three defects of pythonfmu 0.7.0's export library (the C++ binary inside the
.fmu, source pythonfmu-export/src/pythonfmu/PySlaveInstance.cpp), applied from the slave so that
every host that loads the .fmu benefits. docs/fmu.md ("pythonfmu 0.7.0: exit, reset, memory")
has the evidence (valgrind, gdb) and the measurements.

1. Heap corruption at process exit. The library keeps its interpreter guard in a static
   `std::shared_ptr<PyState> pyState` and resets it from an ELF destructor
   (`onLibraryUnload` -> `finalizePythonInterpreter`: `pyState = nullptr`). The library cannot
   be unloaded before exit (its GNU_UNIQUE symbols make glibc treat it as NODELETE, so fmpy's
   dlclose keeps it), and at exit the C++ static destructor of `pyState` runs first and frees the
   control block; the ELF destructor then decrements the use count inside that freed 128-byte
   block, i.e. the `bk` pointer of a free malloc chunk, and glibc aborts later with "corrupted
   double-linked list". `release_at_exit` calls `finalizePythonInterpreter` from a Python atexit
   handler, which runs in Py_Finalize before the C exit handlers: the shared_ptr is then empty
   and both destructors do nothing.
2. fmi2Reset and fmi2FreeInstance only drop the C++ reference to the Python slave object. Its
   variable getters close over `self`, so it lives on in a reference cycle, with its model
   (meshes, matrices, several MB), until the next full garbage collection. `collect_dropped`
   runs that collection when the next slave object is created, before its model is built.
3. On every fmi2Instantiate the library re-executes the entry module's source in the module's
   namespace with a fresh locals dict (to find the Fmi2Slave subclass) and then calls
   Py_DECREF on the module's __dict__, which `PyModule_GetDict` only lent it: one reference
   lost per instantiation. `compensate_reexecution` gives that reference back.
"""
from __future__ import annotations

import atexit
import ctypes
import gc
import sys
import weakref
from pathlib import Path

_FINALIZERS: dict[str, object] = {}  # export library path -> its finalizePythonInterpreter
_SLAVES = weakref.WeakSet()          # slave objects not yet freed by reference counting


def compensate_reexecution(module_globals: dict, module_locals: dict) -> None:
    """Call as `compensate_reexecution(globals(), locals())` at module level of the entry module:
    when pythonfmu re-executes it (its locals are not its globals then), take the reference to
    the module dict that pythonfmu will drop."""
    if module_locals is not module_globals:
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(module_globals))


def release_at_exit(resources: str | None) -> None:
    """Register the export library of the FMU extracted above `resources` (each extracted copy
    is a library of its own, with its own `pyState`) for `finalizePythonInterpreter` at exit."""
    if not resources or not sys.platform.startswith("linux"):
        return  # the defect is measured on Linux; the Windows DLL unloads differently
    for lib in (Path(resources).parent / "binaries" / "linux64").glob("*.so"):
        key = str(lib.resolve())
        if key in _FINALIZERS:
            continue
        try:  # the host has loaded it already: dlopen returns that same library
            finalize = ctypes.CDLL(key).finalizePythonInterpreter
        except (OSError, AttributeError):
            continue
        finalize.restype, finalize.argtypes = None, []
        _FINALIZERS[key] = finalize


@atexit.register
def _finalize_export_libraries() -> None:
    # empties the library's shared_ptr. With Python run by the host (fmpy, Dask workers) PyState
    # owns no interpreter and destroying it only joins its finished thread. In a C host PyState
    # runs this Py_Finalize from the static destructor itself, which has already taken the
    # count to zero: the call then only clears the pointer (such a host crashes in NGSolve's
    # atexit handler anyway, with or without this one; docs/fmu.md)
    for finalize in _FINALIZERS.values():
        finalize()


def collect_dropped(slave) -> None:
    """Call first in the slave's __init__: frees the slave objects pythonfmu has dropped (at
    fmi2Reset or fmi2FreeInstance) before this one builds its model. A full collection costs
    about 20 ms with NGSolve loaded, so it runs only if an earlier slave object is still there."""
    if len(_SLAVES):
        gc.collect()
    _SLAVES.add(slave)
