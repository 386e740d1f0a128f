"""The full model's time schemes: which composition of the energy–momentum step an internal step
takes (`composition`), the midpoint rule's error estimate on the rigid proxy behind it, and the
stability of the compositions on a damped body."""
from __future__ import annotations

import math

from ..errors import StepFailure
from ..stepping import COMPOSITIONS, MAX_INTERNAL_STEPS, StepRefused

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

# The compositions of order 4 have a backward stage (Sheng–Suzuki), which runs the viscous stress
# backwards. On a stiffness-proportionally damped body (ζᵢ = β Ωᵢ / 2, `body.damping`) the
# linearized step decouples into damped modes, which all lie on the line ζ = c · Ω dt with
# c = β / (2 dt). Its overdamped modes have real eigenvalues of modulus above 1/β, and the backward
# stage γ < 0 amplifies without bound near |hλ| = 2/|γ|: the composition is stable on every mode,
# whatever its frequency, only for c below |γ|/4 (Yoshida 0.4256, Suzuki 0.1645), and, measured
# over Ω dt from 1e-3 to 1e8 (the highest modes tend to |hλ| = 1/(2c)), below DAMPED_BOUND
# (benchmarks/damped_stability.py). The midpoint rule alone is A-stable. The bounds are used with
# the margin DAMPED_MARGIN, which also keeps the backward stage's tangent positive definite.
DAMPED_MARGIN = 0.8
DAMPED_BOUND = {"em2": math.inf, "yoshida4": 0.4164, "suzuki4": 0.1636}
_FALLBACK = {"suzuki4": "yoshida4", "yoshida4": "em2"}


class UnstableScheme(StepFailure):
    """The requested composition would amplify a damped mode at this internal step."""
    kind = "unstable scheme"


def stable_on_damped_body(scheme: str, beta: float, dt: float) -> bool:
    """Whether the composition is stable on every mode of a damped body.

    Parameters
    ----------
    scheme : str
        "em2", "yoshida4" or "suzuki4".
    beta : float
        The Kelvin–Voigt factor β [s] (0: undamped).
    dt : float
        The internal step [s].

    Returns
    -------
    bool
        True when β / (2 |dt|) is within DAMPED_MARGIN of the composition's bound.
    """
    return beta <= 2.0 * abs(dt) * DAMPED_MARGIN * DAMPED_BOUND[scheme]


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
                excited: bool, beta: float = 0.0) -> tuple:
    """The stage fractions of an internal step.

    Parameters
    ----------
    scheme : str
        One of `SCHEMES`; ``"auto"`` takes Suzuki's 5 stages while a rule refines, above
        AUTO_YOSHIDA_UP_TO or a turn of AUTO_YOSHIDA_TURN per step, else the midpoint rule
        alone where `midpoint_suffices`, else Yoshida's 3; on a damped body the next lower
        composition where the chosen one is not `stable_on_damped_body`.
    rigid : RigidProperties
        The rigid proxy of the body.
    theta, omega, Mz, dt : float
        State [rad], [rad/s], held torque [N m] and internal step [s].
    excited : bool
        Whether a rule refines the current communication step: the excited-body rule
        (`vibration`) or the damped-transient rule (`transient`).
    beta : float
        The Kelvin–Voigt factor β [s] (0: undamped).

    Returns
    -------
    tuple of float
        The fractions γ of dt the stages take (`stepping.COMPOSITIONS`).

    Raises
    ------
    UnstableScheme
        A composition named explicitly is unstable on the damped body at this step.
    """
    if scheme == "auto":
        if excited or abs(dt) > AUTO_YOSHIDA_UP_TO or abs(omega * dt) > AUTO_YOSHIDA_TURN:
            scheme = "suzuki4"
        elif midpoint_suffices(rigid, theta, omega, Mz, dt):
            scheme = "em2"
        else:
            scheme = "yoshida4"
        while not stable_on_damped_body(scheme, beta, dt):
            scheme = _FALLBACK[scheme]
    elif not stable_on_damped_body(scheme, beta, dt):
        shortest = beta / (2.0 * DAMPED_MARGIN * DAMPED_BOUND[scheme])
        raise UnstableScheme(f"scheme {scheme} is unstable on this damped body (beta = "
                             f"{beta:.4g} s) at internal steps shorter than {shortest:.4g} s, "
                             f"and this step is {abs(dt):.4g} s; use scheme auto or em2")
    return COMPOSITIONS[scheme]


def damped_step_allowed(rigid, theta: float, omega: float, Mz: float, dt: float,
                        beta: float) -> bool:
    """Whether an internal step of dt [s] is allowed on a damped body of Kelvin–Voigt factor β
    [s] from (θ [rad], ω [rad/s]) under Mz [N m]: Yoshida's composition is stable there
    (`stable_on_damped_body`), or the midpoint rule alone is accurate enough
    (`midpoint_suffices`)."""
    return (stable_on_damped_body("yoshida4", beta, dt)
            or midpoint_suffices(rigid, theta, omega, Mz, dt))


def damped_internal_steps(rigid, theta: float, omega: float, Mz: float, H: float, n: int,
                          beta: float) -> int:
    """The internal step count of a communication step on a damped body under scheme "auto".

    Where damping rules out Yoshida's composition, the midpoint rule alone must be accurate
    enough (`midpoint_suffices`): the step count is doubled until it is.

    Parameters
    ----------
    rigid : RigidProperties
        The rigid proxy of the body.
    theta, omega, Mz : float
        State at the step's start [rad], [rad/s] and held torque [N m].
    H : float
        The communication step [s].
    n : int
        The internal step count of the other rules.
    beta : float
        The Kelvin–Voigt factor β [s].

    Returns
    -------
    int
        The internal step count, at least n.

    Raises
    ------
    StepRefused
        More than `stepping.MAX_INTERNAL_STEPS` would be needed.
    """
    while not damped_step_allowed(rigid, theta, omega, Mz, H / n, beta):
        if 2 * n > MAX_INTERNAL_STEPS:
            raise StepRefused(f"the damped body (beta = {beta:.4g} s) would need more than "
                              f"{MAX_INTERNAL_STEPS} midpoint steps over H = {H!r} s")
        n *= 2
    return n


def amplification(gammas, omega_dt, zeta: float) -> float:
    """Spectral radius of the composed step on a linear damped mode.

    The energy–momentum step on q̈ + 2ζω q̇ + ω² q = 0 is the midpoint rule; composed with the
    stage fractions `gammas` its amplification matrix is the product of the stages' Cayley
    transforms (I − γh/2 A)⁻¹ (I + γh/2 A). The linearized full model on a body damped in
    proportion to its stiffness decouples into such modes (`body.damping`).

    Parameters
    ----------
    gammas : sequence of float
        The stage fractions (`stepping.COMPOSITIONS`).
    omega_dt : float
        ω h, the mode's frequency times the internal step [-].
    zeta : float
        The mode's damping ratio [-].

    Returns
    -------
    float
        The largest modulus of the amplification matrix's eigenvalues (≤ 1: stable).
    """
    import numpy as np
    A = np.array([[0.0, 1.0], [-1.0, -2.0 * zeta]])   # time in units of 1/ω
    step = np.eye(2)
    for g in gammas:
        h = 0.5 * g * omega_dt
        step = np.linalg.solve(np.eye(2) - h * A, np.eye(2) + h * A) @ step
    return float(np.max(np.abs(np.linalg.eigvals(step))))
