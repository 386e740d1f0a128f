"""LQR: c2d model, dlqr gain, and the closed loop on the rigid plant with model mismatch."""
import math

import control
import numpy as np
import pytest

from controllers.design.discrete import discretize_with_integral, linearized_model
from controllers.design.lqr import LQR
from controllers.cosim.master import run_closed_loop
from controllers.experiment.metrics import step_metrics
from controllers.cosim.plants import RigidPlant
from fmu_pendulum.rigid import RigidProperties

PROPS = RigidProperties(mass=1.0842961, inertia=0.0442268, l_com=0.1816509, g=9.81)
U_MAX = 3 * PROPS.mass * PROPS.g * PROPS.l_com
REF = math.pi / 2


def test_augmented_model_is_c2d_plus_summed_error():
    dt = 0.01
    a, b = discretize_with_integral(linearized_model(PROPS, 1.0), dt)
    d = control.c2d(linearized_model(PROPS, 1.0), dt)
    np.testing.assert_array_equal(a[:2, :2], d.A)
    np.testing.assert_array_equal(b[:2, 0], np.asarray(d.B)[:, 0])
    np.testing.assert_array_equal(a[2], [dt, 0.0, 1.0])


def test_gain_is_dlqr_and_stabilizes():
    ctrl = LQR(PROPS, REF, 0.01, U_MAX)
    K, _, _ = control.dlqr(ctrl.A, ctrl.B, ctrl.Q, ctrl.R)
    np.testing.assert_allclose(ctrl.K, np.asarray(K)[0], rtol=1e-12)
    assert np.all(np.abs(np.linalg.eigvals(ctrl.A - ctrl.B @ ctrl.K[None, :])) < 1.0)
    # measured: m g ℓ sin(π/2) to the last bit (was pytest.approx's default rel 1e-6)
    assert ctrl.feed_forward(REF) == pytest.approx(PROPS.mass * PROPS.g * PROPS.l_com, rel=1e-15)


@pytest.mark.parametrize("scale", [1.0, 1.1, 0.9])
def test_reaches_and_holds_setpoint_with_model_mismatch(scale):
    # the controller believes m and ℓ 10 % off; the integral must remove the residual
    wrong = RigidProperties(PROPS.mass * scale, PROPS.inertia / scale, PROPS.l_com * scale,
                            PROPS.g)
    ctrl = LQR(wrong, REF, 0.01, U_MAX)
    res = run_closed_loop(RigidPlant(PROPS), ctrl, REF, 4.0, 0.01)
    d = res.data
    m = step_metrics(d["time"], d["theta"], d["Mz"], REF)
    assert res.completed
    assert m["steady_state_error"] <= 1e-3
    # measured 1.1e-5, 4.0e-5, 4.3e-5 rad at scale 1.0, 1.1, 0.9 (deterministic): 2x
    assert m["steady_state_error"] <= {1.0: 2.2e-5, 1.1: 8e-5, 0.9: 8.6e-5}[scale]
    assert m["peak_torque"] <= U_MAX


def test_integral_is_what_removes_the_mismatch_error():
    wrong = RigidProperties(PROPS.mass * 1.1, PROPS.inertia, PROPS.l_com, PROPS.g)
    ctrl = LQR(wrong, REF, 0.01, U_MAX)
    ctrl.band = 0.0  # integral never activates
    d = run_closed_loop(RigidPlant(PROPS), ctrl, REF, 4.0, 0.01).data
    # feed-forward 10 % too large, proportional feedback only: offset ΔM/K_θ
    offset = (ctrl.feed_forward(REF) - PROPS.gravity_moment(REF)) / ctrl.K[0]
    # measured 9.3e-4 relative to the predicted offset 1.36e-2 rad: bound 2e-3 (was 5 %)
    assert abs(d["theta"][-1] - REF) == pytest.approx(offset, rel=2e-3)
    assert offset > 1e-3


def test_bad_arguments():
    with pytest.raises(ValueError):
        LQR(PROPS, REF, -0.01)
    with pytest.raises(ValueError, match="cannot hold"):
        LQR(PROPS, REF, 0.01, u_max=0.5 * PROPS.mass * PROPS.g * PROPS.l_com)
