"""Issue 2, acceptance 3: long swings and spins stay bounded and conserve what they should.

The tutorial's plain Newmark loses Newton convergence at t ≈ 2.2 s in the swing from horizontal at
dt 0.01 (benchmarks/stability.py reproduces it). The energy–momentum step conserves angular
momentum exactly and energy up to the Newton error. Newton stops once the error left after the
last update (|Δu|²/|Δu_prev|) is below the tolerance, which saves a third of the iterations; the
energy then drifts by ~1e-10 of m g ℓ per step (measured on the coarse mesh: swing from π/2,
10 s: |ΔE|/(m g ℓ) = 3.6e-7; iterating every step to |Δu| < 1e-10 m instead gives 3e-10;
spin at 20 rad/s, 5 s: |ΔE|/E ≈ 1e-10, |ΔL|/L ≈ 2e-11). The issue's bounds are 1 %; the tighter
SOLVER_BOUND checks conservation to the Newton error over ~1e3 steps.
Re-measured 2026-12-15 (same numbers at 0ff86a8, before the refactor): swing 10 s |ΔE|/(m g ℓ)
3.6e-7, max θ − π/2 = −7.1e-7 rad; spin 20 rad/s 5 s |ΔE|/E 4.8e-8 and |ΔL|/L 2.5e-8 (not the
1e-10 / 2e-11 quoted above), θ − 100 = −1.05e-2 rad, ω − 20 = −9.2e-5 rad/s; spin-up energy
balance 2.3e-8 of the work, |L − M t|/(M t) 2.3e-3 at dt 0.01 and 1.7e-4 at 0.005 (×14.0);
rotation-limited advance 7.2e-4 rad against 0.39 rad (×543). Conservation errors are Newton
error: bounds 3x; the others are deterministic discretization errors: ~2x (ratios ÷1.4–1.8).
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
    print(f"swing: drift {drift:.3e}, max θ − π/2 {th_max - math.pi / 2:.3e}")
    assert drift <= ISSUE_BOUND and drift <= SOLVER_BOUND  # measured 3.6e-7: already < 3x
    # energy conservation forbids passing the release angle; 1e-6 rad covers the elastic part
    assert th_max <= math.pi / 2 + 1e-6
    assert th_max >= math.pi / 2 - 1.5e-6  # and it does come back up (measured −7.1e-7)
    assert m.stats["steps"] == 1000


def test_free_spin_20rad_s_5s():
    m = FullPendulum(PendulumParams(gravity=False, maxh=COARSE), omega0=20.0)
    e0, l0 = m.energy()["total"], m.angular_momentum()
    th_prev, monotone = m.theta, True
    for _ in range(500):
        m.step(0.0, 0.01)
        monotone &= m.theta > th_prev
        th_prev = m.theta
    print(f"spin: |ΔE|/E {abs(m.energy()['total'] - e0) / e0:.3e}, "
          f"|ΔL|/L {abs(m.angular_momentum() - l0) / l0:.3e}, θ − 100 {m.theta - 100.0:.3e}, "
          f"ω − 20 {m.omega - 20.0:.3e}")
    assert abs(m.energy()["total"] - e0) / e0 <= 1.5e-7       # measured 4.8e-8 (was 1e-6)
    assert abs(m.angular_momentum() - l0) / l0 <= 7.5e-8      # measured 2.5e-8 (was 1e-6)
    assert monotone  # a free spin never turns back
    assert abs(m.theta - 100.0) < 2e-2  # 5 s at 20 rad/s; measured −1.05e-2 rad (was 0.05)
    assert abs(m.omega - 20.0) < 1.8e-4  # measured −9.2e-5 rad/s (was 1e-3)


def _spin_up(dt):
    m = FullPendulum(PendulumParams(gravity=False, maxh=COARSE))
    e0 = m.energy()["total"]
    for _ in range(round(1.0 / dt)):
        m.step(2.0, dt)
    return m, e0


def test_spin_up_energy_balance():
    """Under a constant follower torque the energy gained equals the work of the traction, and
    the angular impulse M·t arrives exactly: the traction's amplitude makes its moment about the
    pivot M at the midpoint configuration where the step applies it."""
    m, e0 = _spin_up(0.01)
    e = m.energy()
    assert e["work"] > 40.0  # ≈ ½ (M t)² / I = 45 J, spun up to 45 rad/s
    print(f"spin-up: balance {abs(e['total'] - e0 - e['work']) / e['work']:.3e}")
    # measured 2.2e-7 with the co-rotated Newton; requirement 1e-6
    assert abs(e["total"] - e0 - e["work"]) <= 6.6e-7 * e["work"]
    # measured |L − M t|/(M t) = 1.6e-8 at dt 0.01 and 8.2e-9 at 0.005 (the Newton tolerance);
    # with the reference amplitude Mz / D the midpoint moment was M cos²(Δθ/2), 4.0e-5 here
    for dt, run in ((0.01, m), (0.005, _spin_up(0.005)[0])):
        d = abs(run.angular_momentum() - 2.0) / 2.0
        print(f"spin-up: dt {dt}: |L - M t| / M t = {d:.3e}")
        assert d < 5e-8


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
    print(f"advance: err {err:.3e}, coarse {err_coarse:.3e}, steps {steps}")
    assert steps_coarse == 55 and steps > 4 * steps_coarse
    assert err <= 1e-3  # measured 7.2e-4: already within 1.4x
    assert err_coarse > 300 * err  # measured 543x (was 100x)
