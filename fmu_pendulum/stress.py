"""Stress recovery on request, the same for every FEM fidelity.

Cauchy stress interpolated and von Mises (plane stress) projected into H1 of the mesh order,
from a displacement GridFunction; nothing of this runs while stepping.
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


def max_von_mises(mesh, material, order: int, displacement) -> float:
    """Largest nodal value of the von Mises field [Pa]."""
    return float(np.max(stress_fields(mesh, material, order, displacement)[1].vec.FV().NumPy()))
