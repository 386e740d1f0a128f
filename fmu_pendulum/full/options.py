"""The full model's solver settings (`SolverOptions`)."""
from __future__ import annotations

from dataclasses import dataclass

from ..stepping import DTHETA_MAX
from .vibration import EXCITED_DT


@dataclass
class SolverOptions:
    """Settings of the full model's time integration and nonlinear solve.

    Attributes
    ----------
    scheme : str
        Composition of the energy–momentum step (`schemes.SCHEMES`): ``"em2"`` (the midpoint
        rule alone, second order), ``"yoshida4"``, ``"suzuki4"`` (fourth order) or ``"auto"``
        (chosen per internal step, `schemes.composition`).
    tol_u : float or None
        Newton stops when max |Δu| < tol_u [m]; None: `newton.TOL_REL` times the body's static
        deflection (`body.beam.static_deflection`), at least `newton.TOL_FLOOR`.
    max_iter : int
        Newton iterations per attempt of a stage.
    anderson : int
        Anderson acceleration memory of the quasi-Newton iteration (0: plain quasi-Newton).
    refresh_after : int
        An iteration not converged after this many refreshes the tangent at the iterate (an
        assembly and factorization cost about 10 iterations).
    full_after : int
        Still not converged after this many: full Newton with the exact tangent.
    max_halvings : int
        A failing internal step is split into at most 2**max_halvings sub-steps.
    dtheta_max : float
        Largest rotation per internal step of ``advance`` [rad] (`stepping.internal_steps`).
    excited_dt : float or None
        Internal step [s] of ``advance`` while the first mode vibrates on a spinning body
        (`vibration`); None switches that rule off.
    """
    scheme: str = "auto"
    tol_u: float | None = None
    max_iter: int = 30
    anderson: int = 5
    refresh_after: int = 12
    full_after: int = 20
    max_halvings: int = 6
    dtheta_max: float = DTHETA_MAX
    excited_dt: float | None = EXCITED_DT
