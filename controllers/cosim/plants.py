"""Plants the co-simulation master can drive: the FEM pendulum FMU through fmpy, and the rigid ODE.

Both have the same interface, so one master loop runs either:

    plant.initialize(t0)          set up, leave initialization; idempotent
    plant.outputs() -> (θ, ω)     current angle [rad] and rate [rad/s]
    plant.step(Mz, t, h)          hold torque Mz [N m] over [t, t + h]; raises PlantStepError
    plant.rigid_properties()      m, I, ℓ, g of the pendulum (for model-based controllers)
    plant.close()                 release everything; idempotent
    plant.description             one line for logs and plots

`controllers.cosim.fmu_plant.FMUPlant` drives the FMU; `RigidPlant` (here) the rigid ODE of
`fmu_pendulum.rigid`.
"""
from __future__ import annotations

import math

# outputs that are identically zero for a rigid body (RigidPlant.extra_outputs)
RIGID_ZERO_OUTPUTS = ("tip_deflection", "root_strain")


class PlantStepError(RuntimeError):
    """A plant refused a communication step (FMU status not OK, or the model raised)."""


class RigidPlant:
    """The rigid ODE I θ'' = Mz − m g ℓ sin θ (fmu_pendulum.rigid) behind the plant interface.

    Parameters
    ----------
    props : fmu_pendulum.rigid.RigidProperties
        Mass properties m, I, ℓ, g.
    theta0, omega0 : float
        Initial angle [rad] and rate [rad/s].
    """

    def __init__(self, props, theta0: float = 0.0, omega0: float = 0.0):
        from fmu_pendulum.rigid import RigidPendulum

        self.props = props
        self.model = RigidPendulum(props, theta0, omega0)
        self.description = (f"rigid ODE (m={props.mass:.6g} kg, I={props.inertia:.6g} kg m^2, "
                            f"l={props.l_com:.6g} m, g={props.g:.6g} m/s^2)")

    def initialize(self, t0: float = 0.0):
        """Start the clock (once; later calls do nothing).

        Parameters
        ----------
        t0 : float
            Start time [s].
        """
        if self.model.t == 0.0:
            self.model.t = float(t0)

    def outputs(self):
        """The measured outputs now.

        Returns
        -------
        tuple of float
            (θ [rad], ω [rad/s]).
        """
        return self.model.theta, self.model.omega

    def step(self, Mz: float, t: float, h: float):
        """Hold the torque over one communication step.

        Parameters
        ----------
        Mz : float
            Torque [N m].
        t : float
            Start of the step [s]; must be the plant's time.
        h : float
            Step [s].
        """
        if not math.isclose(t, self.model.t, rel_tol=0.0, abs_tol=1e-9 * max(1.0, abs(t))):
            raise PlantStepError(f"communication point {t!r} does not match plant time "
                                 f"{self.model.t!r}")
        try:
            self.model.step(Mz, h)
        except ValueError as exc:
            raise PlantStepError(f"rigid plant refused the step at t={t:.6g} s: {exc}") from exc
        self.model.t = t + h  # no drift of the plant clock against the master's grid

    def rigid_properties(self):
        """The mass properties the plant was made with.

        Returns
        -------
        fmu_pendulum.rigid.RigidProperties
        """
        return self.props

    def extra_outputs(self, names):
        """The elastic outputs of a rigid body.

        Parameters
        ----------
        names : iterable of str
            Among `RIGID_ZERO_OUTPUTS`.

        Returns
        -------
        list of float
            0.0 for each name.
        """
        unknown = set(names) - set(RIGID_ZERO_OUTPUTS)
        if unknown:
            raise ValueError(f"the rigid plant has no output {sorted(unknown)}")
        return [0.0 for _ in names]

    def close(self):
        """Nothing to release."""
