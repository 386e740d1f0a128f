"""The full model's excited-body step rule (fmu_pendulum/vibration.py): the first mode's vibration
energy, the phase error of the compositions, when the rule switches on, and that it replays."""
import math

import numpy as np
import pytest

from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions
from fmu_pendulum.body.beam import cantilever_frequency
from fmu_pendulum.body.corotation import rotate_by
from fmu_pendulum.state_codec import decode_state, encode_state
from fmu_pendulum.stepping import COMPOSITIONS
from fmu_pendulum.full.vibration import EXCITED_COUPLING, EXCITED_DT, phase_error
from pendulum_lab.scenes import H, square_wave

SOFT = dict(E=1e8, gravity=True)


def test_phase_error_of_the_midpoint_rule_and_the_fourth_order_compositions():
    x = 0.3
    assert phase_error(COMPOSITIONS["em2"], x) == pytest.approx(1 - 2 * math.atan(x / 2) / x,
                                                               rel=1e-12)
    for name in ("yoshida4", "suzuki4"):   # fourth order: halving the step divides by ~2^4
        ratio = phase_error(COMPOSITIONS[name], 0.1) / phase_error(COMPOSITIONS[name], 0.05)
        assert 15.0 < ratio < 17.0, (name, ratio)
    # Suzuki's error constant is far below Yoshida's (66x at x = 0.32, the rule's resolution)
    assert phase_error(COMPOSITIONS["suzuki4"], 0.32) < phase_error(COMPOSITIONS["yoshida4"],
                                                                    0.32) / 30


@pytest.mark.parametrize("over", [{}, {"E": 1e8}, {"r_rod": 0.002}])
def test_cantilever_estimate_is_a_lower_bound_of_the_first_frequency(over):
    """Measured ratios f1 / estimate: 4.2 (steel, soft), 6.0 (2 mm rod): the gate of the rule
    may use it as a lower bound."""
    p = PendulumParams(maxh=0.06, **over)
    m = FullPendulum(p)
    ratio = 2 * math.pi * m.modal.f1 / cantilever_frequency(p)
    assert 3.5 < ratio < 7.0, ratio


def test_vibration_energy_of_a_pure_first_mode_displacement():
    """At rest, without gravity or torque, a displacement a·φ₁ carries E₁ = ½ Ω₁² a² exactly,
    at any rotation of the body."""
    m = FullPendulum(PendulumParams(maxh=0.06, E=1e8, gravity=False), theta0=0.7)
    phi, w1 = m.modes.Phi[:, 0], 2 * math.pi * float(m.modes.frequencies[0])
    a = 1e-3
    st = m.get_state()
    x = rotate_by(m._X + a * phi, 0.7)
    st.u[: m.nV] = x - m._X
    assert m.vibration.energy(st, 0.0, 0.0) == pytest.approx(0.5 * w1 * w1 * a * a, rel=1e-9)
    # the quasi-static deflection of a torque is not vibration: q = q_s gives zero
    b = float(phi @ m.ops.f_torque)
    st.u[: m.nV] = rotate_by(m._X + (2.0 * b / w1 ** 2) * phi, 0.7) - m._X
    assert m.vibration.energy(st, 0.0, 2.0) == pytest.approx(0.0, abs=1e-12 * m.mgl)


def test_rule_refines_a_torque_step_on_the_soft_body_from_the_first_step_and_replays():
    m = FullPendulum(PendulumParams(**SOFT))
    thetas = []
    for k in range(3):
        m.advance(square_wave(k * H), H, 0.04)
        thetas.append(m.theta)
        if k == 0:
            saved = encode_state(m.get_state())
    assert m.stats["excited_steps"] == 3 and m.get_state().excited
    n_internal = math.ceil(H / EXCITED_DT - 1e-9)
    assert m.stats["stages"] == 3 * n_internal * len(COMPOSITIONS["suzuki4"])
    # the flag travels with the state: a replay from the serialized state is bit for bit
    m.set_state(decode_state(saved))
    again = [thetas[0]]
    for k in (1, 2):
        m.advance(square_wave(k * H), H, 0.04)
        again.append(m.theta)
    assert again == thetas
    # the rule off (SolverOptions.excited_dt = None): one Yoshida step per H
    off = FullPendulum(PendulumParams(**SOFT), options=SolverOptions(excited_dt=None),
                       mesh=m.mesh)
    off.advance(2.0, H, 0.04)
    assert off.stats["excited_steps"] == 0 and off.stats["stages"] == 3


def test_rule_leaves_a_held_soft_body_and_the_steel_body_alone():
    """Held at π/2 (gravity feed-forward, no spin): Q ≈ 0. Steel: the gate skips the check
    (cantilever estimate 1,400 rad/s > GATE_OMEGA) and never computes the mode."""
    m = FullPendulum(PendulumParams(**SOFT), theta0=math.pi / 2)
    ff = m.rigid.mass * m.rigid.g * m.rigid.l_com
    q = m.vibration.coupling(m.get_state(), 0.0, float(m.rigid.alpha(m.theta, ff)), ff, H,
                             COMPOSITIONS["yoshida4"])
    assert q < 1e-3 * EXCITED_COUPLING
    steel = FullPendulum(PendulumParams(maxh=0.06, gravity=True), theta0=math.pi / 2)
    for k in range(3):
        steel.advance(square_wave(k * H), H, 0.04)
    assert steel.stats["excited_steps"] == 0 and "modes" not in vars(steel)
    assert not steel.vibration.active and np.isfinite(steel.theta)
