"""Compressible Neo-Hookean material in plane stress, as NGSolve coefficient functions.

W(C) = μ/2 (tr C − 2) + μ/(2β) (det C^(−β) − 1),  β = λ*/(2μ),
S = 2 ∂W/∂C = μ (I − det C^(−β) C⁻¹).
W is stress free at C = I and linearizes to Hooke's law with the plane-stress λ* and μ. The
energy here is per unit reference *volume*; every integral over the 2D domain multiplies it by
the thickness h (the tutorial forgot that factor and was 1/h too stiff).
"""
from __future__ import annotations

from ngsolve import Det, Id, Inv, log, sqrt

from .params import PendulumParams

_BETA_ZERO = 1e-12  # ν = 0 gives β = 0, where the energy takes its logarithmic limit


class NeoHookean:
    def __init__(self, p: PendulumParams):
        self.lam, self.mu = p.lame
        self.beta = self.lam / (2.0 * self.mu)

    def energy(self, C):
        """Strain energy density W(C) [J/m^3]."""
        mu, b = self.mu, self.beta
        tr = C[0, 0] + C[1, 1] - 2.0
        if abs(b) < _BETA_ZERO:
            return mu / 2 * (tr - log(Det(C)))
        return mu / 2 * tr + mu / (2 * b) * (Det(C) ** (-b) - 1.0)

    def pk2(self, C):
        """Second Piola–Kirchhoff stress S(C) [Pa]."""
        return self.mu * (Id(2) - Det(C) ** (-self.beta) * Inv(C))

    def cauchy(self, F):
        """Cauchy stress σ = F S Fᵀ / det F [Pa] for a deformation gradient F."""
        return (1.0 / Det(F)) * F * self.pk2(F.trans * F) * F.trans

    def von_mises(self, F):
        """Plane-stress von Mises stress sqrt(σxx² + σyy² − σxx σyy + 3 σxy²) [Pa]."""
        s = self.cauchy(F)
        sxx, syy, sxy = s[0, 0], s[1, 1], s[0, 1]
        return sqrt(sxx * sxx + syy * syy - sxx * syy + 3 * sxy * sxy)

    def hooke(self, eps):
        """Linearized stress λ* tr(ε) I + 2 μ ε, the tangent of S at C = I."""
        return self.lam * (eps[0, 0] + eps[1, 1]) * Id(2) + 2 * self.mu * eps
