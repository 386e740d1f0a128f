"""FMU state: rollback, serialization into a new instance and a new process, for each fidelity.

The state holds the whole integrator state (FEM displacement, velocity, multipliers, proxy
angle, last torque, work), the FMU time and input and the parameters, so continuations must be
bit-identical, not merely close.
"""
import pytest

from fmu_helpers import FIDELITIES, run_fmu

# inputs replayed after the snapshot: varying torque and irregular step sizes
REPLAY = "[(0.3, 0.01), (-0.2, 0.02), (0.0, 0.005), (0.5, 0.015)]"


def _replay(name="fmu"):
    return f"""
def replay({name}):
    out = []
    for Mz, h in {REPLAY}:
        assert {name}.step(h, Mz=Mz) == 0, {name}.log[-2:]
        out.append({name}.get("theta", "omega", "alpha", "energy"))
    return out
"""


@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_rollback_replays_bit_identically(fidelity):
    res = run_fmu(prelude=_replay(), body=f"""
        fmu = Instance(FMU); assert fmu.init(maxh=0.06, fidelity={fidelity!r}, theta0=0.4) == 0
        fmu.run(0.1, 0.01, 3)
        t_snap = fmu.t
        s = fmu.fmu.getFMUstate()
        first = replay(fmu)
        outs = []
        for _ in range(2):  # a state can be restored more than once
            fmu.fmu.setFMUstate(s)
            fmu.t = t_snap
            outs.append(replay(fmu))
        fmu.fmu.freeFMUstate(s)
        result["first"], result["again"] = first, outs
        result["errors"] = fmu.errors()
        fmu.free()
    """)
    assert res["errors"] == []
    assert res["again"][0] == res["first"] and res["again"][1] == res["first"]
    assert res["first"][0] != res["first"][1]  # the replay does move the pendulum


def test_rollback_also_restores_the_input_and_time():
    res = run_fmu("""
        fmu = Instance(FMU); assert fmu.init(maxh=0.06, fidelity="rigid") == 0
        fmu.run(0.1, 0.01, 2)
        s = fmu.fmu.getFMUstate()
        fmu.run(0.7, 0.01, 2)
        fmu.fmu.setFMUstate(s)
        result["Mz"] = fmu.get("Mz")
        result["old_time"] = fmu.step(0.01, t=0.02)  # the restored FMU time is 0.02 again
        result["new_time"] = fmu.step(0.01, t=0.04)
        fmu.free()
    """)
    assert res["Mz"] == 0.1 and res["old_time"] == 0 and res["new_time"] == 2


@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_serialized_state_continues_identically_in_a_new_instance_and_process(fidelity):
    # the receiving instance runs another fidelity, so restoring must rebuild the model
    other_fidelity = FIDELITIES[(FIDELITIES.index(fidelity) + 1) % len(FIDELITIES)]
    first = run_fmu(prelude=_replay(), body=f"""
        import base64
        fmu = Instance(FMU); assert fmu.init(maxh=0.06, theta0=0.4, fidelity={fidelity!r}) == 0
        fmu.run(0.1, 0.01, 3)
        s = fmu.fmu.getFMUstate()
        data = fmu.fmu.serializeFMUstate(s)
        result["t"] = fmu.t
        result["bytes"] = base64.b64encode(bytes(data)).decode()
        result["orig"] = replay(fmu)
        fmu.free()
        # new instance in this process, initialized with other parameters: the state carries
        # its own (maxh=0.06, theta0=0.4, its fidelity)
        other = Instance(FMU, "other")
        assert other.init(fidelity={other_fidelity!r}, maxh=0.06) == 0
        other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(data))
        other.t = result["t"]
        result["other"] = replay(other)
        result["params"] = other.get("fidelity", "theta0")
        result["errors"] = other.errors()
        other.free()
    """)
    assert first["errors"] == []
    assert first["other"] == first["orig"]
    assert first["params"] == [fidelity, 0.4]
    second = run_fmu(prelude=_replay(), body=f"""
        import base64
        fmu = Instance(FMU, "fresh"); assert fmu.init(maxh=0.06, theta0=0.4) == 0  # full
        data = base64.b64decode({first["bytes"]!r})
        fmu.fmu.setFMUstate(fmu.fmu.deSerializeFMUstate(data))
        fmu.t = {first["t"]!r}
        result["cont"] = replay(fmu)
        result["errors"] = fmu.errors()
        fmu.free()
    """)
    assert second["errors"] == []
    assert second["cont"] == first["orig"]


def test_corrupt_serialized_state_is_rejected_and_loses_nothing():
    res = run_fmu("""
        fmu = Instance(FMU); assert fmu.init(maxh=0.06, fidelity="rigid") == 0
        fmu.run(0.1, 0.01, 2)
        before = fmu.get("theta", "omega")
        bad = fmu.fmu.deSerializeFMUstate(b"not a state")
        n = len(fmu.log)
        st, _ = fmu.status(fmu.fmu.setFMUstate, bad)
        result["status"] = st
        result["msgs"] = fmu.log[n:]
        result["same"] = fmu.get("theta", "omega") == before
        result["step"] = fmu.step(0.01, Mz=0.1)
        fmu.free()
    """)
    assert res["status"] != 4  # pythonfmu 0.7.0 reports OK; the log carries the Error
    assert res["msgs"][0][0] == 3 and "setFMUstate failed, state unchanged" in res["msgs"][0][1]
    assert "cannot deserialize FMU state" in res["msgs"][0][1]
    assert res["same"] is True and res["step"] == 0
