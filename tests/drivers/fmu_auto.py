"""Drivers of tests/test_fmu_auto.py: fidelity auto's hand-over seen through fmpy."""
import base64

from fmu_instance import Instance

PARAMS = dict(maxh=0.06, E=1e8, gravity=False)   # soft: 20 Hz first mode
H, N = 0.01, 45      # 0.1 N m for 0.3 s (reduced), then 0.6 N m (beyond its range: full)


def torque(k):
    return 0.1 if k < 30 else 0.6


def _run(inst, k0, n, outputs=None):
    """Steps k0 .. n-1: [θ, ω, tip deflection, active model] after each; every output after
    each appended to `outputs` if given."""
    out = []
    for k in range(k0, n):
        assert inst.step(H, Mz=torque(k)) == 0, inst.log[-3:]
        out.append(inst.get("theta", "omega", "tip_deflection") + [inst.get("fidelity_active")])
        if outputs is not None:
            outputs.append(inst.outputs())
    return out


def hand_over(fmu, snapshots):
    """Run auto and full side by side; serialize auto's state before the steps `snapshots`
    and replay each into a new instance."""
    auto = Instance(fmu, "auto")
    assert auto.init(fidelity="auto", **PARAMS) == 0
    states, traj, outputs = {}, [], []
    for k in range(N):
        if k in snapshots:
            states[k] = auto.state_bytes()
        traj += _run(auto, k, k + 1, outputs)
    log = [m for s, m in auto.log]
    auto.free()
    full = Instance(fmu, "full")
    assert full.init(fidelity="full", **PARAMS) == 0
    ref = _run(full, 0, N)
    full.free()
    replays = {}
    for k, data in states.items():
        inst = Instance(fmu, f"replay{k}")
        assert inst.init(fidelity="auto", **PARAMS) == 0
        s = inst.fmu.deSerializeFMUstate(data)
        inst.fmu.setFMUstate(s)
        inst.fmu.freeFMUstate(s)
        inst.t = k * H
        replayed = []
        _run(inst, k, N, replayed)
        replays[str(k)] = replayed
        inst.free()
    return {"traj": traj, "outputs": outputs, "ref": ref, "log": log, "replays": replays,
            "bytes": {str(k): len(base64.b64encode(v)) for k, v in states.items()}}
