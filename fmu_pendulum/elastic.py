"""The full model's elastic force and strain energy, vectorized at the quadrature points.

For a step from u_n to u the energy-momentum force is h ∫ F_mid S(C_avg) : ∇w dx with
F_mid = I + ∇(u_n + u)/2 and C_avg = (C_n + C)/2 (fem.py's docstring). `begin_step(u_n)`
caches F_n and C_n at the points; `force(u)` is then two sparse products and a few array
operations (quadrature.py). The strain energy uses the same rule, so the energy the scheme
conserves is the one reported.
"""
from __future__ import annotations

import numpy as np

from .material import NeoHookean
from .quadrature import QuadratureGradient


class ElasticForce:
    """Elastic force and energy of displacement coefficient vectors (n,) on the space V."""

    def __init__(self, mesh, V, material: NeoHookean, order: int, thickness: float):
        self.quad = QuadratureGradient(mesh, V, int(order))
        self.rules = self.quad.rules
        self.material = material
        self.h = float(thickness)
        self._old = None

    @staticmethod
    def _gradient_and_metric(H):
        f00, f01, f10, f11 = 1.0 + H[0], H[1], H[2], 1.0 + H[3]
        return (f00, f01, f10, f11), (f00 * f00 + f10 * f10, f00 * f01 + f10 * f11,
                                      f01 * f01 + f11 * f11)

    def begin_step(self, u_old: np.ndarray):
        """Cache F_n and C_n at the quadrature points for the step from u_old."""
        self._old = self._gradient_and_metric(self.quad.gradient(u_old))

    def force(self, u: np.ndarray) -> np.ndarray:
        """h ∫ F_mid S(C_avg) : ∇w dx for the step from the cached u_n to u [N]."""
        (f00, f01, f10, f11), (c11, c12, c22) = self._gradient_and_metric(self.quad.gradient(u))
        (g00, g01, g10, g11), (d11, d12, d22) = self._old
        s11, s12, s22 = self.material.pk2_components(0.5 * (c11 + d11), 0.5 * (c12 + d12),
                                                     0.5 * (c22 + d22))
        m00, m01, m10, m11 = 0.5 * (f00 + g00), 0.5 * (f01 + g01), 0.5 * (f10 + g10), \
            0.5 * (f11 + g11)
        P = np.empty((4, self.quad.nq))
        P[0] = m00 * s11 + m01 * s12
        P[1] = m00 * s12 + m01 * s22
        P[2] = m10 * s11 + m11 * s12
        P[3] = m10 * s12 + m11 * s22
        return self.h * self.quad.integrate_against_gradient(P)

    def energy(self, u: np.ndarray) -> float:
        """h ∫ W(C) dx [J]."""
        _, (c11, c12, c22) = self._gradient_and_metric(self.quad.gradient(u))
        W = self.material.energy_components(c11, c12, c22)
        return self.h * float(self.quad.weights @ W)
