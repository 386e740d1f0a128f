"""Issue 2, acceptance 1–2: the FEM θ follows the rigid ODE, with the convergence order of the
scheme.

The tutorial's Newmark start lags by α·dt/2·t (2.3e-2 rad after 1 s at dt 0.01) and converges
only to first order in dt; the energy–momentum step has no acceleration state, so it has no lag
and converges to second order (em2), and its Yoshida composition to fourth order.
Measured on the coarse mesh (max |θ − θ_rigid|, rad):
  torque  em2  0.01: 1.9e-4, 0.005: 4.8e-5 (×4.0);  yoshida4 0.02: 3.5e-6, 0.01: 3.4e-7 (×10)
  torque_gravity em2 0.01: 1.8e-4, 0.005: 4.5e-5 (×4.0); yoshida4 0.02: 9.8e-6, 0.01: 6.0e-7 (×16)
  swing   em2  0.01: 2.2e-3, 0.005: 5.5e-4 (×4.0);  yoshida4 0.02: 1.8e-4, 0.01: 1.2e-5 (×14)
The ratio is checked at the largest pair of steps where the temporal error is still far above the
≈1e-6 rad elastic difference between the FEM and the rigid body (otherwise it would measure the
physics, not the integrator).
Yoshida4 at 0.04/0.02/0.01 (max |θ − θ_rigid| over the scene, rad): torque 5.3e-5/3.5e-6/3.4e-7,
  torque_gravity 1.5e-4/9.8e-6/6.0e-7, swing 2.6e-3/1.8e-4/1.2e-5, reduction per halving
  10.1–16.4; em2 ratios 3.99–4.00 (θ, and ω with gravity). Without gravity the drive's moment is
  exactly Mz at the midpoint configuration, so ω has no time error: em2 leaves 5.8e-7 / 5.6e-7
  rad/s at 0.01 / 0.005 (the elastic difference; 7.7e-4 / 1.9e-4 with the tutorial's amplitude).
These are deterministic discretization errors, so the bounds are ~1.8x the measured values (the
issue's 1e-3 rad is kept as well) and the order checks ask for a reduction of 8 per halving for
the 4th-order composition (measured ≥ 10.1) and 3.8 for em2 (measured ≥ 3.99).
"""
import pytest

from fem_helpers import scene_error

BOUND = 1e-3   # rad, at dt = 0.01 (issue 2)
RATIO = 3.5    # error reduction when dt halves (issue 2); second order gives 4
RATIO2 = 3.8   # em2, measured 3.99–4.00
RATIO4 = 8.0   # yoshida4, measured 11.9–16.4
# ~1.8x the measured max |θ − θ_rigid| [rad]
YOSHIDA_DT01 = {"torque": 6.2e-7, "torque_gravity": 1.1e-6, "swing": 2.2e-5}
EM2_DT01 = {"torque": 3.5e-4, "torque_gravity": 3e-4}   # measured 1.9e-4, 1.8e-4
OMEGA_FLOOR = 1.1e-6  # [rad/s] em2's ω error without gravity, measured 5.8e-7 (1.9x)
EM2_SWING_DT005 = 9e-4                                # measured 5.5e-4


@pytest.mark.parametrize("scene", ["torque", "torque_gravity", "swing"])
def test_fourth_order_scheme_within_bound_and_converging(scene):
    e10, _, _ = scene_error(scene, 0.01)
    assert e10 <= BOUND
    e40, _, _ = scene_error(scene, 0.04)
    e20, _, _ = scene_error(scene, 0.02)
    print(f"{scene} yoshida4: e40 {e40:.3e} e20 {e20:.3e} e10 {e10:.3e}")
    assert e10 <= YOSHIDA_DT01[scene]
    assert e20 <= e40 / RATIO4
    assert e10 <= e20 / RATIO4


@pytest.mark.parametrize("scene", ["torque", "torque_gravity"])
def test_second_order_scheme_has_no_lag(scene):
    e1, w1, _ = scene_error(scene, 0.01, scheme="em2")
    e2, w2, _ = scene_error(scene, 0.005, scheme="em2")
    print(f"{scene} em2: e1 {e1:.3e} e2 {e2:.3e} w1 {w1:.3e} w2 {w2:.3e}")
    assert e1 <= BOUND and e1 <= EM2_DT01[scene]
    assert e2 <= e1 / RATIO2
    if scene == "torque":  # the impulse M t arrives exactly: ω is at the elastic floor
        assert max(w1, w2) <= OMEGA_FLOOR
    else:
        assert w2 <= w1 / RATIO2  # ω too: no half-step lag in the velocity either


def test_second_order_scheme_swing_converges():
    # em2 needs dt = 0.005 for the swing to meet 1e-3 (2.2e-3 at 0.01): it converges at order 2
    e1, _, _ = scene_error("swing", 0.01, scheme="em2")
    e2, _, _ = scene_error("swing", 0.005, scheme="em2")
    print(f"swing em2: e1 {e1:.3e} e2 {e2:.3e}")
    assert e2 <= BOUND and e2 <= EM2_SWING_DT005
    assert e2 <= e1 / RATIO2


def test_default_mesh_constant_torque():
    """The spec's scene on the default mesh: constant 0.2 N·m, no gravity, 1 s, dt 0.01."""
    e, w, m = scene_error("torque", 0.01, maxh=0.03)
    print(f"default mesh: e {e:.3e} w {w:.3e}")
    assert m.ndof > 4000
    assert e <= BOUND and w <= BOUND
    assert e <= 1e-6 and w <= 3.3e-6  # measured 5.5e-7 rad, 1.8e-6 rad/s (1.8x)


def test_auto_scheme_picks_the_composition_by_step():
    """"auto" (the default) is Yoshida's composition up to 0.015 s and Suzuki's above, bit for
    bit."""
    from fem_helpers import COARSE
    from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions

    def run(scheme, dt):
        m = FullPendulum(PendulumParams(maxh=COARSE), theta0=1.0,
                        options=SolverOptions(scheme=scheme))
        for _ in range(3):
            m.step(0.1, dt)
        return m.theta, m.omega

    assert run("auto", 0.01) == run("yoshida4", 0.01)
    assert run("auto", 0.04) == run("suzuki4", 0.04)
    assert run("auto", 0.04) != run("yoshida4", 0.04)
