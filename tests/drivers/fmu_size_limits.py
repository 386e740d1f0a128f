"""Drivers of tests/test_fmu_size_limits.py: oversized or absurd parameter sets at initialization."""
import time

from fmu_instance import Instance


def refuse_then_reset(fmu, fidelity, bad_sets):
    """For each bad parameter set: initialize (timed), step, fmi2Reset, initialize validly, step."""
    out = []
    for bad in bad_sets:
        inst = Instance(fmu)
        t0 = time.perf_counter()
        st = inst.init(fidelity=fidelity, **bad)
        elapsed = time.perf_counter() - t0
        errors = inst.errors()
        refused = inst.step(0.01, Mz=0.1)
        reset = inst.status(inst.fmu.reset)[0]
        ok = inst.init(fidelity=fidelity, maxh=0.06)
        stepped = inst.step(0.01, Mz=0.1)
        theta = inst.get("theta")
        inst.free()
        out.append([st, elapsed, errors, refused, reset, ok, stepped, theta])
    return {"out": out}
