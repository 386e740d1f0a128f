"""Variable communication steps: any H is split into ⌈H/dt_max⌉ equal internal steps.

Measured at maxh=0.06, gravity, Mz = 0.2 N m, θ(0.1 s) against dt_max = 0.0025 (yoshida4):
error 3.8e-4 rad at one internal step of 0.1, 3.0e-5 at 0.05, 2.0e-6 at 0.025, 5.6e-8 at 0.01,
i.e. 4th order (ratios 12.5, 15). The tolerances below are derived from that convergence in
the test itself rather than fixed numbers.
"""
from fmu_helpers import run_fmu


def _theta(steps, dt_max, **params):
    return f"""
f = Instance(FMU); assert f.init(maxh=0.06, dt_max={dt_max!r}) == 0
for h in {steps!r}:
    assert f.step(h, Mz=0.2) == 0, f.log
out.append(f.get("theta")); f.free()
"""


def test_one_step_equals_ten_when_dt_max_splits_them_alike():
    """dt_max = 0.01 (default): one doStep of 0.1 runs the same ten internal steps as ten
    doSteps of 0.01, so the two agree to round-off."""
    res = run_fmu("out = []\n" + _theta([0.1], 0.01) + _theta([0.01] * 10, 0.01)
                  + "result['th'] = out")
    a, b = res["th"]
    assert abs(a - b) <= 1e-12


def test_one_step_agrees_with_ten_within_the_integrator_error():
    """dt_max = 0.1: one doStep of 0.1 is one internal step, ten doSteps of 0.01 are ten; they
    must differ by the time error of the 0.1 step, estimated by Richardson extrapolation from
    the 0.1/0.05 pair at 4th order: err(0.1) ≈ 16/15 |θ(0.1) − θ(0.05)|."""
    res = run_fmu("out = []\n" + _theta([0.1], 0.1) + _theta([0.05] * 2, 0.1)
                  + _theta([0.01] * 10, 0.1) + "result['th'] = out")
    one, two, ten = res["th"]
    err_est = 16 / 15 * abs(one - two)
    assert err_est > 0
    assert abs(one - ten) <= 1.5 * err_est
    assert abs(one - ten) >= 0.5 * err_est  # the difference is the integrator error itself


def test_irregular_steps_stay_within_the_uniform_error():
    """Steps of irregular size (all split to internal steps ≤ dt_max = 0.01) land on the same
    time; their error against a fine run is bounded by the uniform dt = 0.01 error, since the
    4th-order local errors scale with the step size."""
    irregular = [0.013, 0.021, 0.004, 0.037, 0.025]  # sums to 0.1
    res = run_fmu("out = []\n" + _theta(irregular, 0.01) + _theta([0.01] * 10, 0.01)
                  + _theta([0.01] * 10, 0.0025) + "result['th'] = out")
    irr, uni, ref = res["th"]
    assert abs(irr - ref) <= 1.5 * abs(uni - ref) + 1e-12
