"""Outputs of the core model: proxies, stress on request, and only the terms a scene needs."""
import math

import numpy as np
import pytest

from fmu_pendulum import FullPendulum, FEMState, PendulumParams
from fmu_pendulum.body import operators as linear
from pendulum_lab import statics

from fem_helpers import COARSE


def test_initial_rigid_state_and_consistent_acceleration():
    m = FullPendulum(PendulumParams(maxh=COARSE), theta0=1.0, omega0=-2.0)
    assert m.theta == 1.0
    assert m.omega == pytest.approx(-2.0, rel=1e-15)  # measured 3.3e-16 (was 1e-12)
    assert m.angular_momentum() == pytest.approx(-2.0 * m.rigid.inertia, rel=1e-12)
    r = m.rigid
    # measured: the same bits (was pytest.approx's default rel 1e-6)
    assert m.alpha == pytest.approx(-r.mass * r.g * r.l_com * math.sin(1.0) / r.inertia,
                                    rel=1e-15)
    e = m.energy()
    print(f"strain {e['strain']:.3e} J, "
          f"total rel {abs(e['total'] / r.energy(1.0, -2.0) - 1):.3e}")
    # a rigid rotation is strain free up to round-off of W: μ·ε_mach·area·h ≈ 2e-9 J at most;
    # measured −7.8e-11 J, bound 3x (was 2e-9)
    assert abs(e["strain"]) < 2.5e-10
    # the FEM energy uses the mass matrix, RigidProperties uses Integrate: their quadratures on
    # the curved elements differ by 1.8e-8 relative (measured; bound 1.7x, was 1e-7)
    assert e["total"] == pytest.approx(r.energy(1.0, -2.0), rel=3e-8)


def test_gravity_off_assembles_no_gravity_term():
    on = FullPendulum(PendulumParams(maxh=COARSE, gravity=True))
    off = FullPendulum(PendulumParams(maxh=COARSE, gravity=False))
    assert "gravity" in on.terms and "gravity" not in off.terms
    assert off.energy()["gravity"] == 0.0
    assert "follower_torque" in on.terms
    fixed = FullPendulum(PendulumParams(maxh=COARSE, follower=False))
    assert "fixed_torque" in fixed.terms and "follower_torque" not in fixed.terms


def test_theta_unwraps_over_full_turns():
    m = FullPendulum(PendulumParams(maxh=COARSE, gravity=False), omega0=20.0)
    for _ in range(50):
        m.step(0.0, 0.01)
    assert m.theta > 2 * math.pi + 3.0  # 10 rad, not wrapped into (−π, π]
    # 0.5 s at 20 rad/s: measured 10 − 1.05e-3 rad (centrifugal stretch, time error); 1.9x
    assert abs(m.theta - 10.0) < 2e-3


def test_von_mises_of_hanging_rod_matches_axial_stress():
    """Stress recovery on request: uniaxial rod stress at y = −0.09 from the weight below it.

    Measured: von Mises −2.1e-6 and σ_yy −1.0e-6 relative to the 1D axial stress; bounds ~2.4x
    (were 2 %)."""
    p = PendulumParams()
    m = FullPendulum(p)
    sag = statics.static_sag(linear.assemble(m.mesh, p)).vec.FV().NumPy()
    st = m.get_state()
    u = np.zeros_like(st.u)
    u[: m.nV] = sag
    m.set_state(FEMState(0.0, u, np.zeros_like(st.v), 0.0, 0.0, 0.0))
    sigma, vm = m.stress()
    y0 = -0.09
    w = 2 * p.r_rod
    weight_below = (m.rigid.mass - p.rho_area * w * abs(y0)) * p.g
    axial = weight_below / (w * p.thickness)
    pt = m.mesh(0.0, y0)
    print(f"von Mises rel {vm(pt) / axial - 1:.3e}, σ_yy rel {sigma(pt)[3] / axial - 1:.3e}")
    assert vm(pt) == pytest.approx(axial, rel=5e-6)
    assert sigma(pt)[3] == pytest.approx(axial, rel=2.5e-6)  # σ_yy, tension
    assert m.max_von_mises() >= vm(pt)
