"""Variable communication steps: any H is split into ⌈H/dt_max⌉ equal internal steps.

Measured at maxh=0.06, gravity, Mz = 0.2 N m, θ(0.1 s) against dt_max = 0.0025 (yoshida4):
error 3.8e-4 rad at one internal step of 0.1, 3.0e-5 at 0.05, 2.0e-6 at 0.025, 5.6e-8 at 0.01,
i.e. 4th order (ratios 12.5, 15). The tolerances below are derived from that convergence in
the test itself rather than fixed numbers. The Richardson bound assumes one clean 4th-order
error term, which holds for the full model's composition; the reduced model (Strang splitting
around a sub-stepped Yoshida rigid flow, θ error ≤ 3e-7 rad up to 0.1 s steps, docs/guide/fidelities.md)
and the rigid ODE (adaptive DOP853) have no such single-order error, so for them only the
splitting checks (same internal steps, irregular steps) run. Fidelity auto runs the reduced
model on this scene (the steel body at 0.2 N m is well inside its range; fidelity_active
checked), so the reduced model's bounds apply to it.
"""
import pytest

from fmu_helpers import FIDELITIES

# the model each fidelity runs here; fidelity_active codes 0 rigid, 1 reduced, 2 full
MODEL = {"full": "full", "reduced": "reduced", "rigid": "rigid", "auto": "reduced"}
CODE = {"rigid": 0, "reduced": 1, "full": 2}


def _run(steps, dt_max, **extra):
    """One run of drivers/fmu_variable_step.final_thetas: doSteps of `steps` at Mz = 0.2."""
    return {"steps": steps, "dt_max": dt_max, **extra}


# theta_tol loose enough that the error control keeps one internal step of 0.1 s (its error,
# 3.8e-4 rad, is what the test measures; at 1e-4 the step would be refined)
LOOSE = 1.0


@pytest.mark.fmu_check("fmu_variable_step.final_thetas",
                       runs=[_run([0.1], 0.01), _run([0.01] * 10, 0.01)])
@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_one_step_equals_ten_when_dt_max_splits_them_alike(fmu_check, fidelity):
    """dt_max = 0.01 (default): one doStep of 0.1 runs the same ten internal steps as ten
    doSteps of 0.01, so the two agree to round-off. Measured: bit-identical for every
    fidelity; bound 1e-15 rad (~1000 ulp of θ ≈ 4.5e-3; was 1e-12)."""
    res = fmu_check
    a, b = res["th"]
    assert res["active"] == [CODE[MODEL[fidelity]]] * 2
    print(f"{fidelity}: |one − ten| {abs(a - b):.3e}")
    assert abs(a - b) <= 1e-15


@pytest.mark.fmu_check("fmu_variable_step.final_thetas", group="full",
                       runs=[_run([0.1], 0.1, theta_tol=LOOSE), _run([0.05] * 2, 0.1, theta_tol=LOOSE),
                             _run([0.01] * 10, 0.1, theta_tol=LOOSE)])
def test_one_step_agrees_with_ten_within_the_integrator_error(fmu_check):
    """dt_max = 0.1: one doStep of 0.1 is one internal step, ten doSteps of 0.01 are ten; they
    must differ by the time error of the 0.1 step, estimated by Richardson extrapolation from
    the 0.1/0.05 pair at 4th order: err(0.1) ≈ 16/15 |θ(0.1) − θ(0.05)|. Measured ratio
    |one − ten| / err_est = 0.998; bounds 0.95 … 1.05 (were 0.5 … 1.5)."""
    res = fmu_check
    one, two, ten = res["th"]
    err_est = 16 / 15 * abs(one - two)
    print(f"|one − ten| / err_est = {abs(one - ten) / err_est:.4f}")
    assert err_est > 0
    assert abs(one - ten) <= 1.05 * err_est
    assert abs(one - ten) >= 0.95 * err_est  # the difference is the integrator error itself


IRREGULAR = [0.013, 0.021, 0.004, 0.037, 0.025]  # sums to 0.1


def _fine(fidelity):
    return 0.0005 if MODEL[fidelity] == "reduced" else 0.0025


@pytest.mark.fmu_check("fmu_variable_step.final_thetas", runs=lambda f: [
    _run(IRREGULAR, 0.01), _run([0.01] * 10, 0.01), _run([0.01] * 10, _fine(f))])
@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_irregular_steps_stay_within_the_uniform_error(fmu_check, fidelity):
    """Steps of irregular size (all split to internal steps ≤ dt_max = 0.01) land on the same
    time; their error against a fine run is bounded by the uniform dt = 0.01 error, since the
    local errors scale with the step size. Measured |irr − ref| against |uni − ref|: full 1.9e-8
    against 5.6e-8 (ratio 0.34; bound 0.5x the uniform error, was 1.5x + 1e-12); rigid 6.9e-18
    against 1.0e-17, both round-off of DOP853 (bound 3e-17, 3x, was 1.5x uniform + 1e-12)."""
    res = fmu_check
    irr, uni, ref = res["th"]
    assert res["active"] == [CODE[MODEL[fidelity]]] * 3
    print(f"{fidelity}: |irr − ref| {abs(irr - ref):.3e}, |uni − ref| {abs(uni - ref):.3e}")
    if MODEL[fidelity] == "reduced":
        # the reduced model's error is not monotonic in the step (Strang splitting against the
        # ~1 kHz modes; measured uniform 0.01/0.008/0.0065/0.005: 2.0e-10, 2.4e-10, 1.4e-9,
        # 5.8e-11 rad) and changing the step size costs more (measured 8.6e-9 here): bounded
        # by 2.3x the measured 8.6e-9 (deterministic; was 5e-8, 3x its documented θ error at
        # 10 ms steps, 1.6e-8 rad, docs/guide/fidelities.md)
        assert abs(irr - ref) <= 2e-8
    elif MODEL[fidelity] == "rigid":
        assert abs(irr - ref) <= 3e-17
    else:
        assert abs(irr - ref) <= 0.5 * abs(uni - ref)
