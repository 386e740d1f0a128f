"""The step rules every fidelity shares: input checks, compositions, internal steps, atomic advance.

`SteppedModel` gives a model `step(Mz, dt)` and `advance(Mz, H, dt_max)` from three things it
provides: `_step(Mz, dt)` (one internal step, may leave the state half-updated when it raises),
`get_state()`/`set_state()` (a copy of everything the integrator needs, with a field `t`) and
`_set_time(t)`. Both public calls are atomic: on any exception the state is what it was.

The internal-step rule of `advance` (one rule for every fidelity): n equal steps landing exactly
on t + H with

    n = max(1, ⌈H/dt_max⌉, ⌈peak_rate·H/dtheta_max⌉),   peak_rate = max(|ω|, |ω + α H|),

α the rigid acceleration under the held torque, so the pendulum turns by at most dtheta_max
per internal step at the fastest rate the step reaches: the time error grows with the rotation
per step, so fast spins and hard torque steps get the steps they need and slow swings keep
dt_max. A step that would need more than MAX_INTERNAL_STEPS is refused.
"""
from __future__ import annotations

import math

from .accuracy import EstimateExceeded
from .errors import StepFailure

MAX_INTERNAL_STEPS = 1000  # per advance(); a step that needs more is refused, not ground through
DTHETA_MAX = 0.2           # largest rotation per internal step of advance() [rad]

# Symmetric compositions of a symmetric second-order step: fourth (eighth) order, each stage
# keeping the invariants of the base step. Yoshida's triple jump and his eighth-order solution D
# (Phys. Lett. A 150, 1990), Suzuki's five-stage fractal (Phys. Lett. A 146, 1990).
_Y1 = 1.0 / (2.0 - 2.0 ** (1.0 / 3.0))
_S1 = 1.0 / (4.0 - 4.0 ** (1.0 / 3.0))
_W8 = (0.102799849391985, -1.96061023297549, 1.93813913762276, -0.158240635368243,
       -1.44485223686048, 0.253693336566229, 0.914844246229740)
COMPOSITIONS = {
    "em2": (1.0,),
    "yoshida4": (_Y1, 1.0 - 2.0 * _Y1, _Y1),
    "suzuki4": (_S1, _S1, 1.0 - 4.0 * _S1, _S1, _S1),
    "yoshida8": tuple(reversed(_W8)) + (1.0 - 2.0 * sum(_W8),) + _W8,
}


class StepRefused(StepFailure):
    """advance() would need more internal steps than MAX_INTERNAL_STEPS."""
    kind = "step refused"


def check_inputs(Mz, dt) -> tuple[float, float]:
    """(Mz, dt) as floats; ValueError for a non-finite torque or a non-positive/non-finite step."""
    try:
        Mz, dt = float(Mz), float(dt)
    except (TypeError, ValueError):
        raise ValueError(f"torque and step must be numbers, got {Mz!r}, {dt!r}") from None
    if not math.isfinite(Mz):
        raise ValueError(f"torque Mz must be finite, got {Mz!r}")
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"step must be finite and > 0, got {dt!r}")
    return Mz, dt


def check_positive(name: str, value) -> float:
    """value as a float; ValueError unless it is finite and > 0."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return v


def check_initial(theta0, omega0) -> tuple[float, float]:
    """The initial rigid state (θ0 [rad], ω0 [rad/s]) as floats; ValueError if not finite."""
    out = []
    for name, val in (("theta0", theta0), ("omega0", omega0)):
        try:
            v = float(val)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a number, got {val!r}") from None
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {val!r}")
        out.append(v)
    return out[0], out[1]


def peak_rate(omega: float, alpha: float, H: float) -> float:
    """max(|ω|, |ω + α H|) [rad/s]: the fastest rate of a communication step H [s] that starts
    at ω [rad/s] with the rigid acceleration α [rad/s²]."""
    return max(abs(omega), abs(omega + alpha * H))


def internal_steps(H: float, dt_max: float, omega: float, alpha: float,
                   dtheta_max: float = DTHETA_MAX, Mz: float = 0.0) -> int:
    """Number of equal internal steps for a communication step H [s] (module docstring)."""
    return steps_at_rate(H, dt_max, peak_rate(omega, alpha, H), dtheta_max, Mz)


def steps_at_rate(H: float, dt_max: float, peak_rate: float, dtheta_max: float = DTHETA_MAX,
                  Mz: float = 0.0) -> int:
    """`internal_steps` from the step's peak rate max(|ω|, |ω + α H|) [rad/s], for a caller
    that has it already."""
    steps = max(H / dt_max, peak_rate * H / dtheta_max)
    if not steps <= MAX_INTERNAL_STEPS:
        raise StepRefused(f"the step would need {steps:.3g} internal steps (the pendulum "
                          f"reaches {peak_rate:.3g} rad/s over H = {H!r} s with Mz = {Mz!r} N m); "
                          f"more than {MAX_INTERNAL_STEPS} are refused")
    return max(1, math.ceil(H / dt_max - 1e-9), math.ceil(peak_rate * H / dtheta_max))


class SteppedModel:
    """`step` and `advance` for a model that provides `_step`, `get_state`, `set_state`,
    `_set_time`, `theta`, `omega`, `rigid`, `accuracy` and `error_estimate` (module docstring);
    a step after which the error estimate exceeds theta_tol is refused."""

    dtheta_max = DTHETA_MAX
    fidelity_name = "model"
    # whether a step that takes the error estimate beyond theta_tol is refused: the full model's
    # promise; the reduced and rigid models report their estimate, and fidelity auto leaves them
    # before it would exceed (a user who chose them explicitly asked for that model)
    enforces_theta_tol = False

    def step(self, Mz: float, dt: float):
        """Advance by dt [s] with the drive torque Mz [N m] held over the step; atomic.

        Raises ValueError for bad input and a `StepFailure` when the step cannot be computed;
        in both cases the state is unchanged."""
        Mz, dt = check_inputs(Mz, dt)
        self._atomic(Mz, dt, 1, self.t + dt)

    def advance(self, Mz: float, H: float, dt_max: float):
        """Advance by H [s] in equal internal steps (module docstring) that land exactly on
        t + H, with Mz [N m] held; atomic like `step`."""
        Mz, H = check_inputs(Mz, H)
        dt_max = check_positive("dt_max", dt_max)
        n = internal_steps(H, dt_max, self.omega, float(self.rigid.alpha(self.theta, Mz)),
                           self.dtheta_max, Mz)
        n = self._min_internal_steps(Mz, H, n)
        self._atomic(Mz, H / n, n, self.t + H)

    def _min_internal_steps(self, Mz: float, H: float, n: int) -> int:
        """The internal step count of `advance` after a model's own accuracy rule (the full
        model's excited-body rule, vibration.py); n otherwise."""
        return n

    def _atomic(self, Mz: float, dt: float, n: int, t_end: float):
        start = self.get_state()
        try:
            for _ in range(n):
                self._step(Mz, dt)
            self._set_time(t_end)  # no accumulated round-off in the communication time
            if self.enforces_theta_tol and self.accuracy is not None:
                self._check_estimate()
        except BaseException:
            self.set_state(start)
            raise

    def _check_estimate(self):
        """EstimateExceeded when the model's error estimate has left its run's theta_tol
        (`fmu_pendulum.accuracy`)."""
        estimate, tol = self.error_estimate, self.accuracy.theta_tol
        if not estimate <= tol:
            raise EstimateExceeded(
                f"the {self.fidelity_name} model's error estimate would reach {estimate:.3g} "
                f"rad, beyond theta_tol = {tol:g} rad (over a horizon of "
                f"{self.accuracy.horizon:g} s)")
