"""Compressible Neo-Hookean material in plane stress, as NGSolve coefficient functions.

W(C) = μ/2 (tr C − 2) + μ/(2β) (det C^(−β) − 1),  β = λ*/(2μ),
S = 2 ∂W/∂C = μ (I − det C^(−β) C⁻¹).
W is stress free at C = I and linearizes to Hooke's law with the plane-stress λ* and μ. The
energy here is per unit reference *volume*; every integral over the 2D domain multiplies it by
the thickness h (the tutorial forgot that factor and was 1/h too stiff).
"""
from __future__ import annotations

import numpy as np
from ngsolve import Det, Id, Inv, log, sqrt

from ..params import PendulumParams

_BETA_ZERO = 1e-12  # ν = 0 gives β = 0, where the energy takes its logarithmic limit


class NeoHookean:
    """Compressible Neo-Hookean law in plane stress (module docstring) with the Lamé parameters (λ*,
    μ) of the parameters p; its methods give NGSolve coefficient functions or, with the
    _components suffix, NumPy arrays at many points."""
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

    def pk2_components(self, C11, C12, C22):
        """S(C) at many points at once (NumPy arrays): returns (S11, S12, S22).

        The same law as `pk2`, for the vectorized residual of the full model."""
        det = C11 * C22 - C12 * C12
        f = self.mu * det ** (-self.beta) / det  # μ det^(−β) C⁻¹ = f · adj(C)
        return self.mu - f * C22, f * C12, self.mu - f * C11

    def energy_components(self, C11, C12, C22):
        """W(C) at many points at once (NumPy arrays), the same law as `energy`."""
        tr = C11 + C22 - 2.0
        det = C11 * C22 - C12 * C12
        if abs(self.beta) < _BETA_ZERO:
            return self.mu / 2 * (tr - np.log(det))
        return self.mu / 2 * tr + self.mu / (2 * self.beta) * (det ** (-self.beta) - 1.0)

    def hooke(self, eps):
        """Linearized stress λ* tr(ε) I + 2 μ ε, the tangent of S at C = I."""
        return self.lam * (eps[0, 0] + eps[1, 1]) * Id(2) + 2 * self.mu * eps
