"""Displacement and stress recovery on request, the same for every FEM fidelity.

`FieldOutputs` gives a model `displacement()`, `stress()` and `max_von_mises()` from its
`displacement_vector()` (global displacement coefficients on `self.ops.V` [m]), its mesh,
material and order: Cauchy stress interpolated and von Mises (plane stress) projected into H1
of the mesh order. Nothing of this runs while stepping.
"""
from __future__ import annotations

import numpy as np
from ngsolve import H1, GridFunction, Grad, Id, MatrixValued


def stress_fields(mesh, material, order: int, displacement):
    """(Cauchy stress [Pa] as a matrix-valued GridFunction, von Mises [Pa] GridFunction)."""
    F = Id(2) + Grad(displacement)
    sig = GridFunction(MatrixValued(H1(mesh, order=int(order))))
    vm = GridFunction(H1(mesh, order=int(order)))
    sig.Interpolate(material.cauchy(F))
    vm.Set(material.von_mises(F))
    return sig, vm


class FieldOutputs:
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
