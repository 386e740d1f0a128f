"""theta_tol through the FMU (`fmu_pendulum.accuracy`): it follows fmi2SetupExperiment's
tolerance (fmpy's relative_tolerance) as theta_tol = tolerance x 1 rad, an explicitly set
theta_tol parameter wins, the error_estimate output reports the model's estimate, and a 1e-6
request on the steel body is either met or refused with the reason."""
import math

from fmu_helpers import run_driver


def test_theta_tol_follows_the_tolerance_and_the_parameter_wins(fmu_path):
    res = run_driver(fmu_path, "fmu_accuracy.tolerance")
    for case in res.values():
        assert case["init"] == 0 and case["errors"] == [], case
    assert res["undefined"]["theta_tol_used"] == 1e-4
    assert res["from tolerance"]["theta_tol_used"] == 1e-6
    assert res["explicit wins"]["theta_tol_used"] == 3e-5
    for case in res.values():
        assert 0.0 < case["error_estimate"] <= case["theta_tol_used"], case


def test_a_1e_6_request_on_steel_is_met_or_refused_with_the_reason(fmu_path):
    res = run_driver(fmu_path, "fmu_accuracy.steel_at", relative_tolerance=1e-6, timeout=600)
    print(res)
    if math.isclose(res["t_end"], 0.5):
        assert res["theta_tol_used"] == 1e-6 and res["estimate"] <= 1e-6
    else:
        assert any("theta_tol" in m for m in res["log"]), res
