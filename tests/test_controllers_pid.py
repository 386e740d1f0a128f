"""PID: python-control design, c2d discretization executed step by step, saturation/anti-windup."""
import math

import control
import numpy as np
import pytest

from controllers.design.pid import (PID, PIDGains, bandwidth_from_torque_budget, linearized_pendulum,
                             place_pid)
from fmu_pendulum.rigid import RigidProperties

# mass properties of the default mesh (maxh = 0.03); any plausible values serve these tests
PROPS = RigidProperties(mass=1.0842961, inertia=0.0442268, l_com=0.1816509, g=9.81)
GAINS = PIDGains(kp=5.7, ki=14.1, kd=0.78, tf=0.0103)


def run_executor(ctrl, e):
    return np.array([ctrl.update(float(ek), 0.0) for ek in e])  # θ_ref = e, θ = 0


def test_state_space_realization_is_the_transfer_function():
    ss_tf = control.ss2tf(GAINS.state_space())
    w = np.logspace(-2, 4, 25)
    # measured 3.7e-12 relative; bound 3x (was 1e-10)
    np.testing.assert_allclose(ss_tf(1j * w), GAINS.transfer_function()(1j * w), rtol=1.1e-11)


@pytest.mark.parametrize("method", ["zoh", "tustin"])
def test_executor_matches_forced_response_of_c2d_system(method):
    dt = 0.01
    ctrl = PID(GAINS, dt, method=method)
    e = np.random.default_rng(1).normal(size=300)
    t = np.arange(len(e)) * dt
    ref = control.forced_response(control.c2d(GAINS.state_space(), dt, method=method), t, e)
    # measured: the same bits (outputs up to 363); bound 1e-12 absolute (was also rtol 1e-12)
    np.testing.assert_allclose(run_executor(ctrl, e), ref.outputs, rtol=0, atol=1e-12)


def test_zoh_step_equals_continuous_step_response_at_samples():
    # ZOH discretization is exact for a held (step) input: the discrete PID's step response equals
    # python-control's step response of the continuous C(s) at the sample times
    dt = 0.005
    t = np.arange(200) * dt
    cont = control.step_response(GAINS.transfer_function(), t)
    ctrl = PID(GAINS, dt)
    # measured 5.7e-14 absolute (outputs up to 81); bound 2e-13 (was rtol and atol 1e-9)
    np.testing.assert_allclose(run_executor(ctrl, np.ones_like(t)), cont.outputs, rtol=0,
                               atol=2e-13)


def test_pole_placement_puts_closed_loop_poles_where_asked():
    for theta_ref in (math.pi / 2, 1.0, 0.0):
        wc = 6.0
        g = place_pid(PROPS, theta_ref, wc, n_filter=10)
        loop = control.feedback(g.transfer_function() * linearized_pendulum(PROPS, theta_ref))
        poles = np.sort_complex(loop.poles())
        np.testing.assert_allclose(poles, np.sort_complex([-10 * wc, -wc, -wc, -wc]),
                                   rtol=3e-5)  # triple root: numerically resolved to ~eps^(1/3)
        # (measured 9.1e-6 relative; bound 3x, was 2e-4)
        assert g.kp > 0 and g.ki > 0 and g.kd > 0 and g.tf > 0


def test_torque_budget_rule():
    hold = PROPS.mass * PROPS.g * PROPS.l_com
    wc = bandwidth_from_torque_budget(PROPS, 0.0, math.pi / 2, 3 * hold)
    assert wc ** 2 * (math.pi / 2) * PROPS.inertia == pytest.approx(2 * hold)
    with pytest.raises(ValueError, match="cannot hold"):
        bandwidth_from_torque_budget(PROPS, 0.0, math.pi / 2, 0.9 * hold)


def test_saturation_and_back_calculation_bound_the_integral():
    dt, u_max, e = 0.01, 2.0, 1.0
    ctrl = PID(GAINS, dt, u_max=u_max)
    u = run_executor(ctrl, np.full(2000, e))
    assert np.all(np.abs(u) <= u_max)
    # steady state of x_i += dt·e + L (u − v): the unsaturated output settles at
    # v = u_max + Tt·Ki·e instead of growing without bound
    # measured 6.7e-16 relative (bound 2e-15, was 1e-9)
    assert ctrl.output(e) == pytest.approx(u_max + ctrl.tracking_time * GAINS.ki * e, rel=2e-15)
    # without anti-windup (tracking time → ∞) the integral winds up linearly
    wound = PID(GAINS, dt, u_max=u_max, tracking_time=1e12)
    run_executor(wound, np.full(2000, e))
    # measured 1.0e-11 relative (bound 3e-11, was 1e-6); the anti-windup integral ends at
    # −1.4e-3 of the wound one (bound |…| < 3e-3, was x < 0.1 of it)
    assert wound.x[0] == pytest.approx(2000 * dt * e, rel=3e-11)
    assert abs(ctrl.x[0]) < 3e-3 * wound.x[0]


def test_anti_windup_recovers_faster_after_the_error_reverses():
    dt, u_max = 0.01, 2.0
    e = np.r_[np.full(300, 1.0), np.full(300, -0.2)]
    held = {}
    for name, tt in (("aw", None), ("none", 1e12)):
        u = run_executor(PID(GAINS, dt, u_max=u_max, tracking_time=tt), e)
        held[name] = int(np.sum(u[300:] >= u_max))  # samples still stuck at the upper limit
    # wound up, the 3 s of integral (Ki·3 ≈ 42 N m) need longer than the remaining 3 s to unwind at
    # e = −0.2 (only the derivative kick of the reversal frees one sample); with back-calculation
    # only the tracking excess Tt·Ki·e ≈ 3 N m is left to unwind
    assert held["none"] == 300 - 1
    assert held["aw"] < 0.16 * held["none"]  # measured 31 of 299 samples (was 0.2)


def test_bad_arguments():
    with pytest.raises(ValueError):
        PID(GAINS, 0.0)
    with pytest.raises(ValueError):
        PID(GAINS, 0.01, u_max=-1.0)
    with pytest.raises(ValueError):
        PID(GAINS, 0.01, method="euler")
