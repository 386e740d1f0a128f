"""Parametric geometry and mesh of the pendulum (netgen.occ).

Rod of width 2·r_rod from the pivot to the centre of an annular head (radii r_hole, r_head) at
distance l_center. The top edge of the rod is named ``rotation``: it is the hinge, its midpoint
is the pivot at the origin, and the pendulum hangs downward (−y) at θ = 0.
"""
from __future__ import annotations

import functools
import math
import threading
from dataclasses import dataclass

from netgen.occ import Axis, Circle, Glue, MoveTo, OCCGeometry, ResetGlobalShapeProperties, Y
from ngsolve import Mesh

from ..params import PendulumParams
from ..sizing import MeshSizes, local_sizes

HINGE = "rotation"
MATERIAL = "pendulum"
_MESHING = threading.Lock()  # one make_mesh at a time uses netgen's shape-property table


def _clears_shape_properties(build):
    """netgen keeps the maxh and names set on OCC shapes in a process-global table until
    ResetGlobalShapeProperties: it grew the live memory by about 45 KB per mesh for the life of
    the process (an FMU builds its mesh again at every fmi2Reset). The mesh keeps what it needs,
    so the table is cleared after each build; properties set on other OCC shapes of this process
    before a make_mesh call are lost."""
    @functools.wraps(build)
    def wrapper(*args, **kwargs):
        with _MESHING:
            try:
                return build(*args, **kwargs)
            finally:
                ResetGlobalShapeProperties()
    return wrapper



@_clears_shape_properties
def make_mesh(p: PendulumParams, sizes: MeshSizes | None = None) -> Mesh:
    """Curved mesh of order ``p.order`` with the local sizes of `sizing.local_sizes` [m].

    The rod (the part outside the head's outer circle) and the head annulus are two faces glued
    along the outer circle, so that each keeps its own size: the rod is resolved by its width
    (a few isotropic elements across, hence a bounded aspect ratio, and at most maxh along it),
    the hinge edge and the junction arc by a few segments, graded down at the re-entrant
    corners of the junction, the head as in the tutorial. `sizes` overrides the
    defaults (used by benchmarks/mesh_convergence.py); all sizes scale with maxh.
    """
    p.validate()
    h = sizes or local_sizes(p)
    bar = MoveTo(-p.r_rod, 0).Rectangle(2 * p.r_rod, p.l_center).Face()
    bar.edges.Min(Y).name = HINGE
    bar.edges.Min(Y).maxh = h.hinge
    hole = Circle((0, p.l_center), p.r_hole).Face()
    disk = Circle((0, p.l_center), p.r_head).Face()
    y_end = p.l_center - math.sqrt(p.r_head ** 2 - p.r_rod ** 2)  # rod corners on the circle
    rod = bar - disk
    rod.faces.maxh = h.rod
    rod.edges.Max(Y).maxh = h.hinge           # the arc where the rod joins the head
    if h.hinge_corner is not None:
        for v in rod.vertices:
            if v.p.y < 0.5 * h.hinge_corner:
                v.maxh = h.hinge_corner        # the ends of the hinge edge
    for v in rod.vertices:
        if v.p.y > y_end - 0.5 * h.corner:
            v.maxh = h.corner                  # its two re-entrant corners
    head = disk - hole
    head.faces.maxh = h.head
    head.edges.maxh = h.circles
    pendulum = Glue([rod, head])
    # built pointing up, rotated so that it hangs down at θ = 0
    pendulum = pendulum.Rotate(Axis((0.0, 0, 0), (0, 0, 1)), 180)
    pendulum.faces.name = MATERIAL
    geo = OCCGeometry(pendulum, dim=2)
    mesh = Mesh(geo.GenerateMesh(maxh=p.maxh))
    mesh.Curve(int(p.order))
    return mesh


def exact_mass_properties(p: PendulumParams, points: int = 64) -> tuple[float, float, float]:
    """(mass [kg], inertia about the pivot [kg m²], pivot to centre of mass [m]) of the exact
    geometry that `make_mesh` meshes: the rod outside the head's disk and the head annulus.

    The annulus in closed form; the rod, x from −r_rod to r_rod up to the circle, by Gauss–
    Legendre quadrature in x (its integrand is smooth, r_rod < r_hole < r_head), exact to
    round-off with 64 points. The mesh's own (`rigid.RigidProperties.from_mesh`) differ from
    these by its discretization error (`SpaceCheck`).
    """
    import numpy as np
    xg, wg = np.polynomial.legendre.leggauss(points)
    x, w = p.r_rod * xg, p.r_rod * wg
    y_end = p.l_center - np.sqrt(p.r_head ** 2 - x * x)         # rod from the pivot to the circle
    area = float(w @ y_end)
    first = float(w @ (0.5 * y_end ** 2))                        # ∫ y dA
    second = float(w @ (x * x * y_end + y_end ** 3 / 3.0))      # ∫ (x² + y²) dA
    ring = math.pi * (p.r_head ** 2 - p.r_hole ** 2)
    area += ring
    first += ring * p.l_center
    second += 0.5 * math.pi * (p.r_head ** 4 - p.r_hole ** 4) + ring * p.l_center ** 2
    rho = p.rho_area
    return rho * area, rho * second, first / area


@dataclass(frozen=True)
class SpaceCheck:
    """The relative errors of the mesh's mass properties against the exact geometry's.

    Attributes
    ----------
    inertia : float
        |δI| / I [-].
    moment : float
        |δ(m ℓ)| / (m ℓ) [-].
    """
    inertia: float
    moment: float

    @classmethod
    def of(cls, p, rigid) -> "SpaceCheck":
        """The mesh's properties `rigid` (a `rigid.RigidProperties`) against
        `exact_mass_properties(p)`."""
        m, inertia, l_com = exact_mass_properties(p)
        return cls(abs(rigid.inertia - inertia) / inertia,
                   abs(rigid.mass * rigid.l_com - m * l_com) / (m * l_com))

    @property
    def rate(self) -> float:
        """The θ error per radian turned [-]."""
        return self.inertia + self.moment
