"""Modal basis of the reduced model: frame conditions, exact normal modes, exact static shapes.

maxh=0.06 (1882 dofs) keeps the dense cross-check eigenproblem at a few seconds; the properties
tested are algebraic identities of the discrete operators and do not depend on the mesh size.
Measured 2026-12-15: frame rows on the shapes 1.9e-12, M-orthonormality 1.4e-15, K diagonal to
3.0e-15 of its max, K·(rigid rotation) 2.6e-16 of max|K|, dense rigid eigenvalue 4.0e-10 of the
first elastic one, frequencies equal to 1.9e-11, f1 947.88 Hz, reduced static deflection
2.4e-13 of the full one. All round-off: bounds ~3x (were 1e-9, 1e-10, 1e-8, 1e-12, 1e-6, 1e-8,
1e-8).
"""
import numpy as np
import pytest
import scipy.linalg as sla

from fmu_pendulum.body.geometry import make_mesh
from fmu_pendulum.body.operators import assemble
from pendulum_lab.statics import static_sag
from fmu_pendulum.body.corotation import perp
from fmu_pendulum.body.modes import compute_basis, frame_constraints
from fmu_pendulum.params import PendulumParams
from fmu_pendulum.reduced.model import ReducedPendulum


@pytest.fixture(scope="module")
def model():
    return ReducedPendulum(PendulumParams(maxh=0.06, gravity=True), n_modes=4)


def test_frame_conditions_and_orthonormality(model):
    Phi, ops = model.modes.Phi, model.ops
    C = frame_constraints(ops)
    # hinge rows and mean-axis row vanish on every shape (relative to the shape size)
    assert np.max(np.abs(C @ Phi)) / np.max(np.abs(ops.M @ Phi)) < 6e-12
    assert np.allclose(Phi.T @ (ops.M @ Phi), np.eye(model.m), rtol=0, atol=5e-15)
    Kr = Phi.T @ (ops.K @ Phi)
    assert np.allclose(Kr, np.diag(model.modes.omega2), rtol=0, atol=1e-14 * Kr.max())
    # rigid rotation is an exact zero-energy, constraint-compatible motion, so it is removed
    JX = perp(ops.X)
    assert np.max(np.abs(ops.K @ JX)) < 1e-15 * abs(ops.K).max()


def test_normal_modes_match_dense_constrained_eigenproblem(model):
    """Independent check of eigsh: dense eigenvalues of K on the null space of the hinge rows."""
    ops = model.ops
    Z = sla.null_space(ops.B)                 # hinge constraint only, rigid rotation left in
    K = Z.T @ (0.5 * (ops.K + ops.K.T)).toarray() @ Z
    M = Z.T @ ops.M.toarray() @ Z
    lam = sla.eigh(K, M, eigvals_only=True, subset_by_index=[0, 5])
    assert abs(lam[0]) < 1.2e-9 * lam[1]     # the rigid rotation
    f_dense = np.sqrt(lam[1:5]) / (2 * np.pi)
    # re-measured on the rod-width mesh and the stiffened 8-mode reduced model (issues 10, 11): 4.0e-10 (the ARPACK tolerance on the new basis)
    assert np.allclose(model.modes.frequencies, f_dense, rtol=1.2e-9, atol=0)
    assert 900 < model.modes.frequencies[0] < 1100   # ≈ 1 kHz, the estimate
    assert 945 < model.modes.frequencies[0] < 951    # measured 947.88 Hz on maxh 0.06


def test_static_shapes_make_quasi_static_response_exact(model):
    """The reduced static deflection under gravity equals the full linear static solve."""
    ops = model.ops
    q_static = model._Fm @ np.array([0.0, 1.0, 0.0, 0.0, 0.0]) / model.modes.omega2  # θ = 0
    u_red = model.modes.Phi @ q_static
    u_full = static_sag(ops).vec.FV().NumPy()
    assert np.max(np.abs(u_red - u_full)) < 7.5e-13 * np.max(np.abs(u_full))
    # and the sag is the physical one (≈ 2.5e-8 m where rod meets head)
    assert 1e-8 < np.max(np.abs(u_full)) < 1e-7


def test_dependent_loads_are_dropped():
    """A load already in the span adds no shape (no ill-conditioned duplicate columns)."""
    p = PendulumParams(maxh=0.06)
    ops = assemble(make_mesh(p), p)
    f = ops.M @ ops.X
    b1 = compute_basis(ops, 2, [f])
    b2 = compute_basis(ops, 2, [f, 2.0 * f])
    assert b1.Phi.shape[1] == b2.Phi.shape[1] == 3
