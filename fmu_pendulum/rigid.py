"""Rigid-body reference: I·θ'' = M_z − m·g·ℓ·sin θ, with m, I, ℓ integrated from the FEM mesh.

This is the cheap reference every FEM result is checked against and, as `RigidFidelity`, the
`rigid` fidelity of the FMU.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.integrate import solve_ivp

from .accuracy import Accuracy
from .errors import StepFailure
from .params import PendulumParams
from .stepping import SteppedModel, check_initial, check_inputs


class RigidODEFailure(StepFailure):
    """The rigid ODE could not be integrated over the step (absurd torque)."""
    kind = "rigid ODE failure"

RTOL = 1e-12
ATOL = 1e-13


@dataclass(frozen=True)
class RigidProperties:
    """Rigid-body properties of a mesh: mass m [kg], inertia I about the pivot [kg m²], pivot to
    centre of mass ℓ [m] and the effective gravity g [m/s²] (0 with gravity off)."""
    mass: float      # m [kg]
    inertia: float   # I about the pivot [kg m^2]
    l_com: float     # pivot to centre of mass ℓ [m]
    g: float         # effective gravity (0 with gravity off) [m/s^2]

    @classmethod
    def from_mesh(cls, mesh, p: PendulumParams) -> "RigidProperties":
        """The properties integrated over `mesh` with the density ρh of the parameters p."""
        from ngsolve import Integrate, x, y

        rho_a = p.rho_area
        m = Integrate(rho_a, mesh)
        inertia = Integrate(rho_a * (x * x + y * y), mesh)
        cx = Integrate(rho_a * x, mesh) / m
        cy = Integrate(rho_a * y, mesh) / m
        return cls(mass=m, inertia=inertia, l_com=math.hypot(cx, cy), g=p.g_eff)

    def gravity_moment(self, theta):
        """m·g·ℓ·sin θ [N m], the restoring moment of gravity."""
        return self.mass * self.g * self.l_com * np.sin(theta)

    def alpha(self, theta, Mz):
        """Angular acceleration θ'' [rad/s^2] under drive torque Mz [N m]."""
        return (Mz - self.gravity_moment(theta)) / self.inertia

    def energy(self, theta, omega):
        """Kinetic plus gravity energy, zero of potential at the pivot height [J]."""
        return 0.5 * self.inertia * omega ** 2 - self.mass * self.g * self.l_com * np.cos(theta)

    def midpoint_step(self, theta: float, omega: float, Mz: float, dt: float,
                      gammas=(1.0,)) -> tuple[float, float]:
        """(θ, ω) after dt [s] of the full model's energy–momentum step on this rigid body,
        composed with the stage fractions `gammas`. Per stage h the body turns by
        Δ = 2·atan(h ω̄ / 2) (the midpoint rule's rotation kinematics, fem.py's predictor) and
        ω₁ = ω₀ + h α_mid, where the loads act on the chord mid-point configuration, the body
        turned by Δ/2 and shrunk by cos(Δ/2): gravity's moment is m g ℓ cos(Δ/2) sin(θ + Δ/2),
        the follower drive's M (its amplitude is set to that moment, `body.operators`). The
        implicit Δ by fixed point (contraction h² k / 4, < 1e-3 at h = 0.02 on the steel
        default, so three sweeps reach round-off)."""
        k = self.mass * self.g * self.l_com / self.inertia
        a_drive = Mz / self.inertia

        def rate(half):
            c = math.cos(half)
            return omega + h * (a_drive - k * c * math.sin(theta + half))
        for g in gammas:
            h = g * dt
            half = math.atan(0.5 * h * omega)
            for _ in range(3):
                half = math.atan(0.25 * h * (omega + rate(half)))
            theta, omega = theta + 2.0 * half, rate(half)
        return theta, omega

    def taylor_increment(self, theta: float, omega: float, Mz: float, dt: float) -> float:
        """Δθ [rad] over dt [s] under the held torque Mz [N m], Taylor series to dt⁴."""
        k = self.mass * self.g * self.l_com / self.inertia
        s, c = math.sin(theta), math.cos(theta)
        a = Mz / self.inertia - k * s
        j = -k * c * omega
        q = k * (s * omega * omega - c * a)
        return dt * (omega + dt * (a / 2 + dt * (j / 6 + dt * q / 24)))


class RigidPendulum:
    """Step-by-step rigid ODE with the torque held constant over each step (zero-order hold)."""

    def __init__(self, props: RigidProperties, theta0: float = 0.0, omega0: float = 0.0):
        self.props = props
        self.theta0, self.omega0 = float(theta0), float(omega0)
        self.reset()

    def reset(self):
        """Back to (θ0, ω0) at t = 0."""
        self.t = 0.0
        self.theta, self.omega = self.theta0, self.omega0

    def get_state(self):
        """(t [s], θ [rad], ω [rad/s])."""
        return (self.t, self.theta, self.omega)

    def set_state(self, state):
        """Restore a state of `get_state`."""
        self.t, self.theta, self.omega = state

    def step(self, Mz: float, dt: float):
        """Advance by dt [s] under the constant torque Mz [N m]; returns (θ, ω)."""
        Mz, dt = check_inputs(Mz, dt)
        self.theta, self.omega = integrate(self.props, (self.theta, self.omega), Mz, dt)
        self.t += dt
        return self.theta, self.omega


def integrate(props: RigidProperties, y0, Mz: float, dt: float):
    """(θ, ω) after dt under constant torque Mz, to ~1e-12 relative (DOP853)."""
    if props.g == 0.0:  # closed form: constant angular acceleration
        a = Mz / props.inertia
        th, om = y0[0] + y0[1] * dt + 0.5 * a * dt * dt, y0[1] + a * dt
        if not (math.isfinite(th) and math.isfinite(om)):
            raise RigidODEFailure(f"rigid state overflows over dt = {dt!r} with Mz = {Mz!r}")
        return th, om
    sol = solve_ivp(lambda t, s: (s[1], props.alpha(s[0], Mz)), (0.0, dt), y0,
                    method="DOP853", rtol=RTOL, atol=ATOL)
    th, om = float(sol.y[0, -1]), float(sol.y[1, -1])
    if not (sol.success and math.isfinite(th) and math.isfinite(om)):
        raise RigidODEFailure(f"rigid ODE integration failed over dt = {dt!r} with Mz = {Mz!r}: "
                          f"{sol.message}")
    return th, om


def simulate(props: RigidProperties, theta0: float, omega0: float, torque, t_grid):
    """θ, ω on t_grid for a zero-order-held torque: torque(t_k) acts on [t_k, t_k+1).

    torque is a callable of time or an array with one value per interval.
    """
    t_grid = np.asarray(t_grid, dtype=float)
    th = np.empty_like(t_grid)
    om = np.empty_like(t_grid)
    th[0], om[0] = theta0, omega0
    for k in range(len(t_grid) - 1):
        Mz = torque(t_grid[k]) if callable(torque) else torque[k]
        th[k + 1], om[k + 1] = integrate(props, (th[k], om[k]), Mz, t_grid[k + 1] - t_grid[k])
    return th, om


@dataclass
class RigidState:
    """The rigid fidelity's state: time [s], θ [rad], ω [rad/s], the last torque [N m] and the drive's
    work [J]."""
    t: float          # [s]
    theta: float      # [rad]
    omega: float      # [rad/s]
    Mz_last: float    # torque of the last step [N m]
    work: float       # work of the drive torque since t = 0 [J]
    peak_torque: float = 0.0  # the largest |Mz| so far [N m] (error estimate)
    excursion: float = 0.0    # the largest |θ − θ0| so far [rad] (error estimate)

    def copy(self) -> "RigidState":
        """A copy."""
        return replace(self)


class RigidFidelity(SteppedModel):
    """`RigidPendulum` behind the fidelity protocol: I·θ'' = Mz − m g ℓ sin θ.

    m, I, ℓ are integrated over the same mesh the full model would use, so "rigid" and "full"
    differ only by the elastic correction. There is no stress: `max_von_mises()` is NaN.

    Parameters
    ----------
    params : PendulumParams
        The body.
    theta0, omega0 : float
        Initial angle [rad] and rate [rad/s].
    accuracy : fmu_pendulum.accuracy.Accuracy, optional
        What the run asks of θ (a step whose error estimate leaves theta_tol is refused).
    elastic_rotation : float, optional
        The elastic rotation per unit drive torque the estimate charges [rad/(N m)]; default
        the rod's as a cantilever under an end moment, L / (2 E I) (`body.beam`), an upper
        bound (fidelity auto passes the modal tip compliance over ℓ instead).
    mesh : ngsolve.Mesh, optional
        The body's mesh (`body.geometry.make_mesh` by default).
    """

    fidelity_name = "rigid"

    def __init__(self, params: PendulumParams, theta0: float = 0.0, omega0: float = 0.0,
                 accuracy: Accuracy | None = None, elastic_rotation: float | None = None,
                 mesh=None):
        from .body.beam import bending_stiffness, rod_length
        from .body.geometry import SpaceCheck, make_mesh
        self.p = params.validate()
        theta0, omega0 = check_initial(theta0, omega0)
        self.accuracy = accuracy or Accuracy()
        self.rigid = RigidProperties.from_mesh(mesh if mesh is not None else make_mesh(self.p),
                                               self.p)
        self.space = SpaceCheck.of(self.p, self.rigid)
        self.elastic_rotation = (rod_length(self.p) / (2.0 * bending_stiffness(self.p))
                                 if elastic_rotation is None else float(elastic_rotation))
        self._ode = RigidPendulum(self.rigid, theta0, omega0)
        self.reset()

    def reset(self):
        """Back to (θ0, ω0) at t = 0, no work done."""
        self._ode.reset()
        self._Mz_last = 0.0
        self._work = 0.0
        self._peak_torque = self._excursion = 0.0

    @property
    def error_estimate(self) -> float:
        """|θ − converged θ| so far, estimated [rad]: the elastic rotation of the largest torque
        so far (and of gravity's sag, `body.beam.static_deflection`, with gravity on) and the
        mesh's mass-property error times the largest |θ − θ0|."""
        from .body.beam import rod_length, static_deflection
        sag = static_deflection(self.p) / rod_length(self.p) if self.p.gravity else 0.0
        return self.elastic_rotation * self._peak_torque + sag + \
            self.space.rate * self._excursion

    @property
    def t(self) -> float:
        """Time [s]."""
        return self._ode.t

    @property
    def theta(self) -> float:
        """Angle [rad], unwrapped."""
        return self._ode.theta

    @property
    def omega(self) -> float:
        """Angular velocity [rad/s]."""
        return self._ode.omega

    @property
    def alpha(self) -> float:
        """Angular acceleration under the held torque [rad/s²]."""
        return float(self.rigid.alpha(self.theta, self._Mz_last))

    def energy(self) -> dict:
        """Kinetic, strain (0), gravity and total energy [J], the drive's work [J] and the
        dissipated energy (0: a rigid body has nothing to damp)."""
        kin = 0.5 * self.rigid.inertia * self.omega ** 2
        total = float(self.rigid.energy(self.theta, self.omega))
        return {"kinetic": kin, "strain": 0.0, "gravity": total - kin, "total": total,
                "work": self._work, "dissipated": 0.0}

    def max_von_mises(self) -> float:
        """A rigid body has no stress: NaN."""
        return math.nan

    def tip_deflection(self) -> float:
        """A rigid body does not deflect: 0 [m]."""
        return 0.0

    def root_strain(self) -> float:
        """A rigid body does not strain: 0 [-]."""
        return 0.0

    @property
    def modal(self):
        """No elastic mode: f1 = inf, tip compliance 0."""
        from .body.modes import ModalProperties
        return ModalProperties(f1=math.inf, tip_compliance=0.0)

    def get_state(self) -> RigidState:
        """A copy of the state (`RigidState`)."""
        t, th, om = self._ode.get_state()
        return RigidState(t, th, om, self._Mz_last, self._work, self._peak_torque,
                          self._excursion)

    def set_state(self, s: RigidState):
        """Restore a state of `get_state`."""
        self._ode.set_state((s.t, s.theta, s.omega))
        self._Mz_last, self._work = s.Mz_last, s.work
        self._peak_torque, self._excursion = s.peak_torque, s.excursion

    def _set_time(self, t: float):
        self._ode.t = t

    def _step(self, Mz: float, dt: float):
        th = self._ode.theta
        self._ode.step(Mz, dt)
        self._work += Mz * (self._ode.theta - th)  # constant torque: W = Mz Δθ
        self._Mz_last = Mz
        self._peak_torque = max(self._peak_torque, abs(Mz))
        self._excursion = max(self._excursion, abs(self._ode.theta - self._ode.theta0))
