"""Outputs of the core model: proxies, stress on request, and only the terms a scene needs."""
import math

import numpy as np
import pytest

from fmu_pendulum import FullPendulum, FEMState, PendulumParams
from fmu_pendulum import linear
from pendulum_lab import statics

from fem_helpers import COARSE


def test_initial_rigid_state_and_consistent_acceleration():
    m = FullPendulum(PendulumParams(maxh=COARSE), theta0=1.0, omega0=-2.0)
    assert m.theta == 1.0
    assert m.omega == pytest.approx(-2.0, rel=1e-12)
    assert m.angular_momentum() == pytest.approx(-2.0 * m.rigid.inertia, rel=1e-12)
    r = m.rigid
    assert m.alpha == pytest.approx(-r.mass * r.g * r.l_com * math.sin(1.0) / r.inertia)
    e = m.energy()
    # a rigid rotation is strain free up to round-off of W: μ·ε_mach·area·h ≈ 2e-9 J
    assert abs(e["strain"]) < 2e-9
    # the FEM energy uses the mass matrix, RigidProperties uses Integrate: their quadratures on
    # the curved elements differ by 2e-8 relative
    assert e["total"] == pytest.approx(r.energy(1.0, -2.0), rel=1e-7)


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


def test_von_mises_of_hanging_rod_matches_axial_stress():
    """Stress recovery on request: uniaxial rod stress at y = −0.09 from the weight below it."""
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
    assert vm(pt) == pytest.approx(axial, rel=0.02)
    assert sigma(pt)[3] == pytest.approx(axial, rel=0.02)  # σ_yy, tension
    assert m.max_von_mises() >= vm(pt)
