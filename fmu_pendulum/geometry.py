"""Parametric geometry and mesh of the pendulum (netgen.occ).

Rod of width 2·r_rod from the pivot to the centre of an annular head (radii r_hole, r_head) at
distance l_center. The top edge of the rod is named ``rotation``: it is the hinge, its midpoint
is the pivot at the origin, and the pendulum hangs downward (−y) at θ = 0.
"""
from __future__ import annotations

from netgen.occ import Axis, Circle, MoveTo, OCCGeometry, Y
from ngsolve import Mesh

from .params import PendulumParams

HINGE = "rotation"
MATERIAL = "pendulum"


def make_mesh(p: PendulumParams) -> Mesh:
    """Curved mesh of order ``p.order`` with the tutorial's local refinements, scaled by maxh.

    The tutorial's local sizes (hinge edge r_rod/10, rod r_rod/2, head r_head/5, circles
    r_head/20) are kept relative to the global maxh 0.03, so a coarser maxh coarsens everywhere
    and a test can trade accuracy for time with one number.
    """
    p.validate()
    s = p.maxh / 0.03
    bar = MoveTo(-p.r_rod, 0).Rectangle(2 * p.r_rod, p.l_center).Face()
    bar.edges.Min(Y).name = HINGE
    bar.edges.Min(Y).maxh = s * p.r_rod / 10
    bar.faces.maxh = s * p.r_rod / 2
    hole = Circle((0, p.l_center), p.r_hole).Face()
    hole.edges.maxh = s * p.r_head / 20
    circ = Circle((0, p.l_center), p.r_head).Face()
    circ.edges.maxh = s * p.r_head / 20
    circ.faces.maxh = s * p.r_head / 5
    pendulum = (circ - hole) + bar - hole
    # built pointing up, rotated so that it hangs down at θ = 0
    pendulum = pendulum.Rotate(Axis((0.0, 0, 0), (0, 0, 1)), 180)
    pendulum.faces.name = MATERIAL
    geo = OCCGeometry(pendulum, dim=2)
    mesh = Mesh(geo.GenerateMesh(maxh=p.maxh))
    mesh.Curve(int(p.order))
    return mesh
