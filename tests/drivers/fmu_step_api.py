"""Drivers of tests/test_fmu_step_api.py: lifecycle, physics, reset, instances, memory."""
from fmu_instance import Instance


def lifecycle(fmu, fidelity):
    """Outputs before, in and after initialization, and after three free steps."""
    inst = Instance(fmu)
    result = {"start": inst.get("theta", "omega", "dt_max", "scheme", "fidelity", "order")}
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.set(maxh=0.06, theta0=0.3, omega0=-0.5, fidelity=fidelity)
    result["in_init"] = inst.get("theta", "omega")
    inst.fmu.exitInitializationMode()
    result["after_init"] = inst.get("theta", "omega", "alpha", "energy", "sigma_vm_max")
    result["steps"] = [inst.step(0.01, Mz=0.0) for _ in range(3)]
    result["after_steps"] = inst.get("theta", "omega", "alpha", "energy", "sigma_vm_max")
    result["reread"] = inst.get("energy", "sigma_vm_max")
    result["active"] = inst.get("fidelity_active")
    result["errors"] = inst.errors()
    inst.free()
    return result


def trajectory(fmu, Mz, h, n, **params):
    """[θ, ω] after each of n steps of h at constant Mz, and the lazy outputs at the end."""
    inst = Instance(fmu)
    assert inst.init(**params) == 0
    result = {"traj": inst.run(Mz, h, n), "lazy": inst.get("alpha", "energy", "sigma_vm_max")}
    inst.free()
    return result


def reset(fmu, fidelity):
    """Five steps, fmi2Reset, initialize again, the same five steps."""
    inst = Instance(fmu)
    assert inst.init(maxh=0.06, theta0=0.2, fidelity=fidelity) == 0
    first = [inst.outputs()] + inst.trace(0.1, 0.01, 5)
    inst.fmu.reset()
    result = {"after_reset": inst.get("theta", "maxh")}  # back to defaults: not initialized
    assert inst.init(maxh=0.06, theta0=0.2, fidelity=fidelity) == 0
    second = [inst.outputs()] + inst.trace(0.1, 0.01, 5)
    result["same"] = first == second
    result["errors"] = inst.errors()
    inst.free()
    return result


def two_instances(fmu, fidelity):
    """Two instances interleaved with different parameters and inputs, then each alone: every
    output after each step."""
    a, b = Instance(fmu, "a"), Instance(fmu, "b")
    assert a.init(maxh=0.06, fidelity=fidelity) == 0
    assert b.init(maxh=0.06, gravity=False, fidelity=fidelity, theta0=0.5) == 0
    ta, tb = [], []
    for _ in range(4):  # interleaved, different inputs
        ta += a.trace(0.2, 0.01, 1)
        tb += b.trace(-0.1, 0.01, 1)
    a.free()
    b.free()
    sa = Instance(fmu, "sa")
    assert sa.init(maxh=0.06, fidelity=fidelity) == 0
    ra = sa.trace(0.2, 0.01, 4)
    sa.free()
    sb = Instance(fmu, "sb")
    assert sb.init(maxh=0.06, gravity=False, theta0=0.5, fidelity=fidelity) == 0
    rb = sb.trace(-0.1, 0.01, 4)
    sb.free()
    return {"same": [ta == ra, tb == rb], "differ": ta != tb}


def _rss_mb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS"):
                return int(line.split()[1]) / 1024


def instantiate_free_loop(fmu, cycles=20):
    """Resident memory after each instantiate/initialize/step/free cycle over the fidelities."""
    rss = []
    for k in range(cycles):
        inst = Instance(fmu, f"loop{k}")
        assert inst.init(maxh=0.06, fidelity=("full", "reduced", "rigid")[k % 3]) == 0
        assert inst.step(0.01, Mz=0.1) == 0
        inst.free()
        rss.append(_rss_mb())
    return {"rss": rss}
