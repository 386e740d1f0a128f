"""Issue 2, acceptance 5 (first part): the strain energy carries the thickness factor h.

Hanging at rest under gravity, the vertical displacement where the rod meets the head (y = −0.18)
must match the 1D bar estimate δ = g/(E w h)(m_head L + ρ h w L²/2) ≈ 2.45e-8 m within 10 %
(measured: −2.423e-8 m, 1 % off). Without h on the energy (the tutorial's form) the structure is
1/h = 100 times too stiff.
Measured 2026-12-15: sag 1.05 % off the bar estimate (bound 2 %, ~2x; the issue asks 10 %), the
no-h ratio 1/h to 3.1e-14 (bound 1e-13, 3x round-off; was 1e-6), the elastic force h·K·u to
6.7e-7 (bound 1.4e-6, 2x, deterministic nonlinearity; was 1e-5), the vectorized force equals the
NGSolve form to 1.1e-11 (bound 3.5e-11, round-off; was 1e-10).
"""
import numpy as np
import pytest

from fmu_pendulum import FullPendulum, PendulumParams
from fmu_pendulum.body import operators as linear
from fmu_pendulum.body.corotation import rotate_by
from pendulum_lab import statics

P = PendulumParams()
POINT = (0.0, -(P.l_center - P.r_head))


@pytest.fixture(scope="module")
def model():
    return FullPendulum(P)


def test_static_sag_matches_bar_estimate(model):
    ops = linear.assemble(model.mesh, P)
    sag = statics.static_sag(ops)(model.mesh(*POINT))[1]
    est = statics.bar_estimate(P, model.rigid.mass)
    assert 2e-8 < est < 3e-8
    assert sag < 0
    print(f"sag {sag:.4e}, estimate {est:.4e}, rel {abs(-sag - est) / est:.3e}")
    assert abs(-sag - est) / est < 0.10
    assert abs(-sag - est) / est < 0.02

    no_h = statics.static_sag(statics.without_thickness(linear.assemble(model.mesh, P), P))
    sag_tutorial = no_h(model.mesh(*POINT))[1]
    assert sag / sag_tutorial == pytest.approx(1.0 / P.thickness, rel=1e-13)


def test_dynamic_model_internal_force_carries_thickness(model):
    """The integrator's own elastic force equals h·K·u for a small displacement."""
    ops = linear.assemble(model.mesh, P)
    u = statics.static_sag(ops).vec.FV().NumPy().copy()
    model.elastic.begin_step(u)
    f = model.elastic.force(u)
    ku = ops.K @ u
    # relative difference is the Neo-Hookean nonlinearity at strain ~1e-7
    print(f"|f − h K u| / |h K u| {np.linalg.norm(f - ku) / np.linalg.norm(ku):.3e}")
    assert np.linalg.norm(f - ku) <= 1.4e-6 * np.linalg.norm(ku)


def test_vectorized_force_equals_ngsolve_form(model):
    """The residual's vectorized Neo-Hookean force is the NGSolve form of the same law, F_mid
    S(C_avg), with the discrete-gradient correction off (its threshold above every |ΔC|²: the
    random field below has |ΔC| up to ~1e-3, where the correction is on and moves the force by
    2.5e-4 relative; test_fem_discrete_gradient.py checks the correction)."""
    from ngsolve import BilinearForm, Grad, GridFunction, Id, InnerProduct, dx
    from fmu_pendulum.full.elastic import ElasticForce

    force = ElasticForce(model.mesh, model.V, model.material, P.order, P.thickness,
                         dc2_min=np.inf)
    V = model.V
    rng = np.random.default_rng(1)
    X = model.ops.X
    rot = rotate_by(X, 2.0) - X
    u_old = rot + 1e-6 * rng.standard_normal(model.nV)
    u_new = rot + 1e-6 * rng.standard_normal(model.nV)
    force.begin_step(u_old)
    f = force.force(u_new)

    g_old, g_new = GridFunction(V), GridFunction(V)
    g_old.vec.FV().NumPy()[:] = u_old
    u, w = V.TnT()
    F1, F0 = Id(2) + Grad(u), Id(2) + Grad(g_old)
    Pcf = (Id(2) + 0.5 * (Grad(u) + Grad(g_old))) * model.material.pk2(
        0.5 * (F1.trans * F1 + F0.trans * F0))
    a = BilinearForm(V, nonassemble=True)
    a += P.thickness * InnerProduct(Pcf, Grad(w)) * dx(intrules=model.elastic.rules)
    g_new.vec.FV().NumPy()[:] = u_new
    r = g_new.vec.CreateVector()
    a.Apply(g_new.vec, r)
    ref = r.FV().NumPy()
    print(f"|f − NGSolve| / |NGSolve| {np.linalg.norm(f - ref) / np.linalg.norm(ref):.3e}")
    assert np.linalg.norm(f - ref) <= 3.5e-11 * np.linalg.norm(ref)
