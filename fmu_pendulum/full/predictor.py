"""The initial iterate of a stage of the full model's Newton iteration.

The last configuration is turned rigidly about the pivot by the rigid Taylor increment mapped
through the midpoint rule's rotation kinematics (a rotation by ω·dt becomes 2·atan(ω·dt/2)),
with the elastic part extrapolated. On a body whose modes the stage does not resolve (cantilever
estimate of the first one times |dt| at least PREDICT_REFLECT) the midpoint rule reflects every
mode about its quasi-static state (q_n+1 − q_s ≈ −(q_n − q_s) for Ω|dt| ≫ 1), so the iterate
starts from the configuration before the last stage (q_s taken as the last stage's mid-point);
otherwise the last stage's co-rotated elastic rate is carried on.
"""
from __future__ import annotations

import numpy as np

from ..body.corotation import rotate_by

# For the midpoint rule a mode of frequency Ω turns by φ = 2 atan(Ω|dt|/2) per stage; reflection
# is the better guess for φ > π/2 (Ω|dt| > 2). The cantilever estimate is 4-6x below the pinned
# body's Ω₁, so the reflection is taken only where Ω₁|dt| ≳ 8 (its error there ~16/(Ω₁ dt)² of
# the vibration): the steel default at 0.01 s, not the 2 mm rod (benchmarks/results/flex_cost.md).
PREDICT_REFLECT = 2.0


def predicted_positions(x_old: np.ndarray, theta: float, du_bar: np.ndarray | None,
                        dt_last: float, dt: float, omega_estimate: float,
                        turn: float) -> np.ndarray:
    """Positions (n,) [m] of the initial iterate of a stage of dt [s].

    Parameters
    ----------
    x_old : ndarray, shape (n,)
        Positions X + u_n at the stage's start [m].
    theta : float
        The rigid proxy angle at the stage's start [rad].
    du_bar : ndarray, shape (n,), or None
        The last stage's co-rotated displacement rate [m/s] (None: no history).
    dt_last : float
        The last stage's step [s].
    dt : float
        This stage's step [s].
    omega_estimate : float
        The cantilever estimate of the first elastic frequency [rad/s].
    turn : float
        The rigid rotation of the stage [rad].
    """
    xo = x_old
    if du_bar is not None:
        if omega_estimate * abs(dt) >= PREDICT_REFLECT:
            xo = xo - dt_last * rotate_by(du_bar, theta)
        else:
            xo = xo + dt * rotate_by(du_bar, theta)
    return rotate_by(xo, turn)
