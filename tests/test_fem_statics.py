"""Issue 2, acceptance 5 (first part): the strain energy carries the thickness factor h.

Hanging at rest under gravity, the vertical displacement where the rod meets the head (y = −0.18)
must match the 1D bar estimate δ = g/(E w h)(m_head L + ρ h w L²/2) ≈ 2.45e-8 m within 10 %
(measured: −2.423e-8 m, 1 % off). Without h on the energy (the tutorial's form) the structure is
1/h = 100 times too stiff.
"""
import numpy as np
import pytest

from fmu_pendulum import FEMPendulum, PendulumParams
from fmu_pendulum import linear

P = PendulumParams()
POINT = (0.0, -(P.l_center - P.r_head))


@pytest.fixture(scope="module")
def model():
    return FEMPendulum(P)


def test_static_sag_matches_bar_estimate(model):
    ops = linear.assemble(model.mesh, P)
    sag = linear.static_sag(ops)(model.mesh(*POINT))[1]
    est = linear.bar_estimate(P, model.rigid.mass)
    assert 2e-8 < est < 3e-8
    assert sag < 0
    assert abs(-sag - est) / est < 0.10

    no_h = linear.static_sag(linear.assemble(model.mesh, P, energy_thickness=1.0))
    sag_tutorial = no_h(model.mesh(*POINT))[1]
    assert sag / sag_tutorial == pytest.approx(1.0 / P.thickness, rel=1e-6)


def test_dynamic_model_internal_force_carries_thickness(model):
    """The integrator's own elastic force equals h·K·u for a small displacement."""
    ops = linear.assemble(model.mesh, P)
    u = linear.static_sag(ops).vec.FV().NumPy().copy()
    nV = model.nV
    model._u_old[:] = 0.0
    model._u[:] = 0.0
    model._u[:nV] = u
    model._u_old[:nV] = u
    r = model._tmp
    model._a_int.Apply(model.gf.vec, r)
    f = r.FV().NumPy()[:nV]
    ku = ops.K @ u
    # relative difference is the Neo-Hookean nonlinearity at strain ~1e-7
    assert np.linalg.norm(f - ku) <= 1e-5 * np.linalg.norm(ku)
