"""Closed-form beam estimates of the body's elastic scales, available before anything is meshed.

The rod (width w = 2 r_rod, thickness h, free length L = l_center − r_hole from the pivot to
the head's hole) is an Euler–Bernoulli cantilever from the hinge carrying the head ring (mass
m_head) at its end. These are estimates for choosing tolerances and models, not results: the
FE models compute the real deflection and frequencies.
"""
from __future__ import annotations

import math

from ..params import PendulumParams


def rod_length(p: PendulumParams) -> float:
    """Free rod length L from the pivot to the head's hole [m]."""
    return p.l_center - p.r_hole


def bending_stiffness(p: PendulumParams) -> float:
    """E I of the rod's cross section, I = h w³/12 [N m²]."""
    return p.E * p.thickness * (2 * p.r_rod) ** 3 / 12.0


def head_mass(p: PendulumParams) -> float:
    """Mass of the head ring [kg]."""
    return p.rho_area * math.pi * (p.r_head ** 2 - p.r_hole ** 2)


def rod_mass(p: PendulumParams) -> float:
    """Mass of the free rod [kg]."""
    return p.rho_area * 2 * p.r_rod * rod_length(p)


def static_deflection(p: PendulumParams, g: float | None = None) -> float:
    """Tip deflection of the rod clamped at the hinge and held horizontal under gravity [m]:
    g (m_head L³/(3EI) + m_rod L³/(8EI)), the rod's own weight as a uniform load. An upper
    bound of the elastic deflection a swing produces: the pinned body accelerates instead of
    resisting its weight, which relieves most of the bending (about 20× on the default body)."""
    g = p.g if g is None else g
    L, EI = rod_length(p), bending_stiffness(p)
    return g * L ** 3 / EI * (head_mass(p) / 3.0 + rod_mass(p) / 8.0)


def cantilever_frequency(p) -> float:
    """First bending frequency of the rod clamped at the hinge with the head as a tip mass,
    √(3EI / (L³ (m_head + 0.24 m_rod))) [rad/s]: a lower bound of the pinned body's first
    elastic frequency (4.2-6.0x below it on the scenes), available before meshing."""
    L = rod_length(p)
    return math.sqrt(3.0 * bending_stiffness(p) / (L ** 3 * (head_mass(p) + 0.24 * rod_mass(p))))
