"""Issue 2, acceptance 3: long swings and spins stay bounded and conserve what they should.

The tutorial's plain Newmark loses Newton convergence at t ≈ 2.2 s in the swing from horizontal at
dt 0.01 (benchmarks/stability.py reproduces it). The energy–momentum step conserves angular
momentum exactly and energy up to the Newton error. Newton stops once the error left after the
last update (|Δu|²/|Δu_prev|) is below the tolerance, which saves a third of the iterations; the
energy then drifts by ~1e-10 of m g ℓ per step (measured on the coarse mesh: swing from π/2,
10 s: |ΔE|/(m g ℓ) = 3.6e-7; iterating every step to |Δu| < 1e-10 m instead gives 3e-10;
spin at 20 rad/s, 5 s: |ΔE|/E ≈ 1e-10, |ΔL|/L ≈ 2e-11). The issue's bounds are 1 %; the tighter
SOLVER_BOUND checks conservation to the Newton error over ~1e3 steps.
"""
import math

from fmu_pendulum import FullPendulum, PendulumParams

from fem_helpers import COARSE

ISSUE_BOUND = 1e-2
SOLVER_BOUND = 1e-6


def test_swing_from_horizontal_10s():
    m = FullPendulum(PendulumParams(gravity=True, maxh=COARSE), theta0=math.pi / 2)
    scale = m.rigid.mass * m.rigid.g * m.rigid.l_com  # the swing's energy range
    e0 = m.energy()["total"]
    th_max, drift = 0.0, 0.0
    for k in range(1000):
        m.step(0.0, 0.01)
        th_max = max(th_max, abs(m.theta))
        if k % 50 == 49:
            drift = max(drift, abs(m.energy()["total"] - e0) / scale)
    assert drift <= ISSUE_BOUND and drift <= SOLVER_BOUND
    # energy conservation forbids passing the release angle; 1e-6 rad covers the elastic part
    assert th_max <= math.pi / 2 + 1e-6
    assert th_max >= math.pi / 2 - 1e-3  # and it does come back up on the other side
    assert m.stats["steps"] == 1000


def test_free_spin_20rad_s_5s():
    m = FullPendulum(PendulumParams(gravity=False, maxh=COARSE), omega0=20.0)
    e0, l0 = m.energy()["total"], m.angular_momentum()
    th_prev, monotone = m.theta, True
    for _ in range(500):
        m.step(0.0, 0.01)
        monotone &= m.theta > th_prev
        th_prev = m.theta
    assert abs(m.energy()["total"] - e0) / e0 <= SOLVER_BOUND
    assert abs(m.angular_momentum() - l0) / l0 <= SOLVER_BOUND
    assert monotone  # a free spin never turns back
    assert abs(m.theta - 100.0) < 0.05  # 5 s at 20 rad/s; 4th-order phase error ≈ 1e-2 rad
    assert abs(m.omega - 20.0) < 1e-3


def _spin_up(dt):
    m = FullPendulum(PendulumParams(gravity=False, maxh=COARSE))
    e0 = m.energy()["total"]
    for _ in range(round(1.0 / dt)):
        m.step(2.0, dt)
    return m, e0


def test_spin_up_energy_balance():
    """Under a constant follower torque the energy gained equals the work of the traction, and
    the angular impulse M·t arrives with the scheme's fourth-order error."""
    m, e0 = _spin_up(0.01)
    e = m.energy()
    assert e["work"] > 40.0  # ≈ ½ (M t)² / I = 45 J, spun up to 45 rad/s
    assert abs(e["total"] - e0 - e["work"]) <= SOLVER_BOUND * e["work"]
    # the follower moment at the midpoint configuration is M cos²(Δθ/2): at 45 rad/s and
    # dt 0.01 (Δθ ≈ 0.45 rad per step) measured |L − M t|/(M t) = 2.3e-3
    d10 = abs(m.angular_momentum() - 2.0) / 2.0
    m, _ = _spin_up(0.005)
    d05 = abs(m.angular_momentum() - 2.0) / 2.0
    assert d10 < 1e-2
    assert d05 < d10 / 8  # fourth order gives 16


def test_advance_refines_internal_steps_for_fast_rotation():
    """advance() limits the turn per internal step: a spin-up to 50 rad/s through 0.04 s
    communication steps stays as accurate as the slow scenes (measured 7.5e-4 rad after
    2.2 s, against 0.39 rad with dt_max alone)."""
    from fmu_pendulum import SolverOptions

    def spin_up(dtheta_max):
        m = FullPendulum(PendulumParams(gravity=False, maxh=COARSE),
                        options=SolverOptions(scheme="suzuki4", dtheta_max=dtheta_max))
        n = 55  # 2.2 s at 1 N·m: up to 50 rad/s
        for _ in range(n):
            m.advance(1.0, 0.04, 0.04)
        exact = 0.5 / m.rigid.inertia * (n * 0.04) ** 2
        return abs(m.theta - exact), m.stats["steps"]

    err, steps = spin_up(0.2)
    err_coarse, steps_coarse = spin_up(math.inf)
    assert steps_coarse == 55 and steps > 4 * steps_coarse
    assert err <= 1e-3
    assert err_coarse > 100 * err
