"""Drivers of tests/test_fmu_exit.py: clean exit and flat memory of the FMU's instances.

The export library of pythonfmu 0.7.0 keeps a static `std::shared_ptr<PyState> pyState`; when it
is still set as the C exit handlers start, the library's ELF destructor writes into the freed
control block (fmu_pendulum/pythonfmu_fixes.py, docs/fmu.md). `live_pystate` reads that static
through the library's symbol table (the binary is not stripped), which makes the condition
testable in every run, while the abort it leads to depends on the heap layout of the run.
"""
from __future__ import annotations

import atexit
import ctypes
import gc
import json
import shutil
import struct
import sys
from pathlib import Path

from fmu_instance import Instance

EXIT_MARK = "@@EXIT@@"  # line printed by the atexit probe
PYSTATE = "_ZN12_GLOBAL__N_17pyStateE"  # (anonymous namespace)::pyState
FINALIZE = "finalizePythonInterpreter"


def elf_symbols(path: str, names: set[str]) -> dict[str, int]:
    """st_value of the named symbols in the .symtab of an ELF64 little-endian file."""
    data = Path(path).read_bytes()
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        raise ValueError(f"{path} is not an ELF64 little-endian file")
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
    # (name, type, flags, addr, offset, size, link, info, addralign, entsize)
    sections = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize)
                for i in range(shnum)]
    found = {}
    for sec in sections:
        if sec[1] != 2:  # SHT_SYMTAB
            continue
        strings = sections[sec[6]][4]
        for off in range(sec[4], sec[4] + sec[5], 24):
            st_name, _, _, _, st_value, _ = struct.unpack_from("<IBBHQQ", data, off)
            start = strings + st_name
            name = data[start:data.index(b"\0", start)].decode()
            if name in names:
                found[name] = st_value
    return found


def live_pystate(library: str) -> bool:
    """Whether the export library's static shared_ptr pyState holds a PyState now."""
    syms = elf_symbols(library, {PYSTATE, FINALIZE})
    if set(syms) != {PYSTATE, FINALIZE}:
        raise RuntimeError(f"{library}: symbols {PYSTATE}, {FINALIZE} not found")
    lib = ctypes.CDLL(library)  # already loaded: the same library
    base = ctypes.cast(getattr(lib, FINALIZE), ctypes.c_void_p).value - syms[FINALIZE]
    pointer, control = (ctypes.c_uint64 * 2).from_address(base + syms[PYSTATE])
    return bool(pointer or control)


def _library(unzipdir: str) -> str:
    return str(next((Path(unzipdir) / "binaries" / "linux64").glob("*.so")))


def _module_dict_balance() -> int:
    """References to the slave module's __dict__ minus the objects gc knows refer to it; pythonfmu
    0.7.0 lowers it by one per instantiation (a Py_DECREF it does not own)."""
    module = sys.modules["fmu_slave"]
    return sys.getrefcount(module.__dict__) - 1 - len(gc.get_referrers(module.__dict__))


def exit_state(fmu, copies=2, cycles=2, fidelities=("full", "reduced", "rigid")):
    """`cycles` instantiate/initialize/step/free cycles on each of `copies` extracted copies of
    the .fmu (the fidelities in turn), then a normal exit. An atexit probe, registered before the
    first instantiation and so run after the ones the FMU registers, prints whether each copy's
    library still holds its PyState when the C exit handlers are about to run."""
    from fmpy import extract

    dirs = [extract(fmu) for _ in range(copies)]
    for d in dirs:
        atexit.register(shutil.rmtree, d, ignore_errors=True)
    libraries = [_library(d) for d in dirs]

    def probe():
        print(EXIT_MARK + json.dumps({"live_pystate": [live_pystate(lib) for lib in libraries]}),
              flush=True)

    atexit.register(probe)
    balance, k = [], 0
    for _ in range(cycles):
        for d in dirs:
            inst = Instance(fmu, f"exit{k}", unzipdir=d)
            assert inst.init(maxh=0.06, fidelity=fidelities[k % len(fidelities)]) == 0
            assert inst.step(0.01, Mz=0.1) == 0
            inst.free()
            balance.append(_module_dict_balance())
            k += 1
    return {"module_dict_balance": balance, "live_pystate_now": [live_pystate(lib)
                                                                 for lib in libraries]}


def _rss_mb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0


def _live_mb():
    """RSS after a full collection and malloc_trim: what is still in use (the RSS also holds
    memory glibc keeps for reuse)."""
    gc.collect()
    ctypes.CDLL("libc.so.6").malloc_trim(0)
    return _rss_mb()


def reset_memory(fmu, resets=8, fidelity="full"):
    """RSS [MB] after the first initialization and after each fmi2Reset + initialization + one
    step of one instance (what a sweep worker does for every run), the wall time [s] of each
    reset, and the live memory at the end (see _live_mb)."""
    import time

    inst = Instance(fmu)
    assert inst.init(fidelity=fidelity) == 0
    assert inst.step(0.01, Mz=0.1) == 0
    rss, wall = [_rss_mb()], []
    for _ in range(resets):
        start = time.perf_counter()
        inst.fmu.terminate()
        inst.fmu.reset()
        assert inst.init(fidelity=fidelity) == 0
        assert inst.step(0.01, Mz=0.1) == 0
        wall.append(time.perf_counter() - start)
        rss.append(_rss_mb())
    live = _live_mb()
    inst.free()
    return {"rss": rss, "wall": wall, "live_end": live}


def cycle_memory(fmu, cycles=8, fidelity="full"):
    """RSS [MB] after each instantiate/initialize/step/free cycle, and the live memory at the
    end (see _live_mb)."""
    rss = []
    for k in range(cycles):
        inst = Instance(fmu, f"cycle{k}")
        assert inst.init(fidelity=fidelity) == 0
        assert inst.step(0.01, Mz=0.1) == 0
        inst.free()
        rss.append(_rss_mb())
    return {"rss": rss, "live_end": _live_mb()}
