"""Structural damping of the body: Kelvin–Voigt on the rate of the Green–Lagrange strain.

The second Piola–Kirchhoff stress gains a viscous part proportional to the elastic law's small-
strain tangent ℂ (plane-stress Hooke with λ*, μ) applied to the strain rate,

    S_v = β ℂ : Ė,     E = ½ (C − I),

so the linearized body has the damping matrix β K: stiffness-proportional (Rayleigh) damping,
ζᵢ = β Ωᵢ / 2 for mode i, high modes damped harder, as multibody tools damp flexible bodies. Ė
vanishes under any rigid motion, so a spinning or swinging body dissipates nothing once its
deformation is steady (frame indifference), and S_v is symmetric, so angular momentum is kept.

The parameter is the first elastic mode's damping ratio ζ₁ (`PendulumParams.damping_ratio`),
so β = 2 ζ₁ / Ω₁ = ζ₁ / (π f₁) with f₁ the pinned body's first elastic frequency [Hz]. The
measured damping ratios of the scene bodies' materials: metals in the elastic range below 1 %,
continuous metal structures 2–4 % (3–7 % with joints), polymers and natural rubber 2.5–7.5 %,
NBR and silicone 5–15 %, butyl 10–25 % (the guide's physics page cites the sources).

In a step of the energy–momentum scheme from u_n to u_n+1 of size dt the rate is the mean one,
Ė = ΔE / dt, so the viscous work over the step is exactly the dissipated energy

    D = h ∫ S_v : ΔE dx = (β h / dt) ∫ ΔE : ℂ : ΔE dx  ≥ 0,

and the discrete energy balance E_n+1 + D = E_n + W holds to Newton tolerance (`full.elastic`).
The reduced model damps its modes with the same β: C = β ΦᵀKΦ = β diag(Ω²) in the linear limit
(`reduced.flows`).
"""
from __future__ import annotations

import math


def stiffness_factor(damping_ratio: float, f1: float) -> float:
    """β [s] of the stiffness-proportional damping that gives the first mode its ratio.

    Parameters
    ----------
    damping_ratio : float
        ζ₁ of the first elastic mode [-].
    f1 : float
        The first elastic frequency [Hz] (inf for a rigid body).

    Returns
    -------
    float
        β = ζ₁ / (π f₁) [s]; 0 without damping or for a rigid body.
    """
    if damping_ratio == 0.0 or not math.isfinite(f1):
        return 0.0
    return damping_ratio / (math.pi * f1)
