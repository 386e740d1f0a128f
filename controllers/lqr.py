"""Gravity feed-forward plus LQR state feedback with integral action.

The pendulum I θ'' = Mz − m g ℓ sin θ is held at θ_ref by the feed-forward torque m g ℓ sin θ_ref;
the deviation δ = (θ − θ_ref, ω) obeys, linearised about that equilibrium,

    δ' = [[0, 1], [−m g ℓ cos θ_ref / I, 0]] δ + [0, 1/I]ᵀ δMz.

This model is discretised with `control.c2d` (zero-order hold, the torque is held over each
sample) and augmented by the summed error z[k+1] = z[k] + dt·(θ − θ_ref), so that a mismatch in
m, ℓ or the FEM's elasticity leaves no steady-state error. `control.dlqr` gives the gain K of
u = m g ℓ sin θ_ref − K (θ − θ_ref, ω, z).

Weights follow Bryson's rule (Q_ii = 1/x_i,max², R = 1/u_max²) with the maxima derived from the
step and the torque budget (`bryson_weights`), so no weight is typed in.
The integral only runs inside the settling band around the setpoint and is frozen while the
torque saturates and integrating would push it deeper (conditional integration anti-windup).
"""
from __future__ import annotations

import math

import control
import numpy as np


def linearized_model(props, theta_ref: float) -> control.StateSpace:
    """Continuous (θ − θ_ref, ω) model about θ_ref, input δMz [N m], both states as outputs."""
    stiffness = props.mass * props.g * props.l_com * math.cos(theta_ref)
    a = np.array([[0.0, 1.0], [-stiffness / props.inertia, 0.0]])
    b = np.array([[0.0], [1.0 / props.inertia]])
    return control.ss(a, b, np.eye(2), np.zeros((2, 1)))


def augmented_discrete_model(props, theta_ref: float, dt: float):
    """(A, B) of the c2d model augmented by the summed angle error z, state (δθ, ω, z)."""
    sysd = control.c2d(linearized_model(props, theta_ref), dt, method="zoh")
    a = np.zeros((3, 3))
    a[:2, :2] = sysd.A
    a[2, 0], a[2, 2] = dt, 1.0
    b = np.zeros((3, 1))
    b[:2, 0] = np.asarray(sysd.B)[:, 0]
    return a, b


def bryson_weights(props, theta0: float, theta_ref: float, u_max: float, settle_time: float,
                   band: float):
    """Bryson's rule Q = diag(1/δθ², 1/ω², 1/z²), R = 1/δu² with the admissible sizes

    δθ = |θ_ref − θ0| (the step itself), ω = the peak rate of a smooth rest-to-rest move over the
    step in `settle_time` T (1.5 δθ/T), z = band·T (an error of the size of the settling band held
    for T: the integral is meant to remove small residuals, not to drive the step), δu = the torque
    margin left after the feed-forward.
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

    props: rigid mass properties (m, I, ℓ, g) of the pendulum, e.g. the FMU's mesh.
    theta_ref: design setpoint [rad] (linearisation point); dt: sample time [s]; u_max: torque
    saturation [N m]. Q, R: LQR weights on (δθ, ω, z) and δMz; by default Bryson's rule
    (`bryson_weights`) for a step from theta0 settling in `settle_time` s into a band of
    `band_fraction`·|step| (2 %, the usual settling band).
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
        self.A, self.B = augmented_discrete_model(props, theta_ref, self.dt)
        K, _, poles = control.dlqr(self.A, self.B, self.Q, self.R)
        self.K = np.asarray(K)[0]
        self.closed_loop_poles = poles  # of the augmented linear discrete loop (no saturation)
        self.reset()

    def reset(self):
        self.z = 0.0

    def feed_forward(self, theta_ref: float) -> float:
        """Gravity moment at the setpoint m g ℓ sin θ_ref [N m]."""
        return float(self.props.gravity_moment(theta_ref))

    def update(self, theta_ref: float, theta: float, omega: float) -> float:
        err = theta - theta_ref
        v = self.feed_forward(theta_ref) - float(self.K @ np.array([err, omega, self.z]))
        u = min(max(v, -self.u_max), self.u_max)
        # conditional integration: inside the band, and never deeper into saturation
        dz = self.dt * err
        pushes = -self.K[2] * dz
        if abs(err) <= self.band and (u == v or (v > u and pushes < 0) or (v < u and pushes > 0)):
            self.z += dz
        return u
