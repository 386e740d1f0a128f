"""The full model's time schemes: which composition of the energy–momentum step an internal step
takes (`composition`), and the midpoint rule's error estimate on the rigid proxy behind it."""
from __future__ import annotations

from ..stepping import COMPOSITIONS

SCHEMES = ("em2", "yoshida4", "suzuki4", "auto")

# "auto": the cheaper composition that keeps θ within 1e-4 rad on the benchmark scenes for the
# step at hand (benchmarks/work_precision.py): Yoshida's 3 stages up to 0.015 s, Suzuki's 5
# above. A communication step below dt_max forces a small internal step, where Suzuki's
# accuracy is wasted.
AUTO_YOSHIDA_UP_TO = 0.015
# ... and only while the body turns by at most this much per internal step [rad]: Yoshida's
# error constant is ~25x Suzuki's, and on a spinning body it dominates (steel under +-2 N m,
# benchmarks/results/work_precision.md).
AUTO_YOSHIDA_TURN = 0.06
# ... and the midpoint rule alone (one stage instead of three) where it is accurate enough: its
# error against Yoshida's over the step on the rigid proxy (`RigidProperties.midpoint_step`),
# |δθ| + T |δω| with T = EM2_HORIZON, times the steps in T, within EM2_BUDGET [rad]. A held or
# slowly moving body meets it; a swing does not.
EM2_BUDGET = 1e-5
EM2_HORIZON = 1.0


def midpoint_suffices(rigid, theta: float, omega: float, Mz: float, dt: float) -> bool:
    """Whether the midpoint rule is accurate enough for an internal step.

    Parameters
    ----------
    rigid : RigidProperties
        The rigid proxy of the body.
    theta, omega : float
        The state at the step's start [rad], [rad/s].
    Mz : float
        The held drive torque [N m].
    dt : float
        The internal step [s].

    Returns
    -------
    bool
        True when the midpoint rule's error against Yoshida's over the step, estimated on the
        rigid proxy, is within EM2_BUDGET per EM2_HORIZON.
    """
    th2, w2 = rigid.midpoint_step(theta, omega, Mz, dt)
    th4, w4 = rigid.midpoint_step(theta, omega, Mz, dt, COMPOSITIONS["yoshida4"])
    local = abs(th2 - th4) + EM2_HORIZON * abs(w2 - w4)
    return local * EM2_HORIZON <= EM2_BUDGET * abs(dt)


def composition(scheme: str, rigid, theta: float, omega: float, Mz: float, dt: float,
                excited: bool) -> tuple:
    """The stage fractions of an internal step.

    Parameters
    ----------
    scheme : str
        One of `SCHEMES`; ``"auto"`` takes Suzuki's 5 stages while the body is excited
        (`vibration`), above AUTO_YOSHIDA_UP_TO or a turn of AUTO_YOSHIDA_TURN per step, else the
        midpoint rule alone where `midpoint_suffices`, else Yoshida's 3.
    rigid : RigidProperties
        The rigid proxy of the body.
    theta, omega, Mz, dt : float
        State [rad], [rad/s], held torque [N m] and internal step [s].
    excited : bool
        Whether the excited-body rule refines the current communication step.

    Returns
    -------
    tuple of float
        The fractions γ of dt the stages take (`stepping.COMPOSITIONS`).
    """
    if scheme == "auto":
        if excited or abs(dt) > AUTO_YOSHIDA_UP_TO or abs(omega * dt) > AUTO_YOSHIDA_TURN:
            scheme = "suzuki4"
        elif midpoint_suffices(rigid, theta, omega, Mz, dt):
            scheme = "em2"
        else:
            scheme = "yoshida4"
    return COMPOSITIONS[scheme]
