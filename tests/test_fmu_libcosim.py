"""A second, independent importer: OSP libcosim (libcosimpy) runs the same FMU.

libcosim counts time in integer nanoseconds and derives each step size from differences of
those, so its step sizes can differ from fmpy's 0.01 in the last bit; θ must agree to 1e-12.
"""
import pytest

from fmu_helpers import run_fmu

pytest.importorskip("libcosimpy")


def test_libcosim_runs_the_fmu_with_the_same_theta_as_fmpy():
    res = run_fmu("""
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimManipulator import CosimManipulator
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave

        log_output_level(CosimLogLevel.ERROR)
        ex = CosimExecution.from_step_size(10_000_000)  # 10 ms in ns
        slave = CosimLocalSlave(fmu_path=FMU, instance_name="pendulum")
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
        result["cosim"] = cosim
        result["time"] = ex.status().current_time

        f = Instance(FMU); assert f.init(maxh=0.06, theta0=0.3) == 0
        result["fmpy"] = [f.run(0.2 if k < 8 else -0.1, 0.01, 1)[0] for k in range(15)]
        f.free()
    """)
    assert res["time"] == 150_000_000
    for (th_c, om_c), (th_f, om_f) in zip(res["cosim"], res["fmpy"]):
        assert abs(th_c - th_f) <= 1e-12
        assert abs(om_c - om_f) <= 1e-10
    assert res["cosim"][0][0] != res["cosim"][-1][0]
