"""Eigenbases of the pre-stressed modal stiffness K(θ, ω²), shared by the cells of a (θ, ω²) grid.

The elastic sub-flow of the reduced model (`flows`) propagates q̈ + K q = f exactly in an
eigenbasis of

    K(θ, ω²) = diag(Ω²) + ω² (K_c − I) + sin θ K_x + cos θ K_y          (`model` docstring).

An orthonormal eigenbasis V_g of K at a grid point (θ_g, ω²_g) serves the cell around it. In that
basis V_gᵀ K V_g = diag(λ̃) + E: λ̃ are the Rayleigh quotients, affine in (ω², sin θ, cos θ) with
coefficients fixed per cell, and E is the off-diagonal rest. The step propagates
K̃ = V_g diag(λ̃) V_gᵀ exactly and neglects E, bounded at each half step by

    ‖E‖₂ ≤ b = r_g + n_c |ω² − ω²_g| + n_x |sin θ − sin θ_g| + n_y |cos θ − cos θ_g|,

with n_i = ‖offdiag(V_gᵀ K_i V_g)‖_F (ω² I is diagonal in every basis) and r_g the eigensolver's
off-diagonal residual at the grid point. With δ the smallest gap between the λ̃ (the gap at the
grid point less the bounded drift of λ̃ across the cell), K and K̃ have eigenvalues that differ
by at most b (Weyl) and, being Rayleigh quotients, by at most b²/(δ − 2b) (Kato–Temple), and
eigenvectors at an angle of at most b/(δ − 2b) (Davis–Kahan sin Θ). A cell is used where

    b ≤ TOLERANCE (δ − 2b):

the modal response is then off by at most a relative TOLERANCE·max(1, δ/λ₁) (the static
deflection by b/λ₁, the vibration by the eigenvectors' angle: an amplitude error that does not
grow, the neglected E couples modes off resonance) and the frequencies by a relative
TOLERANCE²·δ/λ₁ (a phase drift). Elsewhere the exact eigenbasis of K(θ, ω²) is computed for that
half step. The grid is sized from the norms at θ = 0, ω = 0 so that the bound holds across a cell
with a margin; on a body whose cells would be smaller than 2π/MAX_ANGLE_CELLS (soft bodies: the
preload stiffening is large against the gaps of Ω²) every half step computes the exact basis.

Each cell is a pure function of its grid point, so what the cache holds never changes a result.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dsyevd

# the relative modal error allowed of a shared eigenbasis (module docstring): on the steel default
# the tip deflection then stays within 1e-3 of its peak of the exact basis per half step
# (benchmarks/results/reduced_step_cost.md)
TOLERANCE = 1e-4
MAX_ANGLE_CELLS = 256   # finer grids in θ are not cached: the exact basis every half step
MAX_CACHED = 256        # cells kept (any beyond are dropped oldest first)


@dataclass(frozen=True)
class EigenCell:
    """An eigenbasis V of K at a reference point and every product of it a step needs.

    Attributes
    ----------
    V, VT : ndarray, shape (m, m)
        Orthonormal eigenbasis, columns sorted by eigenvalue, and its transpose (contiguous).
    LF : ndarray, shape (2m, 6 + m)
        λ̃ (first m rows) and the modal force Vᵀ(F + 2ωGq̇) (last m rows) as linear maps of
        (1, ω², sin θ, cos θ, Mz_c, Mz_s, 2ω u) (`model`: F = Fm (sin θ, cos θ, Mz_c, Mz_s, ω²);
        u = Vᵀq̇).
    G : ndarray, shape (m, m)
        Vᵀ G V, the gyroscopic coupling in this basis.
    B : ndarray, shape (5m + 5, m)
        Stacked [Vᵀ G V; Vᵀ(I − K_c)V; Vᵀ K_x V; Vᵀ K_y V; (VᵀGV)ᵀ(VᵀGV); lin V]: one product
        with the coordinates x gives Gx, the quadratic forms (xᵀ(I − K_c)x, xᵀK_x x, xᵀK_y x,
        |Gx|²) by a second and lin q = (a·q, c_x·q, c_y·q, t_q·q, j_q·q).
    damping : ndarray, shape (m,), or None
        The modal damping β (Vᵀ diag(Ω²) V)ᵢᵢ [1/s]; None when undamped.
    ref : tuple of float
        (ω²_g, sin θ_g, cos θ_g) of the reference point.
    bound : tuple of float
        (r_g, n_c, n_x, n_y, d_c, d_x, d_y, δ_g): residual, off-diagonal norms, the spread
        (max − min) of the coefficients of ω², sin θ, cos θ in λ̃ (how fast two λ̃ can approach),
        smallest gap at the reference point; None for an exact cell (used at its point only).
    """
    V: np.ndarray
    VT: np.ndarray
    LF: np.ndarray
    G: np.ndarray
    B: np.ndarray
    damping: np.ndarray | None
    ref: tuple
    bound: tuple

    def admission(self, tolerance: float) -> tuple:
        """(A_ω², A_s, A_c, R): the cell admits (ω², sin θ, cos θ) where
        A_ω² |ω² − ω²_g| + A_s |sin θ − sin θ_g| + A_c |cos θ − cos θ_g| ≤ R, which is
        b ≤ tolerance (δ − 2b) with δ the gap at the reference point less twice the drift of the
        λ̃ (module docstring), rearranged."""
        r, nc, nx, ny, dc, dx, dy, gap = self.bound
        k = 1.0 + 2.0 * tolerance
        return (k * nc + 2.0 * tolerance * dc, k * nx + 2.0 * tolerance * dx,
                k * ny + 2.0 * tolerance * dy, tolerance * gap - k * r)


class BasisCache:
    """The eigenbases of K(θ, ω²) of one reduced model (module docstring).

    Parameters
    ----------
    Om2 : ndarray, shape (m,)
        Squared unstressed frequencies Ω² [1/s²].
    Kc, Kx, Ky : ndarray, shape (m, m)
        Preload stiffness per ω², sin θ and cos θ (`stiffening`).
    G : ndarray, shape (m, m)
        Gyroscopic coupling ΦᵀJᵀMΦ.
    Fm : ndarray, shape (m, 5)
        Body-frame modal force per (sin θ, cos θ, Mz_c, Mz_s, ω²).
    lin : ndarray, shape (5, m)
        The rows a, c_x, c_y, t_q, j_q of the linear products.
    beta : float
        Kelvin–Voigt factor [s] (0: undamped).
    tolerance : float
        The bound of the neglected coupling (`TOLERANCE`).
    """

    def __init__(self, Om2, Kc, Kx, Ky, G, Fm, lin, beta: float = 0.0,
                 tolerance: float = TOLERANCE):
        self.m = m = Om2.size
        self._mats = np.stack([np.diag(Om2), Kc, Kx, Ky, G])
        # K per (1, ω², sin θ, cos θ), flattened for one product
        self._K = np.stack([np.diag(Om2), Kc - np.eye(m), Kx, Ky]).reshape(4, m * m)
        self._Fm = Fm[:, [4, 0, 1, 2, 3]]     # per (ω², sin θ, cos θ, Mz_c, Mz_s): ℓ's order
        self._lin, self._beta, self._eye = lin, beta, np.eye(m)
        self._off = 1.0 - self._eye           # zeroes a diagonal
        self.tolerance = tolerance
        self._cells: dict = {}
        self.builds = 0       # eigenbases computed (a work counter)
        self._size_grid()

    def _size_grid(self):
        """Grid steps in θ and ω² from the norms at θ = 0, ω = 0 (module docstring): each of the
        two terms of b reaches a quarter of TOLERANCE·δ at a cell's edge."""
        r, nc, nx, ny, dc, dx, dy, gap = self._build(0.0, 0.0, 1.0, exact=False).bound
        budget = 0.25 * self.tolerance * gap
        n_theta = 1 if nx + ny == 0.0 else math.ceil(2.0 * math.pi * (nx + ny) / (2.0 * budget))
        self.cached = gap > 0.0 and n_theta <= MAX_ANGLE_CELLS
        self.n_theta = max(1, n_theta) if self.cached else 0
        self.d_theta = 2.0 * math.pi / self.n_theta if self.cached else 0.0
        self.d_om2 = 2.0 * budget / nc if nc > 0.0 else math.inf

    def _build(self, om2: float, s: float, c: float, exact: bool = True) -> EigenCell:
        """The cell of the eigenbasis of K at (ω², sin θ, cos θ): exact (λ̃ = its eigenvalues,
        no bound) or a grid cell (λ̃ affine in ω², sin θ, cos θ, with its bound)."""
        self.builds += 1
        m = self.m
        K = np.dot(np.array((1.0, om2, s, c)), self._K).reshape(m, m)
        lam, V, info = dsyevd(K)    # LAPACK's, as numpy.linalg.eigh, without its overhead
        if info != 0:
            raise np.linalg.LinAlgError(f"dsyevd failed (info {info}) at ω² = {om2!r}")
        P = V.T @ self._mats @ V                      # (5, m, m): Ω², K_c, K_x, K_y, G
        LF = np.zeros((2 * m, 6 + m))
        LF[m:, 1:6], LF[m:, 6:] = V.T @ self._Fm, P[4]
        dia = np.diagonal(P[:4], axis1=1, axis2=2)    # (4, m)
        if exact:
            LF[:m, 0], bound = lam, None
        else:
            LF[:m, :4] = dia.T
            LF[:m, 1] -= 1.0
            bound = self._bound(V, K, P, dia, lam)
        B = np.empty((5 * m + 5, m))
        B[:m], B[m:2 * m], B[2 * m:4 * m] = P[4], self._eye - P[1], P[2:4].reshape(2 * m, m)
        B[4 * m:5 * m], B[5 * m:] = P[4].T @ P[4], self._lin @ V
        damping = self._beta * dia[0] if self._beta else None
        return EigenCell(V, np.ascontiguousarray(V.T), LF, P[4], B, damping, (om2, s, c), bound)

    def _bound(self, V, K, P, dia, lam) -> tuple:
        """`EigenCell.bound` of a grid cell: the off-diagonal Frobenius norms of VᵀKV (the
        eigensolver's residual) and of K_c, K_x, K_y in the basis, the spreads of their
        diagonals, the smallest gap of the eigenvalues."""
        off = np.concatenate([(V.T @ K @ V)[None], P[1:4]]) * self._off
        norms = np.sqrt(np.einsum("kij,kij->k", off, off))
        gap = float(np.min(np.diff(lam))) if self.m > 1 else math.inf
        return (*norms.tolist(), *np.ptp(dia[1:4], axis=1).tolist(), gap)

    def exact(self, th: float, om2: float) -> EigenCell:
        """The cell of the exact eigenbasis of K(θ, ω²) (not cached)."""
        return self._build(om2, math.sin(th), math.cos(th))

    def cell(self, th: float, s: float, c: float, om2: float) -> EigenCell:
        """The cell for K(θ, ω²) (s, c = sin θ, cos θ): the grid's where it admits the point,
        else the exact eigenbasis."""
        if self.cached:
            k = round(th / self.d_theta) % self.n_theta, round(om2 / self.d_om2)
            entry = self._cells.get(k)
            if entry is None:
                entry = self._grid_cell(k)
            cell, o, sg, cg, a0, a1, a2, R = entry
            if a0 * abs(om2 - o) + a1 * abs(s - sg) + a2 * abs(c - cg) <= R:
                return cell
        return self._build(om2, s, c)

    def _grid_cell(self, k: tuple) -> tuple:
        """(cell, *its reference point, *its admission) of the grid point k = (i_θ, i_ω²)."""
        if len(self._cells) >= MAX_CACHED:
            self._cells.pop(next(iter(self._cells)))
        th_g, om2_g = k[0] * self.d_theta, k[1] * self.d_om2 if k[1] else 0.0
        cell = self._build(om2_g, math.sin(th_g), math.cos(th_g), exact=False)
        self._cells[k] = entry = (cell, *cell.ref, *cell.admission(self.tolerance))
        return entry
