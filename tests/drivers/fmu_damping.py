"""Driver of tests/test_fmu_damping.py: the damping parameter, its calculated factor and the
dissipated energy through fmpy."""
from fmu_instance import Instance


def damped_and_undamped(fmu):
    """The soft body (coarse mesh, gravity off) kicked by 0.5 N m for 0.05 s, then free for
    0.25 s, damped at 10 % and undamped; and two refused damping ratios."""
    out = {}
    for name, zeta in (("damped", 0.1), ("undamped", 0.0)):
        inst = Instance(fmu, name)
        assert inst.init(fidelity="full", E=1e8, maxh=0.06, gravity=False,
                         damping_ratio=zeta) == 0
        row = {"beta": inst.get("damping_beta"), "f1": inst.get("f1")}
        inst.run(0.5, 0.01, 5)
        row["after_kick"] = inst.get("energy", "energy_dissipated")
        inst.run(0.0, 0.01, 25)
        row["end"] = inst.get("energy", "energy_dissipated")
        row["errors"] = inst.errors()
        inst.free()
        out[name] = row
    for bad in (1.5, -0.1):
        inst = Instance(fmu, "bad")
        out[f"bad {bad}"] = {"init": inst.init(fidelity="full", maxh=0.06, damping_ratio=bad),
                             "log": [m for _, m in inst.log], "step": inst.step(0.01)}
        inst.free()
    return out
