"""Parameters of the deformable pendulum: geometry, mesh, material and scene switches.

All values are SI. `PendulumParams.validate()` is the single place where a parameter set is
checked; everything that builds a model calls it first, so a bad value fails with one clear
`ValueError` before any mesh is generated. That includes a problem too large to build: the dof
count is estimated from the geometry and the local mesh sizes (sizing.py, measured 0.94–1.25×
the real mesh's) and refused above `max_dofs`; `order` is limited to 1..MAX_ORDER.

max_dofs = 12,000 (`python -m benchmarks init_cost`): the reduced model (the FMU's default
fidelity, which solves an eigenproblem at initialization) is the costly one, its time and memory
growing faster than the dofs and with the order; the full model alone initializes several times
cheaper at the same dofs, so `fidelity = full` users may raise the cap.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from .sizing import MAX_ORDER, estimate

G_EARTH = 9.81  # [m/s^2], the tutorial's value
MAX_DAMPING_RATIO = 1.0  # critical damping of the first mode


@dataclass(frozen=True)
class PendulumParams:
    """Geometry, mesh, material and scene switches of the pendulum, all SI.

    `validate` is the one check of a parameter set (module docstring).

    Attributes
    ----------
    r_rod, r_hole, r_head, l_center : float
        Half width of the rod, radius of the hole in the head, outer radius of the head, pivot to
        head centre [m]; the pivot is the midpoint of the rod's top edge, at the origin.
    maxh : float
        Global element size [m] (every local size scales with it, `sizing`).
    order : int
        Polynomial order of the displacement and of the curved geometry (1..4).
    max_dofs : int
        Parameter sets whose estimated number of unknowns is larger are refused.
    E, nu, rho, thickness : float
        Young's modulus [Pa], Poisson ratio [-], density [kg/m³], out-of-plane thickness h [m]
        of the compressible Neo-Hookean material in plane stress.
    damping_ratio : float
        Structural damping: the damping ratio ζ₁ [-] of the first elastic mode, in [0, 1]. The
        damping is Kelvin–Voigt on the rate of the Green–Lagrange strain, proportional to the
        stiffness (`body.damping`), so mode i gets ζᵢ = ζ₁ Ωᵢ/Ω₁. 0 (default): undamped, the
        tutorial's physics.
    gravity : bool
        With False no gravity term is assembled at all.
    follower : bool
        The drive torque as a follower traction (cof(F) N) or in a fixed reference direction.
    g : float
        Gravitational acceleration [m/s²].
    """
    # geometry [m]
    r_rod: float = 0.015      # half width of the rod
    r_hole: float = 0.03      # radius of the hole in the head
    r_head: float = 0.06      # outer radius of the head
    l_center: float = 0.24    # pivot to head centre
    # mesh
    maxh: float = 0.03        # global element size [m]
    order: int = 2            # polynomial order of the displacement and of the curved geometry
    max_dofs: int = 12_000    # refuse parameter sets whose estimated dof count is larger
    # material: compressible Neo-Hookean, plane stress
    E: float = 2.1e11         # Young's modulus [Pa]
    nu: float = 0.3           # Poisson ratio [-]
    rho: float = 7800.0       # density [kg/m^3]
    thickness: float = 0.01   # out-of-plane thickness h [m]
    damping_ratio: float = 0.0  # ζ₁ of the first elastic mode [-] (body.damping)
    # scene
    gravity: bool = True      # with False no gravity term is assembled at all
    follower: bool = True     # follower traction (cof(F) N) or fixed reference direction
    g: float = G_EARTH        # gravitational acceleration [m/s^2]

    def validate(self) -> "PendulumParams":
        """Return self if every value is admissible, else raise ValueError naming the value."""
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool):
                continue
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"parameter {f.name} must be a finite number, got {v!r}")
        positive = ("r_rod", "r_hole", "r_head", "l_center", "maxh", "E", "rho", "thickness")
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"parameter {name} must be > 0, got {getattr(self, name)!r}")
        if self.g < 0:
            raise ValueError(f"parameter g must be >= 0, got {self.g!r}")
        if not 0.0 <= self.damping_ratio <= MAX_DAMPING_RATIO:
            raise ValueError(f"parameter damping_ratio must lie in [0, {MAX_DAMPING_RATIO:g}] (the "
                             f"first mode's damping ratio), got {self.damping_ratio!r}")
        if int(self.order) != self.order or self.order < 1:
            raise ValueError(f"parameter order must be an integer >= 1, got {self.order!r}")
        if self.order > MAX_ORDER:
            raise ValueError(f"parameter order must be <= {MAX_ORDER} (the range the tests "
                             f"cover), got {self.order!r}")
        if int(self.max_dofs) != self.max_dofs or self.max_dofs < 1:
            raise ValueError(f"parameter max_dofs must be an integer >= 1, got {self.max_dofs!r}")
        if not -1.0 < self.nu < 0.5:
            raise ValueError(f"parameter nu must lie in (-1, 0.5), got {self.nu!r}")
        if not self.r_hole < self.r_head:
            raise ValueError("geometry needs r_hole < r_head")
        if not self.r_rod < self.r_hole:
            raise ValueError("geometry needs r_rod < r_hole (the rod ends inside the hole)")
        if not self.r_head < self.l_center:
            raise ValueError("geometry needs r_head < l_center (the head must not reach the pivot)")
        if self.maxh > self.l_center:
            raise ValueError(f"maxh {self.maxh!r} is larger than the pendulum")
        self._check_size()
        return self

    def _check_size(self):
        """Refuse a problem larger than max_dofs, estimated before meshing (sizing.py)."""
        est = estimate(self)
        if est.dofs > self.max_dofs:
            raise ValueError(
                f"the mesh would have about {est.dofs:.3g} dofs ({est.elements:.3g} elements at "
                f"maxh {self.maxh!r}, order {self.order!r}), more than max_dofs = "
                f"{self.max_dofs!r}; increase maxh, lower order or raise max_dofs")

    def with_(self, **changes) -> "PendulumParams":
        """A copy with the given fields changed."""
        return replace(self, **changes)

    # derived material constants
    @property
    def lame(self) -> tuple[float, float]:
        """Plane-stress Lamé parameters (λ*, μ) [Pa]: σ_zz = 0 gives λ* = Eν/(1−ν²)."""
        lam = self.E * self.nu / (1.0 - self.nu ** 2)
        mu = self.E / (2.0 * (1.0 + self.nu))
        return lam, mu

    @property
    def rho_area(self) -> float:
        """Mass per unit area ρ·h [kg/m^2]."""
        return self.rho * self.thickness

    @property
    def g_eff(self) -> float:
        """The gravitational acceleration acting [m/s²]: g, or 0 with gravity off."""
        return self.g if self.gravity else 0.0
