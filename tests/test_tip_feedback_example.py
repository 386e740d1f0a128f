"""The archived tip-feedback design (examples/tip_feedback.py) against closed forms and an
independent computation, on its own one-mode model; and its command line."""
import importlib.util
import math
import os
import subprocess
import sys
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.linalg

from controllers.design.defaults import make_controller
from controllers.design.lqr import LQR
from controllers.design.margins import margins
from fmu_pendulum.rigid import RigidProperties

REPO = Path(__file__).resolve().parent.parent
EXAMPLE = REPO / "examples" / "tip_feedback.py"
_spec = importlib.util.spec_from_file_location("tip_feedback", EXAMPLE)
tf = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(tf)
DESIGNS = {**tf.DESIGNS, "tipfb": tf.TIP_FEEDBACK}

# the soft scene's body as the FMU reports it at maxh 0.06 (gravity off)
PROPS = RigidProperties(1.084298, 0.04422694, 0.1816510, 0.0)
F1, KAPPA, REF, H, UMAX = 20.684, -1.1316e-4, 0.2, 0.0025, 1.0
BIAS = 1e-4  # [m]


@pytest.fixture(scope="module")
def flex():
    return tf.TipFeedbackLQR(PROPS, F1, KAPPA, REF, H, UMAX, settle_time=0.5)


def test_model_has_the_mode_and_the_tip_compliance():
    sys = tf.rigid_mode_model(PROPS, F1, KAPPA, REF)
    w1 = 2 * math.pi * F1
    poles = np.sort(np.abs(np.linalg.eigvals(sys.A)))
    assert poles[:2] == pytest.approx([0.0, 0.0], abs=1e-12)  # the rigid double integrator
    assert poles[2:] == pytest.approx([w1, w1], rel=1e-12)
    # quasi-static tip deflection per torque: δ/Mz at s = 0 of the mode alone is κ
    mode = control.ss(sys.A[2:, 2:], sys.B[2:], [[1.0, 0.0]], 0.0)
    assert control.dcgain(mode) == pytest.approx(KAPPA, rel=1e-12)


def test_gains_are_dlqr_of_the_zoh_model(flex):
    # independent: ZOH by the matrix exponential of [[A, B], [0, 0]] and the Riccati solution
    # of scipy, against python-control's c2d + dlqr inside tf.TipFeedbackLQR
    sys = tf.rigid_mode_model(PROPS, F1, KAPPA, REF)
    n = 4
    blk = np.zeros((n + 1, n + 1))
    blk[:n, :n], blk[:n, n:] = sys.A, sys.B
    e = scipy.linalg.expm(blk * H)
    a = np.zeros((5, 5))
    a[:4, :4], a[4, 0], a[4, 4] = e[:n, :n], H, 1.0
    b = np.zeros((5, 1))
    b[:4] = e[:n, n:]
    np.testing.assert_allclose(flex.A, a, rtol=1e-10, atol=1e-14)
    p = scipy.linalg.solve_discrete_are(a, b, flex.Q, flex.R)
    k = np.linalg.solve(flex.R + b.T @ p @ b, b.T @ p @ a)[0]
    np.testing.assert_allclose(flex.K, k, rtol=1e-6)
    assert np.all(np.abs(flex.closed_loop_poles) < 1)
    assert np.all(np.abs(flex.estimator_poles) < 1)


def test_mode_is_damped_and_rigid_poles_match_the_rigid_lqr(flex):
    rigid = LQR(PROPS, REF, H, UMAX, settle_time=0.5)
    s = np.log(flex.closed_loop_poles) / H
    zeta = -s.real / np.abs(s)
    mode = np.abs(np.abs(s) - 2 * math.pi * F1) < 0.1 * 2 * math.pi * F1
    # the mode gets damping (the FEM body has none); the rigid motion keeps its speed: the
    # slowest poles within 5 % of the rigid LQR's (17.2 rad/s measured, 16.8 here)
    assert mode.sum() == 2 and zeta[mode].min() > 0.05
    slow = np.sort(np.abs(s))[:2]
    s_r = np.sort(np.abs(np.log(rigid.closed_loop_poles) / H))[:2]
    np.testing.assert_allclose(slow, s_r, rtol=0.05)


def test_loop_closes_to_the_separation_principle_poles(flex):
    for ctrl, expected in ((flex, np.concatenate([flex.closed_loop_poles,
                                                  flex.estimator_poles])),
                           (LQR(PROPS, REF, H, UMAX, settle_time=0.5), None)):
        loop = ctrl.loop_at_input()
        cl = np.linalg.eigvals(loop.A - loop.B @ loop.C)
        expected = ctrl.closed_loop_poles if expected is None else expected
        np.testing.assert_allclose(np.sort_complex(cl), np.sort_complex(expected), atol=1e-9)
        m = margins(ctrl)
        assert m["phase_margin_deg"] > 30  # measured 66.6 (flex), 66.9 (rigid LQR)


def simulate_one_mode(ctrl, n=1200):
    """The design model itself (c2d rigid + one mode) in closed loop with saturation."""
    sysd = control.c2d(tf.rigid_mode_model(PROPS, F1, KAPPA, REF), H)
    a, b = np.asarray(sysd.A), np.asarray(sysd.B)[:, 0]
    x, tips, errs = np.zeros(4), [], []
    for _ in range(n):
        kw = {"tip_deflection": x[2] + BIAS} if isinstance(ctrl, tf.TipFeedbackLQR) else {}
        x_abs = x[0]  # θ from 0: the model's δθ is θ itself (θ0 = 0)
        u = ctrl.update(REF, x_abs, x[1], **kw)
        assert abs(u) <= UMAX
        tips.append(x[2])
        errs.append(x_abs - REF)
        x = a @ x + b * u
    return np.array(tips), np.array(errs)


def test_flex_design_removes_the_residual_on_its_model(flex):
    # a constant offset of the measured δ (BIAS, the size of the deflections) is the estimator's
    # bias state and must leave no vibration and no steady-state error
    flex.reset()
    tips, errs = simulate_one_mode(flex)
    rigid_tips, rigid_errs = simulate_one_mode(LQR(PROPS, REF, H, UMAX, settle_time=0.5))
    last = slice(-400, None)  # the last second
    res = np.ptp(tips[last])
    res_rigid = np.ptp(rigid_tips[last])
    print(f"residual ptp: flex {res:.2e}, rigid {res_rigid:.2e} m")
    # measured: rigid 1.25e-4 m (undamped, rings for ever), flex < 1e-12 m
    assert res_rigid > 5e-5 and res < 1e-3 * res_rigid
    assert abs(errs[-1]) < 1e-9 and abs(rigid_errs[-1]) < 1e-9


def test_tipfb_without_a_mode_falls_back_to_the_rigid_lqr():
    ctrl, info = make_controller("tipfb", PROPS, 0.0, REF, H, UMAX, 0.5, modal=(math.inf, 0.0),
                                 designs=DESIGNS)
    assert type(ctrl) is LQR and info["no_mode"] == 1.0
    with pytest.raises(ValueError, match="no elastic mode"):
        tf.TipFeedbackLQR(PROPS, math.inf, 0.0, REF, H, UMAX)


def test_help_offers_tipfb():
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.run([sys.executable, str(EXAMPLE), "--help"],
                          env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "tipfb" in proc.stdout and "shaped" in proc.stdout
