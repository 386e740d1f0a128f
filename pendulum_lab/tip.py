"""Tip deflection: the head centre's elastic displacement normal to the body axis [m].

Measured the same way on every FEM fidelity: the mass-weighted (uniform ρh: area-weighted) mean
position of the head (the material inside the head's outer circle) rotated back by θ, minus its
reference position, x-component in the body frame (the body axis is the frame's y-axis).
"""
from __future__ import annotations

import numpy as np
from ngsolve import IfPos, Integrate, LinearForm, dx, x, y

from fmu_pendulum.body.corotation import rotate_by


def head_mean_vector(model) -> np.ndarray:
    """t (n,): t·u = mean x-displacement of the head [m] for a body-frame displacement u
    (coefficients on `model.ops.V`, layout [x | y])."""
    p, V = model.p, model.ops.V
    w = V.TestFunction()
    ind = IfPos(p.r_head ** 2 - x * x - (y + p.l_center) ** 2, 1.0, 0.0)
    lf = LinearForm(V)
    lf += ind * w[0] * dx
    lf.Assemble()
    return lf.vec.FV().NumPy().copy() / Integrate(ind, model.mesh)


def tip_deflection(model, t_vec: np.ndarray | None = None) -> float:
    """Body-frame tip deflection [m] of a FullPendulum or ReducedPendulum in its current state."""
    t_vec = head_mean_vector(model) if t_vec is None else t_vec
    if hasattr(model, "elastic_displacement"):       # reduced: the body frame is the model's
        return float(t_vec @ model.elastic_displacement())
    X = model.ops.X
    u = model.get_state().u[: X.size]
    return float(t_vec @ (rotate_by(X + u, -model.theta) - X))
