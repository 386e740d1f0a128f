"""Bad input loses nothing: non-OK status (never Fatal), a logged reason, the state unchanged.

Status codes: 0 OK, 2 Discard, 3 Error, 4 Fatal. Messages are read as a C host prints them
(through fmpy's printf logger proxy), which is why '%' must arrive escaped.
"""
import math

import pytest

from fmu_helpers import FIDELITIES


@pytest.mark.fmu_check("fmu_errors.bad_steps")
@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_bad_steps_are_discarded_logged_and_lose_nothing(fmu_check, fidelity):
    res = fmu_check
    for name, (status, msgs, state) in res["cases"].items():
        assert status == 2, name  # fmi2Discard
        assert len(msgs) == 1 and msgs[0].startswith("doStep refused"), (name, msgs)
        assert "state unchanged" in msgs[0]
        assert state == res["before"], name  # bit for bit, lazy outputs included
    assert "Mz must be finite, got nan" in res["cases"]["Mz nan"][1][0]
    assert "step size must be finite and > 0, got 0.0" in res["cases"]["h zero"][1][0]
    assert "communication point 0.025 does not match the FMU time 0.02" in \
        res["cases"]["t ahead"][1][0]
    assert res["continued"] is True


# the shared step rule (stepping.internal_steps): 1e7 N m over 0.01 s would need 1e5 internal
# steps (more than MAX_INTERNAL_STEPS), refused before any model work, for every fidelity
REFUSED = (1e7, 0.01)


@pytest.mark.fmu_check("fmu_errors.step_failure", Mz=REFUSED[0], h=REFUSED[1])
@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_a_step_beyond_the_internal_step_limit_is_refused_and_loses_nothing(fmu_check, fidelity):
    res = fmu_check
    assert res["status"] == 2
    assert len(res["msgs"]) == 1 and res["msgs"][0].startswith("doStep discarded")
    assert "(step refused: the step would need 1.13e+05 internal steps" in res["msgs"][0]
    assert res["same"] is True and res["continued"] is True


# steps a model tries and cannot take: (parameters, torque [N m], step [s], the failure's kind
# in the log). The soft body (E = 1e7 Pa, gravity off) under 100 N m for 0.05 s (29 internal
# steps by the rotation rule): the full model's Newton diverges at the first stage of the first
# internal step and again at each of its 6 halvings (measured 7 x 22-24 iterations, 302
# line-search cuts; 2.6-4.2 s for the doStep on this loaded 2-core machine, printed). Fidelity
# auto runs that body on the full model from its first step (beyond the reduced model's range),
# so its step fails the same way. The reduced model: 1e4 N m spins it past its validity (spin
# rate > 0.2 Ω₁) within the step.
SOFT = dict(E=1e7, gravity=False)
STEP_FAILURES = {"full": (SOFT, 100.0, 0.05, "Newton failure: Newton diverges"),
                 "auto": (SOFT, 100.0, 0.05, "Newton failure: Newton diverges"),
                 "reduced": ({}, 1e4, 0.01, "reduced-model step failure")}


@pytest.mark.fmu_check("fmu_errors.step_failure", params=lambda f: STEP_FAILURES[f][0],
                       Mz=lambda f: STEP_FAILURES[f][1], h=lambda f: STEP_FAILURES[f][2])
@pytest.mark.parametrize("fidelity", sorted(STEP_FAILURES))
def test_step_failure_is_discarded_with_the_state_restored(fmu_check, fidelity):
    """The model really tries the step and fails: Discard with the reason logged, every output
    and the serialized state as before, and the run goes on (smaller steps) bit for bit as if
    the step had not been tried."""
    kind = STEP_FAILURES[fidelity][3]
    res = fmu_check
    print(f"{fidelity}: the failing doStep took {res['seconds']:.2f} s")
    assert res["status"] == 2
    assert len(res["msgs"]) == 1 and f"({kind}" in res["msgs"][0], res["msgs"]
    assert res["msgs"][0].startswith("doStep discarded")
    assert "state restored to the start of the step" in res["msgs"][0]
    assert res["same"] is True and res["continued"] is True
    assert res["active"] == {"full": 2, "auto": 2, "reduced": 1}[fidelity]


BAD_PARAMETERS = [
    (dict(maxh=0.0), "maxh must be > 0"),
    (dict(maxh=-0.01), "maxh must be > 0"),
    (dict(order=0), "order must be an integer >= 1"),
    (dict(dt_max=0.0), "dt_max must be finite and > 0"),
    (dict(dt_max=-1.0), "dt_max must be finite and > 0"),
    (dict(nu=0.5), "nu must lie in (-1, 0.5)"),
    (dict(nu=-1.0), "nu must lie in (-1, 0.5)"),
    (dict(E=-2e11), "E must be > 0"),
    (dict(rho=math.nan), "rho must be a finite number"),
    (dict(r_hole=0.07), "r_hole < r_head"),
    (dict(theta0=math.inf), "theta0 must be finite"),
    (dict(scheme="rk4"), "scheme must be one of ['auto', 'em2', 'suzuki4', 'yoshida4'], got 'rk4'"),
    (dict(fidelity="bogus"), "fidelity must be one of"),
    (dict(fidelity="reduced", nu=0.5), "nu must lie in (-1, 0.5)"),
    (dict(fidelity="reduced", maxh=-0.01), "maxh must be > 0"),
    (dict(fidelity="rigid", r_hole=0.07), "r_hole < r_head"),
]


@pytest.mark.fmu_check("fmu_errors.invalid_parameters", cases=BAD_PARAMETERS)
def test_invalid_parameters_fail_initialization_with_a_clear_message(fmu_check):
    res = fmu_check
    for (params, expected), (exit_st, init_log, step_st, step_log, theta) in zip(
            BAD_PARAMETERS, res["out"]):
        # pythonfmu 0.7.0 ignores exit_initialization_mode's return value and turns any
        # exception into fmi2Fatal, so the failure is reported as an Error-status log message
        # and every later doStep is refused (non-OK) instead
        assert exit_st in (0, 3), params
        assert len(init_log) == 1 and init_log[0][0] == 3, (params, init_log)
        assert init_log[0][1].startswith("initialization failed, invalid parameters:"), params
        assert expected in init_log[0][1], (params, init_log)
        assert "Traceback" not in init_log[0][1]
        assert step_st in (2, 3), params
        assert "not initialized" in step_log[0][1] and expected in step_log[0][1]


@pytest.mark.fmu_check("fmu_errors.percent_in_message")
def test_percent_in_a_message_reaches_a_c_host_unmangled(fmu_check):
    res = fmu_check
    assert "got '50%d%s%n'" in res["log"][0][1]


@pytest.mark.fmu_check("fmu_errors.fixed_after_initialization")
def test_parameters_are_fixed_after_initialization(fmu_check):
    res = fmu_check
    assert res["values"] == [0.06, "full"]
    assert [s for s, _ in res["log"]] == [3, 3]
    assert "parameter maxh is fixed after initialization" in res["log"][0][1]
    assert res["step"] == 0
