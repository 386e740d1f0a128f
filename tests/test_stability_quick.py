"""The cheap cases of the stress suite (pendulum_lab.stress_suite) as tests, with the suite's bounds.

Same worker and same pass/fail rule as the suite, shortened horizons, coarse mesh maxh = 0.06
(1884 dofs). The coarse mesh is enough for what is asserted: energy and angular-momentum
conservation and Newton robustness are properties of the time scheme, and the coarse mesh has
the same material and the same rigid-body motion (work_precision shows θ is mesh-insensitive to
~1e-6 rad; the full suite runs the swing, spin-up, torque-step and communication-step cases on
the default mesh, see docs/guide/benchmarks.md). Each case costs 1–5 s.

The suite's own bounds (ENERGY_TOL 1e-4, MOMENTUM_TOL 1e-6, theta_rigid_tol 1e-3 … 1e-2) are
requirement limits; on top of them each test bounds what was measured here (2026-12-15, maxh
0.06): energy and angular-momentum drifts (Newton error) at 3x, θ errors against the rigid ODE
(deterministic) at 2x. The numbers are in each test.
"""
import math

import pytest

from pendulum_lab import stress_suite as stability

COARSE = 0.06
CASES = {c["case"]: c for c in stability.cases(quick=True, tutorial=False)}


def _run(name, **override):
    c = dict(CASES[name], maxh=COARSE, **override)
    r = stability.run_case(c)
    ok, why = stability.verdict(c, r)
    print(name, {k: r[k] for k in ("energy_drift_rel", "L_drift_rel", "max_theta_err_rigid")
                 if k in r})
    return c, r, ok, why


def test_swing_from_horizontal_survives_where_tutorial_fails():
    # 3 s covers t ≈ 2.2 s, where the tutorial's Newmark scheme loses Newton convergence
    c, r, ok, why = _run("swing60", t_end=3.0)
    assert ok, why
    assert r["newton_failures"] == 0 and r["t_sim"] == pytest.approx(3.0)
    assert r["max_abs_theta"] <= math.pi / 2 + 1e-3
    # measured: energy drift 5.06e-8 (1.65e-8 before the reflecting predictor of the seventh
    # session, whose stages converge in fewer iterations, i.e. closer to the Newton tolerance;
    # 3.7e-9 before the co-rotated Newton of 60f7f59), |θ − θ_rigid| 2.96e-5 rad over the 3 s
    assert r["energy_drift_rel"] <= 1.5e-7
    assert r["max_theta_err_rigid"] <= 6e-5


@pytest.mark.parametrize("name,t_end", [("spin20", 1.0), ("spin100_dtmax", 1.0)])
def test_free_spin_conserves_energy_and_momentum(name, t_end):
    # spin100_dtmax: 100 rad/s at the default dt_max, i.e. several radians per step
    c, r, ok, why = _run(name, t_end=t_end)
    assert ok, why
    assert r["L_drift_rel"] <= stability.MOMENTUM_TOL
    assert r["energy_drift_rel"] <= stability.ENERGY_TOL
    # measured over 1 s: spin20 L 8.2e-10, E 1.6e-9; spin100_dtmax L 3.0e-8, E 6.4e-8
    L_bound, E_bound = {"spin20": (2.5e-9, 5e-9), "spin100_dtmax": (2.7e-7, 2e-7)}[name]  # L: 9.0e-8 on the new mesh
    assert r["L_drift_rel"] <= L_bound and r["energy_drift_rel"] <= E_bound


def test_torque_steps_energy_balance():
    # ±10 N m every 0.1 s, α = ±226 rad/s², ω up to 21 rad/s. With dt_max 0.01 θ meets 1e-3
    # (measured 7.5e-5 on this mesh); at the default dt_max 0.04 the energy balance holds but θ
    # is off by ~5e-3 rad (the suite's one accuracy failure), so only that is asserted there
    c, r, ok, why = _run("torque_steps10_dt0.01", t_end=0.6)
    assert ok, why
    assert r["max_theta_err_rigid"] <= c["theta_rigid_tol"]
    # measured 6.5e-5 rad and an energy balance of 5.0e-7 (dt_max 0.01), 5.8e-7 (0.04)
    assert r["max_theta_err_rigid"] <= 1.3e-4 and r["energy_drift_rel"] <= 1.5e-6
    c, r, ok, why = _run("torque_steps10", t_end=0.6)
    assert r["newton_failures"] == 0 and r["energy_drift_rel"] <= stability.ENERGY_TOL
    assert r["energy_drift_rel"] <= 1.8e-6


@pytest.mark.parametrize("H,t_end", [(1e-4, 0.01), (0.1, 1.0)])
def test_communication_step_extremes(H, t_end):
    c, r, ok, why = _run(f"comm_H{H:g}", t_end=t_end)
    assert ok, why
    assert r["max_theta_err_rigid"] <= 1e-4
    # measured |θ − θ_rigid| 7.6e-12 rad (H 1e-4, 0.01 s) and 3.2e-6 rad (H 0.1, 1 s)
    # 1e-4: measured 5.3e-11 on the rod-width mesh (7.6e-12 before); 0.1: 3.2e-6
    assert r["max_theta_err_rigid"] <= {1e-4: 1.6e-10, 0.1: 6.5e-6}[H]
