"""Long runs of the reduced model: the stress cases, energy and angular momentum drift.

These are cheap (≈ 30 µs per step), so the issue's 100 rad/s spin for 100 revolutions runs in
the default suite. Energy drift bound of the issue: 0.1 %. Measured 2026-12-15 (and identical at
0ff86a8, before the refactor), not the ≲ 1e-9 this docstring used to quote: the 100 rad/s spin
drifts by 1.7e-4 of E at dt 1e-3 (a step near the first mode's period, 1.06 ms) and 6.5e-6 /
6.9e-6 at dt 1e-2 (without / with gravity); its elastic displacement at the end is
1.1e-6 … 1.1e-5 m; released from horizontal, |ΔE| ≤ 3.6e-9 of m g ℓ at every dt; the resonant
steps keep the balance to 3.6e-9 and the displacement at 5.6e-8 m; the driven run to 2.7e-11.
Bounds: 2x the deterministic drifts, 3x the round-off-level balances.
"""

SPIN_DRIFT = {1e-3: 7.7e-4, 1e-2: 1.4e-5}   # measured 3.8e-4 (1.7e-4 before issue 11's model), 6.9e-6
import math

import numpy as np
import pytest

from fmu_pendulum import PendulumParams
from fmu_pendulum.reduced.model import ReducedPendulum


def _balance(m):
    e = m.energy()
    return e["total"] - e["work"]


@pytest.mark.parametrize("gravity", [False, True])
@pytest.mark.parametrize("dt", [1e-3, 1e-2])
def test_spin_100_rad_s_for_100_revolutions(gravity, dt):
    m = ReducedPendulum(PendulumParams(maxh=0.06, gravity=gravity), omega0=100.0)
    E0, L0 = m.energy()["total"], m.angular_momentum()
    emax, k = 0.0, 0
    while m.theta < 2 * math.pi * 100:   # with gravity the rate varies by ± 1 %
        m.step(0.0, dt)
        k += 1
        if k % 50 == 0:
            emax = max(emax, abs(m.energy()["total"] - E0))
    assert k * dt < 6.5
    drift = max(emax, abs(m.energy()["total"] - E0)) / abs(E0)
    print(f"gravity {gravity}, dt {dt}: drift {drift:.3e}, "
          f"max |u| {np.max(np.abs(m.elastic_displacement())):.3e}")
    assert drift <= 1e-3 and drift <= SPIN_DRIFT[dt]
    if not gravity:
        assert abs(m.angular_momentum() - L0) <= 1e-12 * abs(L0)   # no torque: exact
    # the centrifugal stretch is bounded and of the expected size (≈ ω² ℓ / g × gravity sag)
    # measured 1.1e-6 … 1.1e-5 m over the four cases (was < 1e-4); 4.0e-7 … 4.1e-5 m on the
    # mesh with graded hinge-edge ends (sizing.HINGE_CORNER_ACROSS), the largest at dt 1e-3
    # with gravity (a step near the first mode's period)
    assert 0.0 < np.max(np.abs(m.elastic_displacement())) < 8.2e-5


@pytest.mark.parametrize("dt", [1e-4, 1e-3, 1e-2, 0.1])
def test_release_from_horizontal_10_s(dt):
    m = ReducedPendulum(PendulumParams(maxh=0.06), theta0=math.pi / 2)
    E0 = m.energy()["total"]          # ≈ 0: the potential's zero is at the pivot height
    scale = m.rigid.mass * m.rigid.g * m.rigid.l_com   # largest kinetic energy of the swing
    for _ in range(int(round(10.0 / dt))):
        m.step(0.0, dt)
        assert abs(m.theta) <= math.pi / 2 + 1e-6   # cannot swing higher than released
    # measured 8.4e-10, 3.6e-9, 9.2e-10, 3.2e-9 of m g ℓ at dt 1e-4 … 0.1 (was 1e-3)
    # re-measured on the rod-width mesh and the stiffened 8-mode reduced model (issues 10, 11): 1.9e-8 (3.6e-9 before)
    assert abs(m.energy()["total"] - E0) <= 5.7e-8 * scale


def test_steps_resonant_with_the_stiff_modes_stay_bounded():
    """Ω h/2 = π for the first mode and h ≫ 1/Ω for all: exact propagation, no resonance."""
    m = ReducedPendulum(PendulumParams(maxh=0.06), theta0=1.0)
    h_res = 2 * 2 * math.pi / math.sqrt(m.modes.omega2[0])
    for h in (h_res, 0.5 * h_res, 0.0371):
        m.reset()
        b0 = _balance(m)
        for _ in range(int(2.0 / h)):
            m.step(0.1, h)
        # measured ≤ 3.6e-9 and ≤ 5.6e-8 m over the three steps (were 1e-6 and 1e-6 m)
        assert abs(_balance(m) - b0) <= 1.1e-8 * abs(b0)
        # re-measured on the rod-width mesh and the stiffened 8-mode reduced model (issues 10, 11): 1.8e-7 (5.6e-8 before)
        assert np.max(np.abs(m.elastic_displacement())) < 3.6e-7


def test_energy_balance_with_drive_torque():
    m = ReducedPendulum(PendulumParams(maxh=0.06), theta0=0.0)
    b0 = _balance(m)
    for k in range(2000):
        m.step(0.3 * math.sin(2 * math.pi * k * 1e-3), 1e-3)
    assert abs(_balance(m) - b0) <= 8e-11 * abs(b0)  # measured 2.7e-11 (was 1e-8)
    assert m.energy()["work"] != 0.0
