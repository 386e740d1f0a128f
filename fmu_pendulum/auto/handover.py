"""State maps between the reduced and the full model of one body (fidelity auto's hand-overs).

reduced → full: the reduced model's body-frame field is X + Φq + w₂(q), its velocity
Φq̇ + ẇ₂ + θ̇ J (X + Φq + w₂) turned by R(θ), where w₂ is the second-order shortening behind the
reduced Lagrangian's preload terms (`reduced.stiffening.Shortening`): with it the full body has
the reduced model's inertia and gravity potential, and the angular momentum is then matched
exactly by a rigid rotation rate (a few 1e-7 of it). full → reduced projects: the co-rotated
deformation and its rate M-orthogonally on the basis Φ (M-orthonormal), less the projection of
the shortening they carry, the frame rate from the mean-axis condition sᵀ u̇_e = 0 (s = M J X),
the angular momentum kept exactly. The two maps invert each other on the reduced model's
states to second order in q.
"""
from __future__ import annotations

import numpy as np

from ..body.corotation import perp, rotate_by
from ..reduced.model import ReducedState

SHORTENING_PASSES = 3   # fixed-point passes of the inverse map (w₂ is quadratic in q)


def reduced_fields(red) -> tuple[np.ndarray, np.ndarray]:
    """(u, v): global displacement [m] and velocity [m/s] (n,) of the reduced model's state,
    with its angular momentum."""
    st, X, M, Phi = red.get_state(), red.ops.X, red.ops.M, red.modes.Phi
    w2, w2_rate = red.shortening.field(st.q, st.v)
    Y = X + Phi @ st.q + w2
    v = rotate_by(Phi @ st.v + w2_rate + red.frame_rate * perp(Y), st.theta)
    x = rotate_by(Y, st.theta)
    r = perp(x)
    Mr = M @ r
    v = v + (red.angular_momentum() - float(Mr @ v)) / float(Mr @ r) * r
    return x - X, v


def reduced_state(red, t: float, theta: float, u: np.ndarray, v: np.ndarray, L: float,
                  Mz_last: float, work: float, dissipated: float = 0.0):
    """The reduced state (`ReducedState`) closest to a global field (u, v) (n,) at the frame
    angle θ (the full model's best-fit proxy) with angular momentum L."""
    X, M, Phi = red.ops.X, red.ops.M, red.modes.Phi
    ub = rotate_by(X + u, -theta) - X
    vb = rotate_by(v, -theta)
    s = M @ perp(X)
    rate = float(s @ vb) / float(s @ perp(X + ub))
    PtM = Phi.T @ M
    q_all, qd_all = PtM @ ub, PtM @ (vb - rate * perp(X + ub))
    q, qd = q_all, qd_all
    for _ in range(SHORTENING_PASSES):
        w2, w2_rate = red.shortening.field(q, qd)
        q, qd = q_all - PtM @ w2, qd_all - PtM @ w2_rate
    return ReducedState(t, theta, L, q, qd, Mz_last, work, dissipated)
