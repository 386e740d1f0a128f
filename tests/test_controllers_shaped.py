"""The shaped LQR (controllers/design/shaped.py) against closed forms and an independent
computation, the tip metrics, the table, the master's extra outputs, and the scene configuration
of the experiment's CLI."""
import math

import control
import numpy as np
import pytest
import scipy.linalg

from controllers.design.defaults import make_controller
from controllers.design.discrete import linearized_model
from controllers.design.lqr import LQR
from controllers.design.margins import margins
from controllers.design.shaped import ShapedLQR, moving_average_taps, shaped_model, shaper_response
from controllers.experiment.cli import build_parser, config_from_args
from controllers.experiment.flexible import tip_metrics
from controllers.experiment.metrics import format_table
from fmu_pendulum.rigid import RigidProperties

# the soft scene's body as the FMU reports it at maxh 0.06 (gravity off)
PROPS = RigidProperties(1.084298, 0.04422694, 0.1816510, 0.0)
F1, KAPPA, REF, H, UMAX = 20.684, -1.1316e-4, 0.2, 0.0025, 1.0


def one_mode_model():
    """The rigid model about REF plus the first mode δ'' + Ω₁² δ = Ω₁² κ Mz (the soft body's),
    continuous, state (δθ, ω, δ, δ'), input δMz, outputs (δθ, ω, δ)."""
    w2 = (2 * math.pi * F1) ** 2
    rigid = linearized_model(PROPS, REF)
    a = np.zeros((4, 4))
    a[:2, :2] = rigid.A
    a[2, 3], a[3, 2] = 1.0, -w2
    b = np.zeros((4, 1))
    b[:2] = rigid.B
    b[3, 0] = w2 * KAPPA
    return control.ss(a, b, np.eye(4)[:3], np.zeros((3, 1)))


def simulate_one_mode(ctrl, n=1200):
    """The c2d one-mode model in closed loop with `ctrl`, with saturation: (tip, θ − REF)."""
    sysd = control.c2d(one_mode_model(), H)
    a, b = np.asarray(sysd.A), np.asarray(sysd.B)[:, 0]
    x, tips, errs = np.zeros(4), [], []
    for _ in range(n):
        u = ctrl.update(REF, x[0], x[1])  # θ from 0: the model's δθ is θ itself (θ0 = 0)
        assert abs(u) <= UMAX
        tips.append(x[2])
        errs.append(x[0] - REF)
        x = a @ x + b * u
    return np.array(tips), np.array(errs)


def test_shaped_without_a_mode_falls_back_to_the_rigid_lqr():
    ctrl, info = make_controller("shaped", PROPS, 0.0, REF, H, UMAX, 0.5, modal=(math.inf, 0.0))
    assert type(ctrl) is LQR and info["no_mode"] == 1.0
    with pytest.raises(ValueError, match="unknown controller 'flex'"):
        make_controller("flex", PROPS, 0.0, REF, H, UMAX)


def test_lqr_margins_on_the_rigid_model():
    m = margins(LQR(PROPS, REF, H, UMAX, settle_time=0.5))
    # measured PM 66.9 deg, min |1 + L| 0.927 (the README's table)
    assert m["phase_margin_deg"] > 30 and m["stability_margin"] > 0.8


def test_tip_metrics_of_a_sinusoid():
    t = np.arange(0, 3.0 + 1e-12, H)
    amp, offset = 2e-5, 3e-4
    tip = offset + amp * np.sin(2 * math.pi * 20.0 * t) * (t > 0.5) + 5e-4 * (t < 0.5)
    m = tip_metrics(t, tip)
    assert m["window_start"] == pytest.approx(2.0)
    assert m["tip_peak"] == pytest.approx(offset + 5e-4)
    # 20 whole periods in the last second, 20 samples per period: the mean is the offset and a
    # sample hits the crest, so the residual is the amplitude
    assert m["tip_residual"] == pytest.approx(amp, rel=2e-3)
    assert m["tip_residual_rms"] == pytest.approx(amp / math.sqrt(2), rel=2e-2)


def test_format_table_accepts_formats():
    text = format_table([("X", {"rise_time": 1, "overshoot": 2, "settling_time": 3,
                                "settling_time_tol": 4, "steady_state_error": 5,
                                "peak_torque": 6, "gm": 7.123})],
                        extra={"GM [dB]": ("gm", "{:.1f}"), "missing": "nope"})
    assert " 7.1 |" in text and " 7.12" not in text and text.rstrip().endswith(" - |")


def parse(*argv):
    return config_from_args(build_parser().parse_args(list(argv)))


def test_no_scene_is_todays_experiment():
    cfg = parse()
    assert cfg.scene == "steel" and not cfg.flexible and cfg.record == ()
    assert (cfg.controllers, cfg.setpoint, cfg.duration, cfg.h, cfg.u_max, cfg.settle_time) == \
        (("pid", "lqr"), math.pi / 2, 5.0, 0.01, None, 2.0)
    assert cfg.fmu_params == {"fidelity": "full"}  # the FMU's default scheme, auto
    assert parse("--scene", "steel").__dict__ == cfg.__dict__


def test_soft_scene_and_overrides():
    cfg = parse("--scene", "soft")
    assert cfg.flexible and cfg.controllers == ("lqr", "shaped")
    assert cfg.fmu_params["E"] == 1e8 and cfg.fmu_params["gravity"] is False
    assert (cfg.setpoint, cfg.duration, cfg.h, cfg.u_max) == (0.2, 3.0, 0.0025, 1.0)
    cfg = parse("--scene", "soft", "--param", "E=2e8", "--maxh", "0.04", "--u-max", "2",
                "--dt", "0.005", "--controller", "all", "--fidelity", "rigid")
    assert cfg.fmu_params["E"] == "2e8" and cfg.fmu_params["maxh"] == 0.04
    assert cfg.fmu_params["fidelity"] == "rigid"
    assert (cfg.u_max, cfg.h, cfg.controllers) == (2.0, 0.005, ("pid", "lqr", "shaped"))


# -- the moving-average input shaper, the soft scene's flexibility-aware design -----------------


def test_taps_closed_form_for_a_whole_number_of_samples():
    # f1 = 20 Hz at 400 Hz: exactly 20 samples per period, 20 equal taps; the response is the
    # Dirichlet kernel sin(π f n dt)/(n sin(π f dt)), zero at every multiple of f1 below Nyquist
    taps = moving_average_taps(20.0, H)
    assert len(taps) == 20 and np.all(taps == taps[0]) and taps.sum() == pytest.approx(1, 1e-15)
    f = np.array([5.0, 20.0, 40.0, 63.06, 76.9, 172.4])
    closed = np.sin(np.pi * f * 20 * H) / (20 * np.sin(np.pi * f * H))
    np.testing.assert_allclose(np.abs(shaper_response(taps, f, H)), np.abs(closed), atol=1e-14)
    assert np.abs(shaper_response(taps, [20.0, 40.0, 60.0], H)).max() < 1e-14


def test_taps_for_the_soft_body():
    taps = moving_average_taps(F1, H)
    length = 1 / (F1 * H)  # 19.34 samples
    assert len(taps) == 20 and taps.sum() == pytest.approx(1.0, rel=1e-14)
    assert taps[:-1] == pytest.approx(np.full(19, 1 / length)) and taps[-1] == pytest.approx(
        (length - 19) / length)
    s = np.abs(shaper_response(taps, [F1, 63.06, 76.9, 172.4], H))
    print("|S| at f1 and the higher modes:", s)
    # measured: 1.9e-3 at f1 (the fractional last tap is not an exact null), 0.016, 0.066,
    # 0.028 at the 2nd-4th modes of the soft body
    assert s[0] < 4e-3 and s[1:].max() < 0.1
    with pytest.raises(ValueError, match="sample faster"):
        moving_average_taps(300.0, H)


def test_shaped_lqr_is_dlqr_of_the_shaped_model():
    ctrl = ShapedLQR(PROPS, F1, REF, H, UMAX, settle_time=0.5)
    a, b = shaped_model(PROPS, REF, H, ctrl.taps)
    np.testing.assert_array_equal(ctrl.A, a)
    p = scipy.linalg.solve_discrete_are(a, b, ctrl.Q, ctrl.R)
    k = np.linalg.solve(ctrl.R + b.T @ p @ b, b.T @ p @ a)[0]
    np.testing.assert_allclose(ctrl.K, k, rtol=1e-6)
    # the delay line: feeding u_k through (A, B) gives the plant the FIR-filtered input
    rng = np.random.default_rng(1)
    u = rng.normal(size=60)
    x = np.zeros(len(a))
    sysd = control.c2d(one_mode_model(), H)
    ad, bd = np.asarray(sysd.A)[:2, :2], np.asarray(sysd.B)[:2, 0]
    xp = np.zeros(2)
    filtered = np.convolve(u, ctrl.taps)[:len(u)]
    for k_ in range(len(u)):
        x = a @ x + b[:, 0] * u[k_]
        xp = ad @ xp + bd * filtered[k_]
    np.testing.assert_allclose(x[:2], xp, rtol=1e-10, atol=1e-14)


def test_shaped_lqr_removes_the_residual_on_the_one_mode_model():
    shaped = ShapedLQR(PROPS, F1, REF, H, UMAX, settle_time=0.5)
    tips, errs = simulate_one_mode(shaped)
    rigid_tips, _ = simulate_one_mode(LQR(PROPS, REF, H, UMAX, settle_time=0.5))
    res, res_rigid = np.ptp(tips[-400:]), np.ptp(rigid_tips[-400:])
    print(f"residual ptp: shaped {res:.2e}, rigid {res_rigid:.2e} m")
    # measured: shaped 7.1e-7, rigid 1.25e-4 m (the shaper's null at f1 is 1.9e-3, not exact)
    assert res < 2e-2 * res_rigid and abs(errs[-1]) < 1e-9
    m = margins(shaped)
    # measured: min |1 + L| 0.935, PM 62.6 deg (the rigid LQR: 0.927, 66.9 deg): the shaper's
    # delay is designed for, not suffered
    assert m["stability_margin"] > 0.8 and m["phase_margin_deg"] > 45


class MeasuresTip:
    """A controller that asks the master for the tip deflection and remembers what it got."""

    measurements = ("tip_deflection",)
    dt = H

    def __init__(self):
        self.seen = []

    def update(self, theta_ref, theta, omega, tip_deflection):
        self.seen.append(tip_deflection)
        return 0.1


def test_master_records_extra_outputs_and_feeds_the_measurements():
    from controllers.cosim.master import record_dtype, run_closed_loop
    from controllers.cosim.plants import RigidPlant

    ctrl = MeasuresTip()
    with pytest.raises(ValueError, match="measures"):
        run_closed_loop(RigidPlant(PROPS), ctrl, REF, 0.01, H)  # tip_deflection not recorded
    res = run_closed_loop(RigidPlant(PROPS), ctrl, REF, 0.05, H,
                          record=("tip_deflection", "root_strain"))
    assert res.data.dtype == record_dtype(("tip_deflection", "root_strain"))
    assert np.all(res.data["tip_deflection"] == 0.0) and len(res.data) == 21
    assert ctrl.seen == [0.0] * 21 and np.all(res.data["Mz"] == 0.1)
    with pytest.raises(ValueError, match="no output"):
        RigidPlant(PROPS).extra_outputs(["energy"])
