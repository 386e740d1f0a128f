"""Gravity feed-forward plus LQR state feedback with integral action.

The pendulum is held at θ_ref by the feed-forward torque m g ℓ sin θ_ref; the deviation from that
equilibrium follows the linearised model of `controllers.design.discrete`, discretised with
zero-order hold and augmented by the summed error z (`discretize_with_integral`). `control.dlqr`
gives the gain K of u = m g ℓ sin θ_ref − K (θ − θ_ref, ω, z).

Weights follow Bryson's rule (Q_ii = 1/x_i,max², R = 1/u_max²) with the maxima derived from the
step and the torque budget (`bryson_weights`), so no weight is typed in.
The integral only runs inside the settling band around the setpoint and is frozen while the
torque saturates and integrating would push it deeper (conditional integration anti-windup).
"""
from __future__ import annotations

import math

import control
import numpy as np

from .discrete import discretize_with_integral, linearized_model


def bryson_weights(props, theta0: float, theta_ref: float, u_max: float, settle_time: float,
                   band: float):
    """Bryson's rule Q = diag(1/δθ², 1/ω², 1/z²), R = 1/δu² from the step and the torque budget.

    The admissible sizes: δθ = ``|θ_ref − θ0|`` (the step itself), ω = the peak rate of a smooth
    rest-to-rest move over the step in `settle_time` T (1.5 δθ/T), z = band·T (an error of the
    size of the settling band held for T: the integral is meant to remove small residuals, not
    to drive the step), δu = the torque margin left after the feed-forward.

    Parameters
    ----------
    props : fmu_pendulum.rigid.RigidProperties
        Mass properties m, I, ℓ, g.
    theta0, theta_ref : float
        Start and set point of the step [rad].
    u_max : float
        Torque saturation [N m].
    settle_time : float
        Settling time T [s] the design is sized for.
    band : float
        Settling band [rad] in which the integral runs.

    Returns
    -------
    Q : ndarray, shape (3, 3)
        Weight on (δθ, ω, z).
    R : ndarray, shape (1, 1)
        Weight on δMz.
    """
    step = abs(theta_ref - theta0)
    if step == 0.0:
        raise ValueError("setpoint equals the initial angle: no step to design for")
    margin = u_max - abs(props.mass * props.g * props.l_com * math.sin(theta_ref))
    if margin <= 0:
        raise ValueError(f"saturation {u_max:.4g} N m cannot hold the pendulum at the setpoint")
    sizes = np.array([step, 1.5 * step / settle_time, band * settle_time])
    return np.diag(1.0 / sizes ** 2), np.array([[1.0 / margin ** 2]])


class LQR:
    """Discrete gravity feed-forward + LQR with integral action; `update` once per sample.

    Parameters
    ----------
    props : fmu_pendulum.rigid.RigidProperties
        Rigid mass properties (m, I, ℓ, g) of the pendulum, e.g. the FMU's mesh.
    theta_ref : float
        Design set point [rad] (linearisation point).
    dt : float
        Sample time [s].
    u_max : float
        Torque saturation [N m].
    Q : ndarray, shape (3, 3), optional
        Weight on (δθ, ω, z); default: Bryson's rule (`bryson_weights`).
    R : ndarray, shape (1, 1), optional
        Weight on δMz; default: Bryson's rule.
    theta0 : float
        Start of the step the default weights are sized for [rad].
    settle_time : float
        Settling time [s] of the default weights.
    band_fraction : float
        Settling band as a fraction of ``|θ_ref − θ0|`` (2 %, the usual band); the integral runs
        only inside it.

    Attributes
    ----------
    A, B : ndarray
        The augmented discrete design model.
    K : ndarray, shape (3,)
        State-feedback gain on (δθ, ω, z).
    closed_loop_poles : ndarray
        Of the augmented linear discrete loop (no saturation).
    """

    def __init__(self, props, theta_ref: float, dt: float, u_max: float = math.inf,
                 Q=None, R=None, theta0: float = 0.0, settle_time: float = 2.0,
                 band_fraction: float = 0.02):
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"sample time must be finite and > 0, got {dt!r}")
        if not u_max > 0:
            raise ValueError(f"saturation limit must be > 0, got {u_max!r}")
        self.props, self.theta_design = props, float(theta_ref)
        self.dt, self.u_max = float(dt), float(u_max)
        step = abs(theta_ref - theta0)
        # integral activation zone: the summed error only builds up inside the settling band
        # (conditional integration); outside it the step is the state feedback's job, and an
        # integral of the large transient error would only be overshoot to unwind later
        self.band = band_fraction * step if step > 0 else math.inf
        if Q is None or R is None:
            budget = u_max if math.isfinite(u_max) else 3.0 * props.mass * props.g * props.l_com
            Qb, Rb = bryson_weights(props, theta0, theta_ref, budget, settle_time, self.band)
            Q = Qb if Q is None else Q
            R = Rb if R is None else R
        self.Q, self.R = np.asarray(Q, float), np.asarray(R, float)
        self.A, self.B = discretize_with_integral(linearized_model(props, theta_ref), self.dt)
        self.solve()

    def solve(self):
        """Set K and closed_loop_poles from `control.dlqr` on (A, B, Q, R), and reset."""
        K, _, poles = control.dlqr(self.A, self.B, self.Q, self.R)
        self.K = np.asarray(K)[0]
        self.closed_loop_poles = poles
        self.reset()

    def reset(self):
        """Clear the summed error z (before a new run)."""
        self.z = 0.0

    def feed_forward(self, theta_ref: float) -> float:
        """Gravity moment at the set point.

        Parameters
        ----------
        theta_ref : float
            Set point [rad].

        Returns
        -------
        float
            m g ℓ sin θ_ref [N m].
        """
        return float(self.props.gravity_moment(theta_ref))

    def integrate(self, err: float, u: float, v: float, gain: float):
        """Conditional integration of the angle error: inside the band, never deeper into
        saturation.

        Parameters
        ----------
        err : float
            θ − θ_ref [rad] of this sample.
        u, v : float
            Saturated and unsaturated torque [N m] of this sample.
        gain : float
            The gain K_z [N m/(rad s)] on z.
        """
        dz = self.dt * err
        pushes = -gain * dz
        if abs(err) <= self.band and (u == v or (v > u and pushes < 0) or (v < u and pushes > 0)):
            self.z += dz

    def update(self, theta_ref: float, theta: float, omega: float) -> float:
        """One sample of the controller.

        Parameters
        ----------
        theta_ref : float
            Set point [rad].
        theta, omega : float
            Measured angle [rad] and rate [rad/s].

        Returns
        -------
        float
            Torque Mz [N m] to hold until the next sample, within ±u_max.
        """
        err = theta - theta_ref
        v = self.feed_forward(theta_ref) - float(self.K @ np.array([err, omega, self.z]))
        u = min(max(v, -self.u_max), self.u_max)
        self.integrate(err, u, v, self.K[2])
        return u

    def loop_at_input(self) -> control.StateSpace:
        """The design loop broken at the plant input, for `controllers.design.margins`.

        Returns
        -------
        control.StateSpace
            Discrete L(z) = K (zI − A)⁻¹ B from the plant input to K x (negative feedback).
        """
        return control.ss(self.A, self.B, self.K.reshape(1, -1), 0.0, self.dt)
