"""Driver of tests/test_fmu_libcosim.py: OSP libcosim (libcosimpy) and fmpy on the same FMU."""
from fmu_instance import Instance


def cosim_vs_fmpy(fmu):
    """15 steps of 10 ms from θ0 = 0.3, Mz 0.2 then −0.1 from step 8, in libcosim and in fmpy."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(10_000_000)  # 10 ms in ns
    slave = CosimLocalSlave(fmu_path=fmu, instance_name="pendulum")
    idx = ex.add_local_slave(slave)
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    man = CosimManipulator.create_override()
    ex.add_manipulator(man)
    assert ex.real_initial_value(idx, vr["maxh"], 0.06)
    assert ex.real_initial_value(idx, vr["theta0"], 0.3)
    assert ex.real_initial_value(idx, vr["Mz"], 0.2)
    cosim = []
    for k in range(15):
        if k == 8:  # change the input mid-run through the override manipulator
            assert man.slave_real_values(idx, [vr["Mz"]], [-0.1])
        assert ex.step()
        cosim.append(obs.last_real_values(idx, [vr["theta"], vr["omega"]]))
    result = {"cosim": cosim, "time": ex.status().current_time}

    f = Instance(fmu)
    assert f.init(maxh=0.06, theta0=0.3) == 0
    result["fmpy"] = [f.run(0.2 if k < 8 else -0.1, 0.01, 1)[0] for k in range(15)]
    f.free()
    return result
