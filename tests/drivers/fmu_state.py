"""Drivers of tests/test_fmu_state.py: rollback and serialized states."""
import base64

from fmu_instance import Instance

# inputs replayed after the snapshot: varying torque and irregular step sizes (Mz, h)
REPLAY = [(0.3, 0.01), (-0.2, 0.02), (0.0, 0.005), (0.5, 0.015)]


def replay(inst):
    """Every output after each step of REPLAY."""
    out = []
    for Mz, h in REPLAY:
        assert inst.step(h, Mz=Mz) == 0, inst.log[-2:]
        out.append(inst.outputs())
    return out


def whole(inst):
    """Every output and the serialized state: what a refused setFMUstate must keep."""
    return [inst.outputs(), base64.b64encode(inst.state_bytes()).decode()]


def rollback(fmu, fidelity):
    """Snapshot after 3 steps, replay, restore twice and replay again."""
    inst = Instance(fmu)
    assert inst.init(maxh=0.06, fidelity=fidelity, theta0=0.4) == 0
    inst.run(0.1, 0.01, 3)
    t_snap = inst.t
    s = inst.fmu.getFMUstate()
    first = replay(inst)
    outs = []
    for _ in range(2):  # a state can be restored more than once
        inst.fmu.setFMUstate(s)
        inst.t = t_snap
        outs.append(replay(inst))
    inst.fmu.freeFMUstate(s)
    result = {"first": first, "again": outs, "errors": inst.errors()}
    inst.free()
    return result


def rollback_input_and_time(fmu):
    """A restored state brings back the input Mz and the FMU time."""
    inst = Instance(fmu)
    assert inst.init(maxh=0.06, fidelity="rigid") == 0
    inst.run(0.1, 0.01, 2)
    s = inst.fmu.getFMUstate()
    inst.run(0.7, 0.01, 2)
    inst.fmu.setFMUstate(s)
    result = {"Mz": inst.get("Mz")}
    result["old_time"] = inst.step(0.01, t=0.02)  # the restored FMU time is 0.02 again
    result["new_time"] = inst.step(0.01, t=0.04)
    inst.free()
    return result


def serialize(fmu, fidelity, other_fidelity):
    """Serialize after 3 steps, replay; restore into a new instance of another fidelity and
    other parameters (the state carries its own: maxh=0.06, theta0=0.4, its fidelity)."""
    inst = Instance(fmu)
    assert inst.init(maxh=0.06, theta0=0.4, fidelity=fidelity) == 0
    inst.run(0.1, 0.01, 3)
    s = inst.fmu.getFMUstate()
    data = inst.fmu.serializeFMUstate(s)
    result = {"t": inst.t, "bytes": base64.b64encode(bytes(data)).decode()}
    result["orig"] = replay(inst)
    inst.free()
    other = Instance(fmu, "other")
    assert other.init(fidelity=other_fidelity, maxh=0.06) == 0
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(data))
    other.t = result["t"]
    result["other"] = replay(other)
    result["params"] = other.get("fidelity", "theta0")
    result["errors"] = other.errors()
    other.free()
    return result


def deserialize(fmu, state_b64, t):
    """Restore a serialized state in this (new) process into an instance of the default
    fidelity (the state carries its own)."""
    inst = Instance(fmu, "fresh")
    assert inst.init(maxh=0.06, theta0=0.4) == 0
    data = base64.b64decode(state_b64)
    inst.fmu.setFMUstate(inst.fmu.deSerializeFMUstate(data))
    inst.t = t
    result = {"cont": replay(inst), "errors": inst.errors()}
    inst.free()
    return result


def corrupt_state(fmu):
    """setFMUstate with bytes that are not a state."""
    inst = Instance(fmu)
    assert inst.init(maxh=0.06, fidelity="rigid") == 0
    inst.run(0.1, 0.01, 2)
    before = whole(inst)
    bad = inst.fmu.deSerializeFMUstate(b"not a state")
    n = len(inst.log)
    st, _ = inst.status(inst.fmu.setFMUstate, bad)
    result = {"status": st, "msgs": inst.log[n:], "same": whole(inst) == before}
    result["step"] = inst.step(0.01, Mz=0.1)
    inst.free()
    return result


def old_format_state(fmu):
    """setFMUstate with a state of the previous format (the classes lived elsewhere then)."""
    import json
    inst = Instance(fmu)
    assert inst.init(maxh=0.06, fidelity="rigid") == 0
    inst.run(0.1, 0.01, 2)
    before = whole(inst)
    doc = json.loads(bytes(inst.fmu.serializeFMUstate(inst.fmu.getFMUstate())).decode())
    doc["format"] = "FEMPendulum-state-1"
    doc["model"]["__dataclass__"] = "fmu_pendulum.rigid:RigidState"
    n = len(inst.log)
    bad = inst.fmu.deSerializeFMUstate(json.dumps(doc).encode())
    st, _ = inst.status(inst.fmu.setFMUstate, bad)
    result = {"status": st, "msgs": inst.log[n:], "same": whole(inst) == before}
    result["step"] = inst.step(0.01, Mz=0.1)
    inst.free()
    return result
