"""Elastic shape functions of the floating-frame reduced model, computed once from the NGSolve matrices.

The body frame is the *mean-axis* frame of the pinned pendulum: the elastic displacement u_e of
the body frame satisfies

    B u_e = 0          (hinge: zero mean displacement of the hinge edge, as in the full model)
    sᵀ u_e = 0,  s = M J X   (no linearized angular momentum about the pivot: Tisserand condition)

so the frame angle θ is exactly the full model's best-fit rotation proxy (uniform density makes
the proxy's area weights mass weights) and the rigid/elastic mass coupling vanishes at q = 0.
Both rows together are the constraint matrix C (3 × n).

Basis (Craig–Bampton in spirit, for a pinned body): the lowest normal modes of (K, M) on
{C u = 0} -- the free-hinge modes with the rigid rotation removed -- plus static correction modes
with inertia relief, u = K⁺ (f − s α) on {C u = 0}, one per body-frame load that the dynamics
applies (drive-torque traction, the two body-frame gravity components, the centrifugal field,
and for a fixed-direction drive the rotated traction). The static modes make the quasi-static
response to those loads exact within the linear FE model; a Rayleigh–Ritz step on the joint
span makes the basis M-orthonormal and K-diagonal, so the reduced equations are decoupled
oscillators ΦᵀMΦ = I, ΦᵀKΦ = diag(Ω²) and the normal modes stay exact eigenvectors.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .corotation import perp
from .damping import stiffness_factor
from .operators import LinearOperators

_DEPENDENT = 1e-8  # relative M-norm left after projection below which a vector is in the span


@dataclass(frozen=True)
class ModalBasis:
    """Body-frame shapes of the reduced model: Phi (n, m) M-orthonormal, dof layout [x | y]; omega2
    (m,) Ω² [rad²/s²], ascending within each block; the first n_normal columns are exact normal
    modes with frequencies (n_normal,) [Hz]."""
    Phi: np.ndarray          # (n, m) body-frame shapes, M-orthonormal, dof layout [x | y]
    omega2: np.ndarray       # (m,) Ω² [rad²/s²], ascending within each block
    n_normal: int            # the first n_normal columns are exact normal modes
    frequencies: np.ndarray  # (n_normal,) natural frequencies of the normal modes [Hz]


def frame_constraints(ops: LinearOperators) -> np.ndarray:
    """C (3, n): hinge rows B and the mean-axis row s = M J X."""
    return np.vstack([ops.B, ops.M @ perp(ops.X)])


class ConstrainedSolver:
    """Solves K u + Cᵀ μ = f, C u = 0 (C = [B; s], `frame_constraints`) with one sparse LU.

    The mean-axis row s = M J X is dense, and a dense row in a sparse LU fills the factor (12 s
    for 22k dofs). It is not needed in the factorization: on {B u = 0} the only null vector of
    K is the rigid rotation r = J X (B r = 0), so μ_s = rᵀf / rᵀs makes the right-hand side
    compatible, the rotation is fixed during the solve by one sparse row e (a single dof,
    rᵀe ≠ 0; its multiplier is then zero) and the result is projected onto sᵀu = 0 along r.
    The hinge rows B are sparse (the hinge edge only). Rows scaled to the stiffness size."""

    def __init__(self, ops: LinearOperators, C: np.ndarray):
        self.n = n = ops.K.shape[0]
        self.r = perp(ops.X)                       # rigid rotation about the pivot, K r = 0
        self.s = C[2]
        kappa = abs(ops.K).max()
        B = C[:2] / np.linalg.norm(C[:2], axis=1)[:, None]
        j = int(np.argmax(np.abs(self.r)))         # the dof that moves most under rotation
        rows = sp.vstack([sp.csr_matrix(kappa * B),
                          sp.csr_matrix(([kappa], ([0], [j])), shape=(1, n))])
        K = 0.5 * (ops.K + ops.K.T)  # assembled as non-symmetric form; symmetric up to round-off
        self.lu = spla.splu(sp.bmat([[K, rows.T], [rows, None]], format="csc"))
        self.nc = rows.shape[0]
        self._rs = float(self.r @ self.s)

    def solve(self, f: np.ndarray) -> np.ndarray:
        """u (n, k) with K u + Cᵀμ = f, C u = 0 for the loads f (n,) or (n, k) [m]."""
        f = np.atleast_2d(f.T).T
        g = f - np.outer(self.s, (self.r @ f) / self._rs)      # inertia relief s μ_s
        rhs = np.vstack([g, np.zeros((self.nc, f.shape[1]))])
        u = self.lu.solve(rhs)[: self.n]
        return u - np.outer(self.r, (self.s @ u) / self._rs)


def compute_basis(ops: LinearOperators, n_modes: int, loads: list[np.ndarray],
                  solver: "ConstrainedSolver | None" = None) -> ModalBasis:
    """Normal modes (eigsh, shift-invert at σ = 0 on the constrained space) plus static modes.

    loads: body-frame load vectors (n,), each contributes at most one static correction shape.
    """
    if n_modes < 0:
        raise ValueError(f"n_modes must be >= 0, got {n_modes!r}")
    solver = solver or ConstrainedSolver(ops, frame_constraints(ops))
    M = ops.M
    n = M.shape[0]
    blocks = []
    lam = np.zeros(0)
    if n_modes > 0:
        # K is positive definite on {C u = 0}; the constrained inverse is the shift-invert operator
        OPinv = spla.LinearOperator((n, n), matvec=lambda y: solver.solve(y)[:, 0], dtype=float)
        K = 0.5 * (ops.K + ops.K.T)
        # a fixed start vector: ARPACK's default is random, which makes the basis (and so a
        # serialized reduced state) differ between two builds of the same model
        v0 = np.random.default_rng(0).standard_normal(n)
        lam, V = spla.eigsh(K, k=n_modes, M=M, sigma=0.0, OPinv=OPinv, which="LM", tol=1e-12,
                            v0=v0, ncv=min(n - 1, max(2 * n_modes + 1, 24)))
        order = np.argsort(lam)
        lam, V = lam[order], V[:, order]
        V = V / np.sqrt(np.einsum("ij,ij->j", V, M @ V))
        blocks.append(V)
    Phi_n = blocks[0] if blocks else np.zeros((n, 0))
    # static correction shapes with inertia relief, M-orthogonalized against the normal modes
    S = solver.solve(np.column_stack(loads)) if loads else np.zeros((n, 0))
    S = _m_orthonormalize(M, Phi_n, S)
    # Rayleigh–Ritz on the static block: it is K-orthogonal to the exact normal modes already
    if S.shape[1]:
        Ks = S.T @ (ops.K @ S)
        w2, Y = sla.eigh(0.5 * (Ks + Ks.T))
        S = S @ Y
    else:
        w2 = np.zeros(0)
    Phi = _fix_signs(np.column_stack([Phi_n, S]))
    omega2 = np.concatenate([lam, w2])
    return ModalBasis(Phi=Phi, omega2=omega2, n_normal=Phi_n.shape[1],
                      frequencies=np.sqrt(lam) / (2 * np.pi))


def _fix_signs(Phi: np.ndarray) -> np.ndarray:
    """Each shape scaled by ±1 so that its largest entry is positive (a sign convention makes
    the basis, and the modal coordinates, reproducible)."""
    if Phi.shape[1] == 0:
        return Phi
    idx = np.argmax(np.abs(Phi), axis=0)
    return Phi * np.sign(Phi[idx, np.arange(Phi.shape[1])])


def _m_orthonormalize(M, Q: np.ndarray, S: np.ndarray) -> np.ndarray:
    """Columns of S made M-orthonormal to Q and to each other (modified Gram–Schmidt, twice:
    the static shapes are nearly parallel to the low modes, a Gram-matrix approach loses half
    the digits); columns already in the span are dropped."""
    basis = [(Q[:, j], M @ Q[:, j]) for j in range(Q.shape[1])]
    out = []
    for j in range(S.shape[1]):
        s = S[:, j] / np.sqrt(float(S[:, j] @ (M @ S[:, j])))
        for _ in range(2):
            for b, Mb in basis + out:
                s = s - float(Mb @ s) * b
        Ms = M @ s
        nrm = np.sqrt(float(s @ Ms))
        if nrm > _DEPENDENT:
            out.append((s / nrm, Ms / nrm))
    return np.column_stack([b for b, _ in out]) if out else np.zeros((S.shape[0], 0))


@dataclass(frozen=True)
class ModalProperties:
    """What a rigid + one-mode (two-mass) controller model needs of the elastic body.

    With the mean-axis frame the first mode q obeys q̈ + Ω₁² q = b₁ Mz and moves the tip by
    c₁ q, so the tip deflection δ obeys δ̈ + Ω₁² δ = Ω₁² κ Mz with κ = c₁ b₁ / Ω₁².
    """
    f1: float              # first elastic frequency of the pinned body [Hz] (inf: rigid)
    tip_compliance: float  # κ: quasi-static tip deflection of mode 1 per hinge torque [m/(N m)]
    damping_beta: float = 0.0  # β of the stiffness-proportional damping [s] (`body.damping`)


def modal_properties(ops: LinearOperators, basis: ModalBasis | None = None,
                     damping_ratio: float = 0.0) -> ModalProperties:
    """f1, κ and the damping factor β from the first normal mode of `basis`.

    Parameters
    ----------
    ops : LinearOperators
        The body's operators.
    basis : ModalBasis, optional
        A basis whose first column is the first normal mode (computed here if not given).
    damping_ratio : float
        ζ₁ of the first mode [-] (`body.damping`).

    Returns
    -------
    ModalProperties
    """
    if basis is None or basis.n_normal < 1:
        basis = compute_basis(ops, 1, [])
    phi, w2 = basis.Phi[:, 0], float(basis.omega2[0])
    b1 = float(phi @ ops.f_torque)
    c1 = ops.tip_deflection(phi)
    f1 = float(basis.frequencies[0])
    return ModalProperties(f1=f1, tip_compliance=c1 * b1 / w2,
                           damping_beta=stiffness_factor(damping_ratio, f1))
