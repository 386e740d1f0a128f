"""Structural damping through the FMU: the damping_ratio parameter, the calculated factor
damping_beta = ζ₁ / (π f1), the lazy output energy_dissipated, and a refused ratio."""
import math

from fmu_helpers import run_driver


def test_damping_through_fmpy(fmu_path):
    res = run_driver(fmu_path, "fmu_damping.damped_and_undamped")
    damped, undamped = res["damped"], res["undamped"]
    assert damped["errors"] == [] and undamped["errors"] == []
    assert math.isclose(damped["beta"], 0.1 / (math.pi * damped["f1"]), rel_tol=1e-12)
    assert undamped["beta"] == 0.0
    assert undamped["end"][1] == 0.0 and undamped["after_kick"][1] == 0.0
    # the free vibration after the kick is damped: dissipated energy grows while the energy
    # (kinetic + strain; no gravity, no torque) falls by the same amount
    e_kick, d_kick = damped["after_kick"]
    e_end, d_end = damped["end"]
    assert d_end > d_kick > 0.0
    assert math.isclose(e_kick - e_end, d_end - d_kick, rel_tol=1e-4)
    assert math.isclose(undamped["end"][0], undamped["after_kick"][0], rel_tol=1e-6)
    for bad in ("bad 1.5", "bad -0.1"):
        assert any("damping_ratio must lie in [0, 1]" in m for m in res[bad]["log"]), res[bad]
        assert res[bad]["step"] != 0
