"""Issue 2, acceptance 1–2: the FEM θ follows the rigid ODE, with the convergence order of the scheme.

The tutorial's Newmark start lags by α·dt/2·t (2.3e-2 rad after 1 s at dt 0.01) and converges
only to first order in dt; the energy–momentum step has no acceleration state, so it has no lag
and converges to second order (em2), and its Yoshida composition to fourth order.
Measured on the coarse mesh (max |θ − θ_rigid|, rad):
  torque  em2  0.01: 3.9e-4, 0.005: 9.6e-5 (×4.0);  yoshida4 0.02: 6.5e-6, 0.01: 5.5e-7 (×12)
  torque_gravity em2 0.01: 1.8e-4, 0.005: 4.5e-5 (×4.0); yoshida4 0.02: 9.8e-6, 0.01: 6.0e-7 (×16)
  swing   em2  0.01: 2.2e-3, 0.005: 5.5e-4 (×4.0);  yoshida4 0.02: 1.8e-4, 0.01: 1.2e-5 (×14)
The ratio is checked at the largest pair of steps where the temporal error is still far above the
≈1e-6 rad elastic difference between the FEM and the rigid body (otherwise it would measure the
physics, not the integrator).
"""
import pytest

from fem_helpers import scene_error

BOUND = 1e-3   # rad, at dt = 0.01 (issue 2)
RATIO = 3.5    # error reduction when dt halves (issue 2); second order gives 4


@pytest.mark.parametrize("scene", ["torque", "torque_gravity", "swing"])
def test_fourth_order_scheme_within_bound_and_converging(scene):
    e10, _, _ = scene_error(scene, 0.01)
    assert e10 <= BOUND
    e40, _, _ = scene_error(scene, 0.04)
    e20, _, _ = scene_error(scene, 0.02)
    assert e20 <= e40 / RATIO
    assert e10 <= e20 / RATIO


@pytest.mark.parametrize("scene", ["torque", "torque_gravity"])
def test_second_order_scheme_has_no_lag(scene):
    e1, w1, _ = scene_error(scene, 0.01, scheme="em2")
    e2, w2, _ = scene_error(scene, 0.005, scheme="em2")
    assert e1 <= BOUND
    assert e2 <= e1 / RATIO
    assert w2 <= w1 / RATIO  # ω too: no half-step lag in the velocity either


def test_second_order_scheme_swing_converges():
    # em2 needs dt = 0.005 for the swing to meet 1e-3 (2.2e-3 at 0.01): it converges at order 2
    e1, _, _ = scene_error("swing", 0.01, scheme="em2")
    e2, _, _ = scene_error("swing", 0.005, scheme="em2")
    assert e2 <= BOUND
    assert e2 <= e1 / RATIO


def test_default_mesh_constant_torque():
    """The spec's scene on the default mesh: constant 0.2 N·m, no gravity, 1 s, dt 0.01."""
    e, w, m = scene_error("torque", 0.01, maxh=0.03)
    assert m.ndof > 4000
    assert e <= BOUND and w <= BOUND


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
