"""The full model's elastic force and strain energy, vectorized at the quadrature points.

For a step from u_n to u the energy-momentum force is h ∫ F_mid S_algo : ∇w dx with
F_mid = I + ∇(u_n + u)/2 and the discrete-gradient stress (Gonzalez, CMAME 190, 2000)

    S_algo = S(C_avg) + 2 (W(C) − W(C_n) − ½ S(C_avg) : ΔC) / (ΔC : ΔC) · ΔC,   ΔC = C − C_n,

C_avg = (C_n + C)/2 (fem.py's docstring). Since sym(F_midᵀ ∇(u − u_n)) = ½ ΔC exactly, the
internal work over the step is ∫ ½ S_algo : ΔC = ∫ W(C) − W(C_n): the strain energy is conserved
exactly for any hyperelastic W, not only to O(|ΔC|³) as with S(C_avg) alone (the soft body under
the ±2 N m square wave drifted by 8e-4 of m g ℓ with it). S_algo is symmetric, so angular
momentum stays exact. Where |ΔC| < 1e-4 the correction (O(|ΔC|²) relative) is left out: there it
would be round-off (`DC2_MIN`).
`begin_step(u_n)` caches F_n, C_n and W(C_n) at the points; `force(u)` is then two sparse
products and a few array operations (quadrature.py). The strain energy uses the same rule, so
the energy the scheme conserves is the one reported.
"""
from __future__ import annotations

import math

import numpy as np

from ..body.material import NeoHookean
from ..body.quadrature import QuadratureGradient


# the discrete-gradient correction is applied only where |ΔC| > 1e-4 (|ΔC|² > DC2_MIN): its
# numerator W(C) − W(C_n) − ½ S:ΔC is O(|ΔC|³) μ but carries a round-off of ~ε_mach μ, so below
# that its quotient is noise (on steel, |ΔC| ~ 1e-7, it would be 0.4 % of the stress); the
# energy error left there is O(|ΔC|³) μ per step, < 1e-12 μ
DC2_MIN = 1e-8


class ElasticForce:
    """Elastic force and energy of displacement coefficient vectors (n,) on the space V.

    Parameters
    ----------
    mesh, V
        The NGSolve mesh and its vector H1 space (dof layout [x-components | y-components]).
    material : NeoHookean
        The material law.
    order : int
        The polynomial order (sets the quadrature rule, `body.quadrature.elastic_rules`).
    thickness : float
        The out-of-plane thickness h [m].
    dc2_min : float
        |ΔC|² below which the discrete-gradient correction is left out (DC2_MIN; ``inf``
        switches the correction off, as the tests that isolate it do).
    beta : float
        The Kelvin–Voigt damping factor β [s] (`body.damping`); 0: no viscous stress.
    """

    def __init__(self, mesh, V, material: NeoHookean, order: int, thickness: float,
                 dc2_min: float = DC2_MIN, beta: float = 0.0):
        self.quad = QuadratureGradient(mesh, V, int(order))
        self.rules = self.quad.rules
        self.material = material
        self.h = float(thickness)
        self.dc2_min = float(dc2_min)
        self.beta = float(beta)
        self._rate = 0.0   # β / dt of the step [1]
        self._old = None

    @staticmethod
    def _gradient_and_metric(H):
        f00, f01, f10, f11 = 1.0 + H[0], H[1], H[2], 1.0 + H[3]
        return (f00, f01, f10, f11), (f00 * f00 + f10 * f10, f00 * f01 + f10 * f11,
                                      f01 * f01 + f11 * f11)

    def begin_step(self, u_old: np.ndarray, dt: float = math.inf):
        """Cache F_n, C_n and W(C_n) at the quadrature points for the step of dt [s] from
        u_old (dt sets the viscous stress's strain rate ΔE/dt; negative for a backward stage)."""
        F, C = self._gradient_and_metric(self.quad.gradient(u_old))
        self._old = F, C, self.material.energy_components(*C)
        self._rate = self.beta / dt if self.beta else 0.0

    def force(self, u: np.ndarray) -> np.ndarray:
        """h ∫ F_mid (S_algo + S_v) : ∇w dx for the step from the cached u_n to u [N]."""
        (f00, f01, f10, f11), (c11, c12, c22) = self._gradient_and_metric(self.quad.gradient(u))
        (g00, g01, g10, g11), (d11, d12, d22), w_old = self._old
        s11, s12, s22 = self._algorithmic_stress((c11, c12, c22), (d11, d12, d22), w_old)
        if self._rate:
            v11, v12, v22 = self._viscous_stress(c11 - d11, c12 - d12, c22 - d22)
            s11, s12, s22 = s11 + v11, s12 + v12, s22 + v22
        m00, m01, m10, m11 = 0.5 * (f00 + g00), 0.5 * (f01 + g01), 0.5 * (f10 + g10), \
            0.5 * (f11 + g11)
        P = np.empty((4, self.quad.nq))
        P[0] = m00 * s11 + m01 * s12
        P[1] = m00 * s12 + m01 * s22
        P[2] = m10 * s11 + m11 * s12
        P[3] = m10 * s12 + m11 * s22
        return self.h * self.quad.integrate_against_gradient(P)

    @property
    def rate(self) -> float:
        """β/dt of the step begun last [-]: S_v = rate · ℂ : ΔE."""
        return self._rate

    def _algorithmic_stress(self, C, C_old, w_old):
        """S(C_avg) with the discrete-gradient correction (module docstring), (S11, S12, S22)."""
        mat = self.material
        (c11, c12, c22), (d11, d12, d22) = C, C_old
        s11, s12, s22 = mat.pk2_components(0.5 * (c11 + d11), 0.5 * (c12 + d12),
                                           0.5 * (c22 + d22))
        e11, e12, e22 = c11 - d11, c12 - d12, c22 - d22        # ΔC
        dc2 = e11 * e11 + 2.0 * e12 * e12 + e22 * e22           # ΔC : ΔC
        big = np.flatnonzero(dc2 > self.dc2_min)
        if big.size:  # the discrete-gradient correction where it is above round-off
            a11, a12, a22 = e11[big], e12[big], e22[big]
            work = 0.5 * (s11[big] * a11 + 2.0 * s12[big] * a12 + s22[big] * a22)  # ½ S:ΔC
            alpha = 2.0 * (mat.energy_components(c11[big], c12[big], c22[big]) - w_old[big]
                           - work) / dc2[big]
            s11[big] += alpha * a11
            s12[big] += alpha * a12
            s22[big] += alpha * a22
        return s11, s12, s22

    def _viscous_stress(self, e11, e12, e22):
        """S_v = (β/dt) ℂ : ΔE with ΔE = ½ ΔC (`body.damping`), (S11, S12, S22) [Pa]."""
        lam, mu, r = self.material.lam, self.material.mu, self._rate
        tr = (0.5 * lam) * (e11 + e22)
        return r * (tr + mu * e11), (r * mu) * e12, r * (tr + mu * e22)

    def dissipation(self, u: np.ndarray) -> float:
        """h ∫ S_v : ΔE dx [J]: the energy the viscous stress dissipates over the step from the
        cached u_n to u (negative over a backward stage); 0 without damping."""
        if not self._rate:
            return 0.0
        _, (c11, c12, c22) = self._gradient_and_metric(self.quad.gradient(u))
        _, (d11, d12, d22), _ = self._old
        e11, e12, e22 = c11 - d11, c12 - d12, c22 - d22
        v11, v12, v22 = self._viscous_stress(e11, e12, e22)
        density = 0.5 * (v11 * e11 + 2.0 * v12 * e12 + v22 * e22)
        return self.h * float(self.quad.weights @ density)

    def energy(self, u: np.ndarray) -> float:
        """h ∫ W(C) dx [J]."""
        _, (c11, c12, c22) = self._gradient_and_metric(self.quad.gradient(u))
        W = self.material.energy_components(c11, c12, c22)
        return self.h * float(self.quad.weights @ W)
