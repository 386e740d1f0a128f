"""The "auto" scheme's choice of the midpoint rule alone (newton.midpoint_suffices).

The choice rests on a model of the full model's step on the rigid proxy
(`RigidProperties.midpoint_step`: the midpoint rule's rotation kinematics, and the loads on the
chord mid-point configuration). Measured on the coarse steel body, one em2 step, FEM against the
proxy / FEM against the exact rigid ODE:
  θ = 1, ω = 0.5, 0.3 N m, gravity, dt 0.02: 2.5e-8 / 1.6e-6 rad, 1.0e-7 / 4.7e-4 rad/s;
    dt 0.01: 5.1e-9 / 4.0e-7 rad, 1.2e-7 / 5.9e-5 rad/s;
  θ = 0, ω = 5, 0.2 N m, no gravity, dt 0.02: 2.3e-6 / 8.3e-5 rad, 1.5e-6 / 1.5e-6 rad/s (the
    drive's moment is exactly Mz at the chord mid-point, so ω has no time error; the 1.5e-6 is
    the elastic body's);
  so the proxy carries ≥ 97 % of the midpoint rule's error. Its own local error in ω drops
  8.0x per halving for em2 (third order) and ≥ 100x for Yoshida's composition.
Bounds: the proxy within 10 % of the FEM step's error, the order ratios 7-9 and ≥ 25.
"""
import math

import pytest

from fem_helpers import COARSE
from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions
from fmu_pendulum.rigid import integrate
from fmu_pendulum.stepping import COMPOSITIONS

TH0, OM0, MZ = 1.0, 0.5, 0.3


@pytest.fixture(scope="module")
def props():
    return FullPendulum(PendulumParams(maxh=COARSE, gravity=True), TH0, OM0).rigid


@pytest.mark.parametrize("gravity, th0, om0, Mz, dt", [
    (True, TH0, OM0, MZ, 0.02), (True, TH0, OM0, MZ, 0.01), (False, 0.0, 5.0, 0.2, 0.02)])
def test_the_rigid_proxy_reproduces_the_midpoint_steps_error(gravity, th0, om0, Mz, dt):
    m = FullPendulum(PendulumParams(maxh=COARSE, gravity=gravity), th0, om0,
                     options=SolverOptions(scheme="em2"))
    m.step(Mz, dt)
    th, om = m.rigid.midpoint_step(th0, om0, Mz, dt)
    exact = integrate(m.rigid, (th0, om0), Mz, dt)
    print(f"dt {dt}: FEM - proxy {m.theta - th:.3e} rad {m.omega - om:.3e} rad/s; "
          f"FEM - exact {m.theta - exact[0]:.3e} rad {m.omega - exact[1]:.3e} rad/s")
    assert abs(m.theta - th) <= 0.1 * abs(m.theta - exact[0])
    if gravity:
        assert abs(m.omega - om) <= 0.1 * abs(m.omega - exact[1])
    else:  # the drive's moment is exactly Mz at the midpoint: ω has no time error to carry
        assert abs(om - exact[1]) <= 1e-10 * abs(exact[1])


def test_the_proxys_local_error_has_the_schemes_order(props):
    def err(scheme, dt):
        exact = integrate(props, (TH0, OM0), MZ, dt)
        return abs(props.midpoint_step(TH0, OM0, MZ, dt, COMPOSITIONS[scheme])[1] - exact[1])
    r2 = err("em2", 0.01) / err("em2", 0.005)
    r4 = err("yoshida4", 0.02) / err("yoshida4", 0.01)
    print(f"ω error per halving: em2 {r2:.2f}, yoshida4 {r4:.1f}")
    assert 7.0 <= r2 <= 9.0
    assert r4 >= 25.0


def _hold(scheme, theta0=math.pi / 2, steps=5):
    m = FullPendulum(PendulumParams(maxh=COARSE, gravity=True), theta0,
                     options=SolverOptions(scheme=scheme))
    r = m.rigid
    for _ in range(steps):  # gravity feed-forward and a PD law about π/2 (the flex scenes' hold)
        Mz = r.mass * r.g * r.l_com + r.inertia * (100.0 * (math.pi / 2 - m.theta)
                                                   - 20.0 * m.omega)
        m.advance(Mz, 0.01, 0.04)
    return m


def test_auto_takes_the_midpoint_rule_on_a_held_body_and_yoshida_on_a_swing():
    held = _hold("auto")
    assert held.stats["stages"] == held.stats["steps"] == 5  # one stage per step
    assert (held.theta, held.omega) == (_hold("em2").theta, _hold("em2").omega)
    swing = _hold("auto", theta0=1.0)  # 0.57 rad off the hold: the law swings it hard
    assert swing.stats["stages"] == 3 * swing.stats["steps"]
    assert (swing.theta, swing.omega) == (_hold("yoshida4", 1.0).theta,
                                          _hold("yoshida4", 1.0).omega)
