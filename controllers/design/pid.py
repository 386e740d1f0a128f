"""PID torque controller: designed in continuous time with python-control, run as a discrete system.

The continuous controller acting on the tracking error e = θ_ref − θ [rad] is

    C(s) = Kp + Ki/s + Kd·s/(Tf·s + 1)          [N m / rad]

(filtered derivative, filter time constant Tf [s]). It is realised as a state-space system with the
state x = (integral of e, first-order filtered e), discretised with `control.c2d` at the controller
sample time, and executed one sample at a time as

    v = C x + D e,   u = sat(v),   x ← A x + B e + L (u − v),

where the last term is back-calculation anti-windup on the integral state (Åström & Hägglund):
while the torque saturates, the integral is pulled back so that v tracks u with time constant Tt
instead of winding up.

Gains for the default experiment come from pole placement on the pendulum linearised at the
setpoint (`place_pid`), not from typed-in numbers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from .discrete import gravity_stiffness


@dataclass(frozen=True)
class PIDGains:
    """Gains of C(s) = Kp + Ki/s + Kd s/(Tf s + 1).

    Parameters
    ----------
    kp : float
        Proportional gain [N m/rad].
    ki : float
        Integral gain [N m/(rad s)].
    kd : float
        Derivative gain [N m s/rad].
    tf : float
        Derivative filter time constant [s].
    """

    kp: float
    ki: float
    kd: float
    tf: float

    def transfer_function(self) -> control.TransferFunction:
        """C(s) = Kp + Ki/s + Kd s/(Tf s + 1).

        Returns
        -------
        control.TransferFunction
            From the error e [rad] to the torque [N m].
        """
        s = control.tf("s")
        return self.kp + self.ki / s + self.kd * s / (self.tf * s + 1)

    def state_space(self) -> control.StateSpace:
        """The same C(s) in the realisation x = (∫e dt, e filtered by 1/(Tf s + 1)).

        Kd s/(Tf s+1) e = (Kd/Tf)(e − x_f) with x_f' = (e − x_f)/Tf, so the integral state is
        component 0 with output weight Ki; the anti-windup acts on that component.

        Returns
        -------
        control.StateSpace
            Two states, input e [rad], output torque [N m].
        """
        a = np.diag([0.0, -1.0 / self.tf])
        b = np.array([[1.0], [1.0 / self.tf]])
        c = np.array([[self.ki, -self.kd / self.tf]])
        d = np.array([[self.kp + self.kd / self.tf]])
        return control.ss(a, b, c, d)


def linearized_pendulum(props, theta_ref: float) -> control.TransferFunction:
    """The pendulum I θ'' = Mz − m g ℓ sin θ linearised about the equilibrium θ_ref.

    Parameters
    ----------
    props, theta_ref
        As `controllers.design.discrete.linearized_model`, whose state-space model this is as a
        transfer function.

    Returns
    -------
    control.TransferFunction
        δθ/δMz = 1/(I s² + m g ℓ cos θ_ref) [rad/(N m)].
    """
    return control.tf([1.0], [props.inertia, 0.0, gravity_stiffness(props, theta_ref)])


def place_pid(props, theta_ref: float, omega_c: float, n_filter: float = 10.0) -> PIDGains:
    """PID gains placing the closed-loop poles at a triple pole −ω_c and the filter pole −N ω_c.

    With the loop C(s)·1/(I s² + c), c = m g ℓ cos θ_ref, the closed-loop characteristic polynomial
    divided by I·Tf is

        s⁴ + s³/Tf + (c Tf + Kp Tf + Kd)/(I Tf) s² + (c + Kp + Ki Tf)/(I Tf) s + Ki/(I Tf),

    so matching it to (s + ω_c)³ (s + N ω_c) fixes Tf from the s³ coefficient and then Ki, Kp, Kd
    one after the other. A triple real pole gives a well-damped response; N = 10 keeps the filter
    pole a decade above the loop so it hardly moves the dominant poles.

    Parameters
    ----------
    props : fmu_pendulum.rigid.RigidProperties
        The plant's m, I, ℓ and g.
    theta_ref : float
        Set point [rad], where the pendulum is linearised.
    omega_c : float
        Closed-loop bandwidth ω_c [rad/s].
    n_filter : float
        Filter pole at −N ω_c [-].

    Returns
    -------
    PIDGains
    """
    if not (omega_c > 0 and n_filter > 0):
        raise ValueError(f"omega_c and n_filter must be > 0, got {omega_c!r}, {n_filter!r}")
    c = gravity_stiffness(props, theta_ref)
    inertia = props.inertia
    a3, a2, a1, a0 = np.poly([-omega_c] * 3 + [-n_filter * omega_c])[1:]
    tf = 1.0 / a3
    ki = a0 * inertia * tf
    kp = a1 * inertia * tf - c - ki * tf
    kd = a2 * inertia * tf - c * tf - kp * tf
    return PIDGains(kp=kp, ki=ki, kd=kd, tf=tf)


def bandwidth_from_torque_budget(props, theta0: float, theta_ref: float, u_max: float) -> float:
    """Tuning rule for ω_c [rad/s]: the acceleration ω_c²·``|Δθ|`` of a linear response of the
    step size equals what the torque left over after holding gravity can give, (u_max − m g ℓ)/I.

    Faster would only saturate longer; slower wastes the torque the actuator has.

    Parameters
    ----------
    props : fmu_pendulum.rigid.RigidProperties
        The plant's m, I, ℓ and g.
    theta0, theta_ref : float
        The step [rad]; its size ``|Δθ|`` sets the acceleration needed.
    u_max : float
        The actuator's limit [N m]; must exceed m g ℓ.

    Returns
    -------
    float
        ω_c [rad/s].
    """
    hold = props.mass * props.g * props.l_com
    if u_max <= hold:
        raise ValueError(f"saturation {u_max:.4g} N m cannot hold the pendulum against gravity "
                         f"(m g l = {hold:.4g} N m)")
    step = abs(theta_ref - theta0)
    if step == 0.0:
        raise ValueError("setpoint equals the initial angle: no step to design for")
    return math.sqrt((u_max - hold) / props.inertia / step)


class PID:
    """Discrete PID with torque saturation and back-calculation anti-windup.

    `update(theta_ref, theta, omega)` is called once per controller sample (every `dt` seconds)
    and returns the torque [N m] to hold until the next sample; omega is unused (the derivative
    comes from the filtered error, as a sensor-only-θ PID would have it).

    Parameters
    ----------
    gains : PIDGains
        The continuous design.
    dt : float
        Sample time [s].
    u_max : float
        Torque saturation [N m].
    method : {"zoh", "tustin"}
        Discretisation of `control.c2d`.
    tracking_time : float, optional
        Anti-windup tracking time Tt [s]; default sqrt(Ti·Td) (Åström–Hägglund), at least dt.
    """

    def __init__(self, gains: PIDGains, dt: float, u_max: float = math.inf,
                 method: str = "zoh", tracking_time: float | None = None):
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"sample time must be finite and > 0, got {dt!r}")
        if not u_max > 0:
            raise ValueError(f"saturation limit must be > 0, got {u_max!r}")
        if method not in ("zoh", "tustin"):
            raise ValueError(f"method must be 'zoh' or 'tustin', got {method!r}")
        self.gains, self.dt, self.u_max = gains, float(dt), float(u_max)
        self.continuous = gains.state_space()
        self.discrete = control.c2d(self.continuous, self.dt, method=method)
        self.A, self.B = np.asarray(self.discrete.A), np.asarray(self.discrete.B)[:, 0]
        self.C, self.D = np.asarray(self.discrete.C)[0], float(self.discrete.D[0, 0])
        # Both c2d methods keep the integral as state 0 (A is diagonal with A[0,0] = 0) with
        # output weight Ki; the anti-windup below relies on that.
        assert self.A[0, 0] == 1.0 and self.A[0, 1] == 0.0 and math.isclose(self.C[0], gains.ki)
        if tracking_time is None:  # Åström–Hägglund rule Tt = sqrt(Ti·Td), Ti = Kp/Ki, Td = Kd/Kp
            tracking_time = math.sqrt(gains.kd / gains.ki) if gains.kd > 0 else gains.kp / gains.ki
        # a tracking time below one sample would overshoot the correction (|1 − dt/Tt| > 1)
        self.tracking_time = max(float(tracking_time), self.dt)
        self.L = np.zeros_like(self.B)
        self.L[0] = self.dt / (self.tracking_time * gains.ki)
        self.reset()

    def reset(self):
        """Zero the controller state (before a new run)."""
        self.x = np.zeros(len(self.B))

    def output(self, e: float) -> float:
        """Unsaturated output, without advancing the state.

        Parameters
        ----------
        e : float
            Tracking error θ_ref − θ [rad].

        Returns
        -------
        float
            v = C x + D e [N m].
        """
        return float(self.C @ self.x + self.D * e)

    def update(self, theta_ref: float, theta: float, omega: float = 0.0) -> float:
        """One sample of the controller.

        Parameters
        ----------
        theta_ref : float
            Set point [rad].
        theta : float
            Measured angle [rad].
        omega : float
            Measured rate [rad/s] (unused).

        Returns
        -------
        float
            Torque Mz [N m] to hold until the next sample, within ±u_max.
        """
        e = theta_ref - theta
        v = self.output(e)
        u = min(max(v, -self.u_max), self.u_max)
        self.x = self.A @ self.x + self.B * e + self.L * (u - v)
        return u
