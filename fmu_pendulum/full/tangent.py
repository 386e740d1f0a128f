"""The full model's quasi-Newton tangent: c M + ½ K_T(ū) in the co-rotated frame, factorized and reused.

K_T(ū) is the tangent stiffness (material + geometric, i.e. with the stress stiffening of the
current preload) of the hyperelastic energy h ∫ W(C) dx at a co-rotated displacement ū — the
body's deformation with its rigid rotation removed. The full model rotates it to the current
angle (Q A Qᵀ), so one factorization serves while the body turns; it is refreshed (a new ū)
only when the measured contraction rate of the iteration degrades, i.e. when the deformation
has changed enough to matter. At ū = 0 it is the small-strain tangent (2/dt²) M + ½ K₀ that a
stiff body never needs to leave. ū is part of the model state, so a restored state rebuilds the
same matrix and continues bit for bit.
"""
from __future__ import annotations

import numpy as np
from ngsolve import (BilinearForm, GridFunction, Grad, Id, IfPos, InnerProduct, Parameter,
                     Variation, ds, dx)

from ..body.corotation import perp
from ..body.geometry import HINGE
from .elastic import DC2_MIN


class CorotatedTangent:
    """Factorized c M + (½ + β/dt) K_T(ū) + hinge rows, cached per step size for one ū at a time
    (β: the Kelvin–Voigt damping factor [s], `body.damping`; its term is the viscous stress's
    tangent, on the same stiffness)."""

    MAX_CACHED = 4  # distinct step sizes kept (a variable-step master must not grow this forever)

    def __init__(self, fes, nV: int, p, material, rules, hinge_form, X: np.ndarray, M,
                 beta: float = 0.0):
        self.fes, self.nV, self.X, self.M = fes, nV, X, M
        self.beta = float(beta)
        (u, _, _), (w, _, _) = fes.TnT()
        F = Id(2) + Grad(u)
        self._energy = 0.5 * p.thickness * material.energy(F.trans * F)
        self._mass = p.rho_area * InnerProduct(u, w)
        self._rules = rules
        self._hinge = hinge_form
        self._gf = GridFunction(fes)
        self._out = self._gf.vec.CreateVector()
        self._cache = {}          # |dt| -> (ū, inverse, geometric rotation stiffness)
        self.factorizations = 0

    def inverse(self, dt: float, u_tan: np.ndarray):
        """(A⁻¹, ξᵀ(A − cM)ξ) for A = (2/dt²) M + (½ + β/dt) K_T(ū) with the hinge rows,
        ξ = J(X + ū): the second value is the stiffness the tangent carries along the rigid
        rotation (the geometric stiffness of the preload at ū) [N m]."""
        # undamped, the matrix depends on dt² only and backward sub-steps share it
        dt = dt if self.beta else abs(dt)
        hit = self._cache.get(dt)
        if hit is not None and np.array_equal(hit[0], u_tan):
            return hit[1], hit[2]
        c = 2.0 / dt ** 2
        a = BilinearForm(self.fes, symmetric=True)
        energy = self._energy if not self.beta else (1.0 + 2.0 * self.beta / dt) * self._energy
        a += Variation(energy * dx(intrules=self._rules))
        a += c * self._mass * dx
        a += self._hinge
        g = self._gf.vec.FV().NumPy()
        g[:] = 0.0
        g[: self.nV] = u_tan
        a.AssembleLinearization(self._gf.vec)
        inv = a.mat.Inverse(self.fes.FreeDofs(), inverse="sparsecholesky")
        xi = perp(self.X + u_tan)
        g[:] = 0.0
        g[: self.nV] = xi
        self._out.data = a.mat * self._gf.vec
        geo = float(xi @ self._out.FV().NumPy()[: self.nV]) - c * float(xi @ (self.M @ xi))
        if len(self._cache) >= self.MAX_CACHED and dt not in self._cache:
            self._cache.pop(next(iter(self._cache)))
        self._cache[dt] = (u_tan.copy(), inv, geo, a)
        self.factorizations += 1
        return inv, geo


class ExactTangent:
    """The exact, non-symmetric tangent of the energy-momentum residual (full-Newton fallback):
    h ∫ F_mid (S_algo + S_v) : ∇w dx (`elastic`), the inertia c ρh u·w, the hinge rows and the
    follower traction, linearized at the iterate and factorized with UMFPACK."""

    def __init__(self, fes, p, material, rules, hinge_form, u_old, compile_cf, t_follow=None,
                 beta: float = 0.0):
        (u, _, _), (w, _, _) = fes.TnT()
        Fn1, Fn = Id(2) + Grad(u), Id(2) + Grad(u_old)
        C, Cn = Fn1.trans * Fn1, Fn.trans * Fn
        C_avg = 0.5 * (C + Cn)
        S = material.pk2(C_avg)
        # the derivative of the residual's own stress, with the discrete-gradient correction of
        # `elastic` where it applies: without it the tangent is off by O(|ΔC|) on a soft body,
        # and full Newton converges linearly or not at all
        dC = C - Cn
        dc2 = InnerProduct(dC, dC)
        on = IfPos(dc2 - DC2_MIN, 1.0, 0.0)
        alpha = 2.0 * (material.energy(C) - material.energy(Cn) - 0.5 * InnerProduct(S, dC)) \
            / (on * dc2 + (1.0 - on))
        S_total = S + on * alpha * dC
        self._rate = Parameter(0.0)    # β/dt of the viscous stress (`body.damping`)
        if beta:
            S_total = S_total + self._rate * material.hooke(0.5 * dC)
        P = (Id(2) + 0.5 * (Grad(u) + Grad(u_old))) * S_total
        self.fes = fes
        self._c_mass = Parameter(1.0)  # 2/dt²
        self._a = BilinearForm(fes)
        self._a += compile_cf(p.thickness * InnerProduct(P, Grad(w))) * dx(intrules=rules)
        self._a += self._c_mass * p.rho_area * InnerProduct(u, w) * dx
        self._a += hinge_form
        if t_follow is not None:
            self._a += compile_cf(-InnerProduct(t_follow, w)) * ds(HINGE)

    def solve(self, c: float, iterate, residual, rate: float = 0.0) -> np.ndarray:
        """The Newton update A(iterate)⁻¹ residual for the inertia factor c = 2/dt² and the
        viscous rate β/dt."""
        self._c_mass.Set(c)
        self._rate.Set(rate)
        self._a.AssembleLinearization(iterate)
        du = self._a.mat.Inverse(self.fes.FreeDofs(), inverse="umfpack") * residual
        return du.Evaluate().FV().NumPy()
