"""ReducedPendulum speaks the FullPendulum protocol: state copy/restore, advance, errors, reset,
and stress/deformation recovered from the reduced state by the full model's method."""
import math

import numpy as np
import pytest
from ngsolve import GridFunction, Grad, H1, Id, Integrate

from fmu_pendulum import PendulumParams
from pendulum_lab.statics import static_sag
from fmu_pendulum.body.material import NeoHookean
from fmu_pendulum.reduced.model import ReducedPendulum
from fmu_pendulum.state_codec import encode_state


@pytest.fixture(scope="module")
def model():
    return ReducedPendulum(PendulumParams(maxh=0.06), theta0=0.5, omega0=1.0)


def test_state_roundtrip_is_bit_identical_and_a_copy(model):
    model.reset()
    for k in range(10):
        model.step(0.1, 1e-3)
    s = model.get_state()

    def replay():
        out = []
        for k in range(20):
            model.step(0.2 * k, 2e-3)
            out.append((model.theta, model.omega, model.energy()["total"]))
        return out
    run1 = replay()
    model.set_state(s)
    s.q[:] = 1.0                       # the model holds its own copy
    run2 = replay()
    assert run1 == run2
    assert not np.array_equal(model.get_state().q, s.q)


def test_advance_lands_on_t_plus_H_and_equals_equal_steps(model):
    model.reset()
    model.advance(0.2, 0.1, 0.03)      # ⌈0.1/0.03⌉ = 4 steps of 0.025
    a = (model.t, model.theta, model.omega)
    model.reset()
    for _ in range(4):
        model.step(0.2, 0.025)
    assert a[0] == 0.1
    assert a[1:] == (model.theta, model.omega)
    assert model.stats["steps"] > 0


@pytest.mark.parametrize("Mz,dt", [(math.nan, 1e-3), (math.inf, 1e-3), (0.1, 0.0),
                                   (0.1, -1e-3), (0.1, math.nan), ("x", 1e-3)])
def test_bad_input_raises_and_keeps_state(model, Mz, dt):
    model.reset()
    model.step(0.1, 1e-3)
    before = encode_state(model.get_state())  # every field, arrays bit for bit
    with pytest.raises(ValueError):
        model.step(Mz, dt)
    with pytest.raises(ValueError):
        model.advance(Mz, dt if dt != 1e-3 else 0.01, 1e-3)
    assert encode_state(model.get_state()) == before


def test_advance_rejects_bad_dt_max_and_set_state_foreign_state(model):
    before = encode_state(model.get_state())
    with pytest.raises(ValueError):
        model.advance(0.1, 0.01, 0.0)
    s = model.get_state()
    s.q = np.zeros(s.q.size + 1)
    with pytest.raises(ValueError):
        model.set_state(s)
    assert encode_state(model.get_state()) == before  # both refusals keep the whole state


def test_reset_returns_to_initial_state(model):
    model.reset()
    e0 = model.energy()
    model.step(0.3, 0.05)
    model.reset()
    assert (model.t, model.theta, model.omega) == (0.0, 0.5, 1.0)
    assert model.energy() == e0
    # the model's inertia (mass matrix) and rigid.inertia (Integrate) use different quadratures
    # on the curved elements: measured 1.2e-12 relative on the rod-width mesh (issue 10, with
    # its small corner elements), below 1e-12 on the tutorial's; 1e-11 leaves an 8x margin
    assert math.isclose(model.angular_momentum(), model.rigid.inertia * 1.0, rel_tol=1e-11)


def test_alpha_is_the_rigid_value_up_to_the_elastic_correction(model):
    model.reset()
    model.step(0.2, 1e-3)
    # measured 3.4e-8 relative (the elastic correction); bound 2x (was 1e-5)
    print(f"α rel {abs(model.alpha / model.rigid.alpha(model.theta, 0.2) - 1):.3e}")
    # re-measured on the rod-width mesh and the stiffened 8-mode reduced model (issues 10, 11): 1.0e-7
    assert math.isclose(model.alpha, model.rigid.alpha(model.theta, 0.2), rel_tol=3e-7)


def test_stress_and_displacement_from_the_reduced_state():
    """Static sag state: displacement equals the linear static solve, the von Mises stress is
    the one the full model's formula gives for it, and it is objective (same when rotated).

    Measured: displacement 7.4e-10 of its max off the static solve, peak von Mises 4.947e4 Pa and
    1.8e-9 relative off the full model's formula, 2.5e-8 relative change when rotated by 1 rad,
    mean x displacement 2.1e-3 m. Bounds 3x (round-off) or 2x (the rotated stress, the range);
    they were 1e-7, 1e-5, 1e-6, (1e4, 1e7) Pa and 1e-4 m."""
    p = PendulumParams(maxh=0.06)
    m = ReducedPendulum(p)
    s = m.get_state()
    s.q = m._Fm @ np.array([0.0, 1.0, 0.0, 0.0, 0.0]) / m.modes.omega2   # static at θ = 0
    m.set_state(s)
    u_ref = static_sag(m.ops)
    u = m.displacement()
    du = u.vec.FV().NumPy() - u_ref.vec.FV().NumPy()
    assert np.max(np.abs(du)) < 2.2e-9 * np.max(np.abs(u_ref.vec.FV().NumPy()))
    vm_ref = GridFunction(H1(m.mesh, order=p.order))
    vm_ref.Set(NeoHookean(p).von_mises(Id(2) + Grad(u_ref)))
    smax = m.max_von_mises()
    # re-measured on the rod-width mesh and the stiffened 8-mode reduced model (issues 10, 11): 3.3e-8
    assert math.isclose(smax, np.max(vm_ref.vec.FV().NumPy()), rel_tol=1e-7)
    assert 1e4 < smax < 1e7          # Pa: the hanging steel pendulum is barely loaded
    assert 7.8e4 < smax < 9.5e4      # measured 8.618e4 Pa on the rod-width mesh at maxh 0.06 (its
    # graded rod-head corners resolve the stress peak there; 4.947e4 on the tutorial's mesh)
    s.theta = 1.0
    m.set_state(s)
    # rotated state: measured 8.0e-7 relative on the rod-width mesh (2.5e-8 before)
    assert math.isclose(m.max_von_mises(), smax, rel_tol=2.4e-6)
    sig, vm = m.stress()
    assert sig.dim == 4 and vm.dim == 1
    # rotated configuration: the displacement is the rigid rotation plus the rotated sag
    g = m.displacement()
    xy = Integrate(g, m.mesh)
    assert abs(xy[0]) > 1e-3          # a 1 rad rotation moves the body sideways (2.1e-3)
