"""State maps between the reduced and the full model of one body (fidelity auto's hand-overs).

reduced → full is exact: the reduced model's field x = R(θ)(X + Φq) and its velocity
R(θ)(Φq̇) + θ̇ J R(θ)(X + Φq) are full-model states. full → reduced projects: the co-rotated
deformation and its rate M-orthogonally on the basis Φ (M-orthonormal), the frame rate from
the mean-axis condition sᵀ u̇_e = 0 (s = M J X), the angular momentum kept exactly.
"""
from __future__ import annotations

import numpy as np

from ..body.corotation import perp, rotate_by
from ..reduced.model import ReducedState


def reduced_fields(red) -> tuple[np.ndarray, np.ndarray]:
    """(u, v): global displacement [m] and velocity [m/s] (n,) of the reduced model's state."""
    st, X, Phi = red.get_state(), red.ops.X, red.modes.Phi
    Y = X + Phi @ st.q
    v = rotate_by(Phi @ st.v + red.frame_rate * perp(Y), st.theta)
    return rotate_by(Y, st.theta) - X, v


def reduced_state(red, t: float, theta: float, u: np.ndarray, v: np.ndarray, L: float,
                  Mz_last: float, work: float, dissipated: float = 0.0):
    """The reduced state (`ReducedState`) closest to a global field (u, v) (n,) at the frame
    angle θ (the full model's best-fit proxy) with angular momentum L."""
    X, M, Phi = red.ops.X, red.ops.M, red.modes.Phi
    ub = rotate_by(X + u, -theta) - X
    vb = rotate_by(v, -theta)
    s = M @ perp(X)
    rate = float(s @ vb) / float(s @ perp(X + ub))
    q = Phi.T @ (M @ ub)
    qd = Phi.T @ (M @ (vb - rate * perp(X + ub)))
    return ReducedState(t, theta, L, q, qd, Mz_last, work, dissipated)
