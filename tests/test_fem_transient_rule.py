"""The full model's damped-transient step rule (fmu_pendulum/full/transient.py): the composition's
error on a damped mode, when the rule refines, and what it buys on a soft body's held ringing."""
import math

import numpy as np
import pytest

from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions
from fmu_pendulum.full.transient import mode_error
from fmu_pendulum.full.vibration import phase_error
from fmu_pendulum.stepping import COMPOSITIONS
from pendulum_lab.scenes import FLEXIBLE, H


@pytest.mark.parametrize("scheme", ["em2", "yoshida4", "suzuki4"])
def test_mode_error_is_the_phase_error_of_an_undamped_mode(scheme):
    # a phase error δ = e x per step is |e^(iδ) − 1| / x = 2 |sin(δ/2)| / x per radian
    for x in (0.05, 0.2, 0.5, 1.0):
        delta = phase_error(COMPOSITIONS[scheme], x) * x
        assert mode_error(COMPOSITIONS[scheme], x, 0.0) == pytest.approx(
            2 * math.sin(delta / 2) / x, rel=1e-9)


@pytest.mark.parametrize("scheme", ["em2", "yoshida4"])
def test_mode_error_matches_the_composed_step_on_a_damped_mode(scheme):
    """The product of the stages' Cayley transforms on the mode's eigenvalue against the
    eigenvalue of the composed 2x2 step (schemes.amplification's matrices)."""
    zeta, x = 0.3, 0.4
    A = np.array([[0.0, 1.0], [-1.0, -2.0 * zeta]])
    step = np.eye(2)
    for g in COMPOSITIONS[scheme]:
        step = np.linalg.solve(np.eye(2) - 0.5 * g * x * A, np.eye(2) + 0.5 * g * x * A) @ step
    mu = max(np.linalg.eigvals(step), key=lambda z: z.imag)
    lam = complex(-zeta, math.sqrt(1 - zeta ** 2)) * x
    assert mode_error(COMPOSITIONS[scheme], x, zeta) == pytest.approx(
        abs(mu / np.exp(lam) - 1) / x, rel=1e-9)


def test_the_rule_is_off_on_an_undamped_body():
    soft = FullPendulum(PendulumParams(E=1e8, maxh=0.06), theta0=1.0)
    assert not soft.transient.active
    soft.advance(0.0, H, 0.04)
    assert soft.stats["transient_steps"] == 0


def test_damped_steel_is_resolved_while_it_rings_and_then_let_go():
    """Released steel at ζ₁ = 2 % (945 Hz): the release rings at ~1.5e-8 m of tip for a few
    communication steps, which the rule follows with many internal steps; by 0.1 s the ringing
    is below TRANSIENT_FLOOR and the steps are single again."""
    steel = FullPendulum(PendulumParams(damping_ratio=0.02, maxh=0.06), theta0=1.0)
    assert steel.transient.active
    counts = []
    for _ in range(10):
        before = steel.stats["transient_steps"]
        steel.advance(0.0, H, 0.04)
        counts.append(steel.stats["transient_steps"] - before)
    assert counts[0] > 0 and counts[-1] == 0, counts


def test_held_ringing_of_a_damped_soft_body_is_resolved_and_the_rule_lets_go():
    """soft_damped_hold over its first 0.1 s: the hold torque starts the ringing. At the FMU's
    defaults the tip stays within 2 % of its peak of the midpoint rule at H/32 on the same mesh
    (one of the runs of benchmarks/damped_cost.py's time discretization); over the whole scene
    the benchmark measured 0.5 % of the peak with the rule, 39 % before it, at 0.09 s."""
    sc = FLEXIBLE["soft_damped_hold"]
    p = PendulumParams(**sc.params)
    model = FullPendulum(p, sc.theta0)
    fine = FullPendulum(p, sc.theta0, options=SolverOptions(scheme="em2", tol_u=1e-10),
                        mesh=model.mesh)
    law = sc.law(model.rigid)
    tips = []
    for k in range(10):
        for m, dt_max in ((model, 0.04), (fine, H / 32)):
            m.advance(law(m.theta, m.omega, k * H), H, dt_max)
        tips.append((model.tip_deflection(), fine.tip_deflection()))
    tips = np.array(tips)
    peak = np.max(np.abs(tips[:, 1]))
    assert model.stats["transient_steps"] >= 1 and model.stats["steps"] > 10
    assert np.max(np.abs(tips[:, 0] - tips[:, 1])) < 0.02 * peak
