"""The elastic hinge-to-head twist and its frequency, measured the same way on any FEM fidelity."""
from __future__ import annotations

import numpy as np
from ngsolve import IfPos, Integrate, LinearForm, dx, x, y

from fmu_pendulum.body.corotation import rotate_by


def head_rotation_vector(model) -> np.ndarray:
    """h (n,): h·u = best-fit rotation [rad] about the pivot of the lower head of a body-frame
    displacement u (coefficients on `model.ops.V`)."""
    p, V = model.p, model.ops.V
    w = V.TestFunction()
    ind = IfPos(-y - p.l_center, 1.0, 0.0)
    lf = LinearForm(V)
    lf += ind * (x * w[1] - y * w[0]) * dx
    lf.Assemble()
    return lf.vec.FV().NumPy().copy() / Integrate(ind * (x * x + y * y), model.mesh)


def body_frame(X: np.ndarray, u: np.ndarray, theta: float) -> np.ndarray:
    """The global displacement u seen from the frame rotated by θ: R(−θ)(X + u) − X [m]."""
    return rotate_by(X + u, -theta) - X


def frequency(t: np.ndarray, z: np.ndarray) -> float:
    """Frequency [Hz] of the signal z(t) from the crossings of its mean (linear interpolation):
    half a period between consecutive crossings; ValueError with fewer than 8 crossings."""
    zz = z - z.mean()
    i = np.where(np.sign(zz[1:]) != np.sign(zz[:-1]))[0]
    tc = t[i] - zz[i] * (t[i + 1] - t[i]) / (zz[i + 1] - zz[i])
    if len(tc) < 8:
        raise ValueError(f"only {len(tc)} mean crossings: the window holds < 3.5 periods")
    return (len(tc) - 1) / (2.0 * (tc[-1] - tc[0]))
