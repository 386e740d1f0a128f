"""Linear operators of the pendulum on the reference configuration, as SciPy matrices.

K (small-strain stiffness, thickness included), M (consistent mass ρh), the hinge constraint B
(mean displacement of the hinge edge, 2 rows) and the reference positions X, on the vector space
of the full model. Used for the static sag check and by reduced models that need the same mesh
and material.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from ngsolve import (BilinearForm, CF, GridFunction, InnerProduct, LinearForm, Sym, Grad,
                     VectorH1, ds, dx, x, y)

from .geometry import HINGE
from .material import NeoHookean
from .params import PendulumParams
from .quadrature import elastic_rules


def _csr(mat, n):
    rows, cols, vals = mat.COO()
    return sp.csr_matrix((np.asarray(vals), (np.asarray(rows), np.asarray(cols))), shape=(n, n))


@dataclass
class LinearOperators:
    V: object            # NGSolve VectorH1 space; dof layout [x-components | y-components]
    K: sp.csr_matrix     # stiffness [N/m]
    M: sp.csr_matrix     # mass [kg]
    B: np.ndarray        # (2, n) hinge constraint: B u = ∫_hinge u ds
    X: np.ndarray        # reference positions as coefficients
    f_grav: np.ndarray   # gravity load vector for g = p.g along −y [N]


def assemble(mesh, p: PendulumParams, energy_thickness: float | None = None) -> LinearOperators:
    """Assemble the operators; energy_thickness overrides the factor h on the strain energy
    (1.0 reproduces the tutorial's missing-thickness error)."""
    h_e = p.thickness if energy_thickness is None else energy_thickness
    mat = NeoHookean(p)
    V = VectorH1(mesh, order=int(p.order))
    u, w = V.TnT()
    k = BilinearForm(V, symmetric=False)
    k += h_e * InnerProduct(mat.hooke(Sym(Grad(u))), Sym(Grad(w))) \
        * dx(intrules=elastic_rules(mesh, p.order))
    k.Assemble()
    m = BilinearForm(V)
    m += p.rho_area * InnerProduct(u, w) * dx
    m.Assemble()
    B = np.zeros((2, V.ndof))
    for i in range(2):
        lf = LinearForm(V)
        lf += w[i] * ds(HINGE)
        lf.Assemble()
        B[i] = lf.vec.FV().NumPy()
    lf = LinearForm(V)
    lf += -p.rho_area * p.g * w[1] * dx
    lf.Assemble()
    gX = GridFunction(V)
    gX.Set(CF((x, y)))
    return LinearOperators(V, _csr(k.mat, V.ndof), _csr(m.mat, V.ndof), B,
                           gX.vec.FV().NumPy().copy(), lf.vec.FV().NumPy().copy())


def static_sag(ops: LinearOperators) -> GridFunction:
    """Small-strain static displacement hanging under gravity at θ = 0.

    The hinge fixes translation; the zero-energy rotation about the pivot is fixed by requiring
    zero best-fit rotation (Xᵀ J M u = 0), which the symmetric gravity load does not excite.
    """
    n = ops.V.ndof
    ns = n // 2
    JX = np.concatenate([-ops.X[ns:], ops.X[:ns]])
    rot = ops.M @ JX
    C = sp.csr_matrix(np.vstack([ops.B, rot / np.linalg.norm(rot) * np.linalg.norm(ops.B[0])]))
    scale = abs(ops.K).max()
    A = sp.bmat([[ops.K, scale * C.T], [scale * C, None]], format="csc")
    rhs = np.concatenate([ops.f_grav, np.zeros(C.shape[0])])
    sol = spla.spsolve(A, rhs)
    g = GridFunction(ops.V)
    g.vec.FV().NumPy()[:] = sol[:n]
    return g


def bar_estimate(p: PendulumParams, total_mass: float) -> float:
    """1D bar estimate of the static sag where the rod meets the head [m]:
    δ = g/(E w h) (m_head L + ρ h w L²/2), w the rod width, L = l_center − r_head."""
    w = 2 * p.r_rod
    L = p.l_center - p.r_head
    m_head = total_mass - p.rho_area * w * L
    return p.g / (p.E * w * p.thickness) * (m_head * L + p.rho_area * w * L * L / 2)
