"""What a run asks of θ, and the one mapping from the FMI tolerance to it.

A run asks that θ stay within `theta_tol` [rad] of the converged solution over its `horizon`
[s], the run's length. Every fidelity reports its estimate of |θ − converged θ| so far as
``error_estimate`` [rad]; the full model chooses its internal steps so that the estimate stays
within theta_tol over the horizon, and a model whose estimate would leave theta_tol refuses the
step (`EstimateExceeded`) instead of returning a wrong OK.

The FMI 2.0 tolerance of fmi2SetupExperiment (fmpy's ``relative_tolerance``) is a relative
tolerance of the slave's integrator; θ is an angle of order 1 rad, so the mapping is
theta_tol = tolerance × THETA_SCALE with THETA_SCALE = 1 rad. A theta_tol parameter set
explicitly wins over the tolerance. Without a stop time the horizon is DEFAULT_HORIZON.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import StepFailure

THETA_SCALE = 1.0        # [rad] the angle the FMI relative tolerance is relative to
DEFAULT_THETA_TOL = 1e-4  # [rad]
DEFAULT_HORIZON = 1.0     # [s] the run length assumed when the experiment has no stop time


class EstimateExceeded(StepFailure):
    """The step would take the model's error estimate beyond theta_tol; the state is kept."""
    kind = "accuracy"


@dataclass(frozen=True)
class Accuracy:
    """What a run asks of θ.

    Attributes
    ----------
    theta_tol : float
        Largest |θ − converged θ| the run accepts [rad].
    horizon : float
        The run's length [s] over which theta_tol holds.
    """
    theta_tol: float = DEFAULT_THETA_TOL
    horizon: float = DEFAULT_HORIZON

    def __post_init__(self):
        for name in ("theta_tol", "horizon"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0, got {v!r}")

    def rate(self) -> float:
        """theta_tol per second of the horizon [rad/s]: the error budget of a unit of time."""
        return self.theta_tol / self.horizon


def from_experiment(theta_tol: float, explicit: bool, tolerance: float | None,
                    start_time: float, stop_time: float | None) -> Accuracy:
    """The Accuracy of a run set up by fmi2SetupExperiment.

    Parameters
    ----------
    theta_tol : float
        The theta_tol parameter's value [rad].
    explicit : bool
        Whether the user set theta_tol (it then wins over the tolerance).
    tolerance : float or None
        The experiment's relative tolerance (None: undefined).
    start_time, stop_time : float, float or None
        The experiment's times [s] (stop None: undefined).

    Returns
    -------
    Accuracy
        theta_tol = tolerance × THETA_SCALE unless explicit; the horizon stop − start, or
        DEFAULT_HORIZON.
    """
    if tolerance is not None and not explicit:
        theta_tol = float(tolerance) * THETA_SCALE
    horizon = DEFAULT_HORIZON
    if stop_time is not None and math.isfinite(stop_time) and stop_time > start_time:
        horizon = float(stop_time) - float(start_time)
    return Accuracy(float(theta_tol), horizon)
