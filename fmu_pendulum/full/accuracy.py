"""The full model's estimate of its θ error, and the step rule that keeps it within theta_tol.

Time error: a shadow pair of the rigid proxy (`rigid.RigidProperties.midpoint_step`, which has
the FEM step's own rotation kinematics) receives every torque the model does; one member takes
the compositions and internal steps the model takes, the other is integrated accurately
(Yoshida's eighth-order composition on FINE_SUBSTEPS sub-steps). Their difference carries the
scheme's local errors into the global error the way the FEM's own error goes (the phase drift
of a swing or a spin): on the steel scenes it was 0.92–1.16 of the full model's time error
(against the same mesh at 8x smaller steps; SAFETY covers that). It does not see the time error
of the elastic vibration (on the soft bodies up to 15x the rigid part), which the excited-body
rule (`vibration`) controls separately: the estimate does not bound it.

Space error: the mass properties of the mesh against those of the exact geometry (`body.geometry.SpaceCheck`,
at initialization) bound the θ error of the rigid motion on the mesh, δθ ≤ (|δI|/I + |δ(mℓ)|/mℓ)
|θ − θ0|; the mesh's error in the elastic compliance is not estimated.

The step rule (`refine`): before a communication step, the composed steps' local error on the
proxy from the current state, |δθ| + T |δω| with T the time left of the horizon, must stay
within TIME_SHARE of the error budget of the step (theta_tol × H / horizon); the internal steps
are doubled until it does.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..body.geometry import SpaceCheck
from ..stepping import COMPOSITIONS

SAFETY = 1.25       # the shadow carried 0.92–1.16 of the steel scenes' time error
TIME_SHARE = 0.5    # of the error budget, the share of the time error
SPACE_SHARE = 0.5   # ... and the share of the space error, over a turn of SPACE_TURN
SPACE_TURN = 2 * math.pi  # [rad] the excursion the mesh is chosen for (the run's is not known)
FINE_SUBSTEPS = 2   # sub-steps of the accurate member per internal step (eighth order)
_FINE = COMPOSITIONS["yoshida8"]


@dataclass(frozen=True)
class Shadow:
    """What the error estimate carries: the rigid-proxy shadow pair, (θ, ω) stepped as the model
    steps and accurately [rad], [rad/s]; the largest |θ − θ_fine| so far [rad]; the model's θ at
    the start [rad] and its largest |θ − θ_start| so far [rad] (for the space term)."""
    theta: float
    omega: float
    theta_fine: float
    omega_fine: float
    peak: float = 0.0
    theta_start: float = 0.0
    excursion: float = 0.0

    @classmethod
    def start(cls, theta: float, omega: float) -> "Shadow":
        """Both members at the model's state, nothing accumulated."""
        return cls(theta, omega, theta, omega, 0.0, theta, 0.0)

    def step(self, rigid, Mz: float, dt: float, gammas, theta_model: float) -> "Shadow":
        """Both members over an internal step of dt [s] under Mz [N m], the coarse one with the
        stage fractions `gammas` the model takes; theta_model: the model's θ after it [rad]."""
        th, om = rigid.midpoint_step(self.theta, self.omega, Mz, dt, gammas)
        thf, omf = self.theta_fine, self.omega_fine
        for _ in range(FINE_SUBSTEPS):
            thf, omf = rigid.midpoint_step(thf, omf, Mz, dt / FINE_SUBSTEPS, _FINE)
        return Shadow(th, om, thf, omf, max(self.peak, abs(th - thf)), self.theta_start,
                      max(self.excursion, abs(theta_model - self.theta_start)))

    @property
    def error(self) -> float:
        """The largest |θ − θ_fine| so far [rad]: the scheme's global error on the proxy."""
        return self.peak


def local_error(rigid, theta: float, omega: float, Mz: float, dt: float, n: int, gammas,
                horizon: float) -> float:
    """|δθ| + horizon |δω| [rad] of n internal steps of dt [s] with the stage fractions gammas,
    against the accurate proxy, from (θ, ω) under Mz."""
    s = Shadow.start(theta, omega)
    for _ in range(n):
        s = s.step(rigid, Mz, dt, gammas, theta)
    return abs(s.theta - s.theta_fine) + horizon * abs(s.omega - s.omega_fine)


def within_budget(rigid, theta: float, omega: float, Mz: float, H: float, n: int, gammas,
                  accuracy, t: float) -> bool:
    """Whether n internal steps of H/n [s] with `gammas` keep the time error within its share of
    the error budget of the communication step H (module docstring).

    Parameters
    ----------
    rigid : RigidProperties
        The proxy.
    theta, omega, Mz : float
        The state at the step's start [rad], [rad/s] and the held torque [N m].
    H : float
        The communication step [s].
    n : int
        The internal steps.
    gammas : tuple of float
        The composition's stage fractions.
    accuracy : fmu_pendulum.accuracy.Accuracy
        theta_tol [rad] and horizon [s] of the run.
    t : float
        The time [s] at the step's start.

    Returns
    -------
    bool
    """
    left = max(accuracy.horizon - t, H)
    err = local_error(rigid, theta, omega, Mz, H / n, n, gammas, left)
    return SAFETY * err <= TIME_SHARE * accuracy.theta_tol * H / accuracy.horizon


def estimate(shadow: Shadow | None, space_rate: float) -> float:
    """The full model's error estimate [rad]: SAFETY × the shadow's and the space term
    space_rate [-] × the largest |θ − θ_start| so far."""
    if shadow is None:
        return 0.0
    return SAFETY * shadow.error + space_rate * shadow.excursion


def choose_mesh(p, accuracy):
    """The body p on the coarsest mesh, maxh halved from p's, whose space error over a turn
    (SpaceCheck rate × SPACE_TURN) is within SPACE_SHARE of theta_tol.

    Parameters
    ----------
    p : PendulumParams
        The body and its mesh size.
    accuracy : fmu_pendulum.accuracy.Accuracy
        What the run asks of θ.

    Returns
    -------
    tuple
        (parameters with the chosen maxh, mesh, `rigid.RigidProperties`, `SpaceCheck`).

    Raises
    ------
    ValueError
        The mesh that would do exceeds max_dofs (the reason names both).
    """
    from ..body.geometry import make_mesh
    from ..rigid import RigidProperties
    while True:
        mesh = make_mesh(p)
        rigid = RigidProperties.from_mesh(mesh, p)
        space = SpaceCheck.of(p, rigid)
        if space.rate * SPACE_TURN <= SPACE_SHARE * accuracy.theta_tol:
            return p, mesh, rigid, space
        finer = p.with_(maxh=0.5 * p.maxh)
        try:
            finer.validate()
        except ValueError as e:
            raise ValueError(f"theta_tol = {accuracy.theta_tol:g} rad needs a mesh finer than "
                             f"maxh {p.maxh:g} m (its mass properties are {space.rate:.2g} off "
                             f"per radian turned), and the next one is refused: {e}") from None
        p = finer
