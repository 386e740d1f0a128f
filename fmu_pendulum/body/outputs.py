"""Field outputs on request, the same for every FEM fidelity: displacement, stress, elastic outputs.

`ElasticOutputs` gives a model `displacement()`, `stress()`, `max_von_mises()`, `tip_deflection()`,
`root_strain()` and `modal` from its `displacement_vector()` (global displacement coefficients on
`self.ops.V` [m]), `theta`, mesh, material and order: Cauchy stress interpolated and von Mises
(plane stress) projected into H1 of the mesh order; the tip deflection from the head's mean
position in the body frame; the strain a gauge on the rod would read. Nothing of this runs
while stepping.
"""
from __future__ import annotations

import functools

import numpy as np
from ngsolve import H1, GridFunction, Grad, Id, MatrixValued

from .corotation import rotate_by
from .modes import ModalProperties, modal_properties

# strain gauges: on both rod faces (at 0.9 of the half width), GAUGE_DEPTH rod widths below the
# hinge, where the hinge traction has decayed (Saint-Venant) and the bending moment is largest
GAUGE_DEPTH = 1.0


def stress_fields(mesh, material, order: int, displacement):
    """(Cauchy stress [Pa] as a matrix-valued GridFunction, von Mises [Pa] GridFunction)."""
    F = Id(2) + Grad(displacement)
    sig = GridFunction(MatrixValued(H1(mesh, order=int(order))))
    vm = GridFunction(H1(mesh, order=int(order)))
    sig.Interpolate(material.cauchy(F))
    vm.Set(material.von_mises(F))
    return sig, vm


class ElasticOutputs:
    """Field outputs of a model with `ops` (LinearOperators), `mesh`, `material`, `p` and
    `displacement_vector()`."""

    def displacement(self):
        """Current global displacement as an NGSolve GridFunction on the vector space [m]."""
        g = GridFunction(self.ops.V)
        g.vec.FV().NumPy()[:] = self.displacement_vector()
        return g

    def stress(self):
        """(Cauchy stress, von Mises) GridFunctions of the current state [Pa]."""
        return stress_fields(self.mesh, self.material, self.p.order, self.displacement())

    def max_von_mises(self) -> float:
        """Largest nodal value of the von Mises field of the current state [Pa]."""
        return float(np.max(self.stress()[1].vec.FV().NumPy()))

    def tip_deflection(self) -> float:
        """The head centre's elastic displacement normal to the body axis, in the body frame
        [m]: positive when the head leads the rotation (LinearOperators.tip_deflection)."""
        X = self.ops.X
        return self.ops.tip_deflection(rotate_by(X + self.displacement_vector(), -self.theta) - X)

    def root_strain(self) -> float:
        """Bending strain a gauge pair at the rod root reads [-]: half the difference of the
        axial Green–Lagrange strain E_yy on the +x and −x rod faces (body frame), GAUGE_DEPTH
        rod widths below the hinge; positive when the +x face is stretched."""
        u = self.displacement()
        F = Id(2) + Grad(u)
        Eyy = 0.5 * ((F.trans * F)[1, 1] - 1.0)
        r, y0 = 0.9 * self.p.r_rod, -GAUGE_DEPTH * 2 * self.p.r_rod
        return 0.5 * (Eyy(self.mesh(r, y0)) - Eyy(self.mesh(-r, y0)))

    @functools.cached_property
    def modal(self) -> ModalProperties:
        """First elastic frequency, tip compliance and damping factor of the body
        (`modes.ModalProperties`)."""
        return modal_properties(self.ops, getattr(self, "modes", None), self.p.damping_ratio)
