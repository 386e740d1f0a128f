"""Drivers of tests/test_fmu_errors.py: bad steps, step failures, invalid parameters, the log."""
import base64
import math
import time

from fmu_instance import Instance


def kept(inst, Mz):
    """Every output and the serialized state (`Instance.outputs`, `state_bytes`) with the input
    set back to Mz: a step that was refused must leave both as they were (the outputs that
    depend on the input, alpha, are compared at the same input)."""
    inst.set(Mz=Mz)
    return [inst.outputs(), base64.b64encode(inst.state_bytes()).decode()]


def bad_steps(fmu, fidelity):
    """Nine invalid doStep calls after two good steps: status, log lines and `kept` after each,
    then one valid step; `continued` compares the whole run (every output) with an undisturbed
    one."""
    ref = Instance(fmu, "ref")
    assert ref.init(maxh=0.06, fidelity=fidelity) == 0
    ref_traj = ref.trace(0.2, 0.01, 3)
    ref.free()

    inst = Instance(fmu)
    assert inst.init(maxh=0.06, fidelity=fidelity) == 0
    good = inst.trace(0.2, 0.01, 2)
    before = kept(inst, 0.2)
    cases = {"Mz nan": dict(h=0.01, Mz=math.nan), "Mz inf": dict(h=0.01, Mz=-math.inf),
             "h zero": dict(h=0.0, Mz=0.2), "h negative": dict(h=-0.01, Mz=0.2),
             "h nan": dict(h=math.nan, Mz=0.2), "h inf": dict(h=math.inf, Mz=0.2),
             "t ahead": dict(h=0.01, Mz=0.2, t=inst.t + 0.005),
             "t behind": dict(h=0.01, Mz=0.2, t=0.0),
             "t nan": dict(h=0.01, Mz=0.2, t=math.nan)}
    out = {}
    for name, kw in cases.items():
        n = len(inst.log)
        st = inst.step(**kw)
        out[name] = [st, [m for s, m in inst.log[n:]], kept(inst, 0.2)]
    good += inst.trace(0.2, 0.01, 1)  # a valid step continues as if nothing happened
    inst.free()
    return {"cases": out, "before": before, "continued": good == ref_traj}


def step_failure(fmu, fidelity, Mz, h, params=None):
    """One step the model cannot take (torque Mz over h) between valid steps of 0.2 N m over
    0.01 s, on maxh 0.06, dt_max 0.1 and `params`: its status, log and duration [s], whether
    every output and the serialized state are as before (`kept`), whether the run then goes on
    bit for bit like one without the failed step, and the active model before and after."""
    init = dict(maxh=0.06, dt_max=0.1, fidelity=fidelity, **(params or {}))
    ref = Instance(fmu, "ref")
    assert ref.init(**init) == 0
    ref_traj = ref.trace(0.2, 0.01, 2)
    ref.free()
    inst = Instance(fmu)
    assert inst.init(**init) == 0
    traj = inst.trace(0.2, 0.01, 1)
    before = kept(inst, 0.2)
    n = len(inst.log)
    t0 = time.perf_counter()
    result = {"status": inst.step(h, Mz=Mz), "seconds": time.perf_counter() - t0}
    result["msgs"] = [m for s, m in inst.log[n:]]
    result["same"] = kept(inst, 0.2) == before
    result["active"] = inst.get("fidelity_active")
    traj += inst.trace(0.2, 0.01, 1)
    result["continued"] = traj == ref_traj
    inst.free()
    return result


def invalid_parameters(fmu, cases):
    """For each (params, _) of `cases`: exit status, init log, one step's status and log, θ."""
    out = []
    for params, _ in cases:
        inst = Instance(fmu)
        n0 = len(inst.log)
        exit_status = inst.init(**dict(params, maxh=params.get("maxh", 0.06)))
        init_log = inst.log[n0:]
        n1 = len(inst.log)
        step_status = inst.step(0.01, Mz=0.1)
        out.append([exit_status, init_log, step_status, inst.log[n1:], inst.get("theta")])
        inst.free()
    return {"out": out}


def percent_in_message(fmu):
    """A parameter value with printf directives, echoed in the initialization error."""
    inst = Instance(fmu)
    inst.init(maxh=0.06, fidelity="50%d%s%n")
    log = inst.log
    inst.free()
    return {"log": log}


def fixed_after_initialization(fmu):
    """Setting parameters after initialization: values kept, log, next step."""
    inst = Instance(fmu)
    assert inst.init(maxh=0.06, fidelity="full") == 0
    inst.set(maxh=0.01, fidelity="rigid")
    result = {"values": inst.get("maxh", "fidelity"), "log": list(inst.log)}
    result["step"] = inst.step(0.01, Mz=0.1)
    inst.free()
    return result
