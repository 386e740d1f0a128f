"""Drivers of tests/test_fmu_variable_step.py."""
from fmu_instance import Instance


def final_thetas(fmu, runs, Mz=0.2, fidelity="full"):
    """θ at the end of each run and the model that computed its last step (fidelity_active);
    a run is {"steps": [h, ...], "dt_max": ..}, on maxh 0.06 at constant Mz, one fresh instance
    per run of `fidelity`; a run may set "theta_tol" [rad]."""
    out, active = [], []
    for r in runs:
        f = Instance(fmu)
        extra = {"theta_tol": r["theta_tol"]} if "theta_tol" in r else {}
        assert f.init(maxh=0.06, dt_max=r["dt_max"], fidelity=fidelity, **extra) == 0
        for h in r["steps"]:
            assert f.step(h, Mz=Mz) == 0, f.log
        out.append(f.get("theta"))
        active.append(f.get("fidelity_active"))
        f.free()
    return {"th": out, "active": active}
