"""Static checks of the linear operators: the hanging sag and its 1D bar estimate."""
from __future__ import annotations

import dataclasses

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from ngsolve import GridFunction

from fmu_pendulum.body.corotation import perp
from fmu_pendulum.body.operators import LinearOperators
from fmu_pendulum.params import PendulumParams


def static_sag(ops: LinearOperators) -> GridFunction:
    """Small-strain static displacement hanging under gravity at θ = 0 [m].

    The hinge fixes translation; the zero-energy rotation about the pivot is fixed by requiring
    zero best-fit rotation (Xᵀ J M u = 0), which the symmetric gravity load does not excite.
    """
    n = ops.V.ndof
    rot = ops.M @ perp(ops.X)
    C = sp.csr_matrix(np.vstack([ops.B, rot / np.linalg.norm(rot) * np.linalg.norm(ops.B[0])]))
    scale = abs(ops.K).max()
    A = sp.bmat([[ops.K, scale * C.T], [scale * C, None]], format="csc")
    rhs = np.concatenate([ops.f_grav, np.zeros(C.shape[0])])
    sol = spla.spsolve(A, rhs)
    g = GridFunction(ops.V)
    g.vec.FV().NumPy()[:] = sol[:n]
    return g


def without_thickness(ops: LinearOperators, p: PendulumParams) -> LinearOperators:
    """The operators with the tutorial's strain energy, which lacks the thickness factor h: the
    stiffness K/h (K is linear in h), mass and loads unchanged."""
    return dataclasses.replace(ops, K=ops.K / p.thickness)


def bar_estimate(p: PendulumParams, total_mass: float) -> float:
    """1D bar estimate of the static sag where the rod meets the head [m]:
    δ = g/(E w h) (m_head L + ρ h w L²/2), w the rod width, L = l_center − r_head."""
    w = 2 * p.r_rod
    L = p.l_center - p.r_head
    m_head = total_mass - p.rho_area * w * L
    return p.g / (p.E * w * p.thickness) * (m_head * L + p.rho_area * w * L * L / 2)
