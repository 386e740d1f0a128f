"""Flexibility-aware LQR with a one-period moving-average input shaper on the torque.

The design chosen for the flexible-link scene, and why:
- The FEM body has no structural damping (the energy-momentum integrator keeps the elastic
  energy), so every mode the torque excites rings for ever; the residual vibration is set by the
  torque's spectrum at the modes, |U(f_n)|, once the torque stops changing.
- The shaper S(z) = Σ w_i z⁻ⁱ averages the commanded torque over one period T1 = 1/f1 of the
  first mode (the FMU's `f1`): a uniform distribution of impulses, the limit of ZV shapers. Its
  frequency response, sin(π f T1)/(π f T1) for the continuous average, vanishes at f1 (and 2f1,
  3f1, ...), so the first mode is not excited whatever the controller commands, and falls off as
  f1/(π f) above, which also quiets the higher modes (63, 77, 172 Hz on the soft body) that a
  one-mode model does not know.
- It is placed after the saturation: the applied torque is a convex combination of saturated
  commands, so it never exceeds the limit, and it is what the FMU (and the record) gets.
- The LQR is designed on the rigid model augmented with the shaper's delay line (the pending
  torques are states), so it accounts for the shaper's delay of about T1/2 instead of suffering
  it; same Bryson weights, integral action and anti-windup as `controllers.lqr.LQR`.
- Why not feedback of the measured tip deflection (`controllers.flex.FlexLQR`): it damps the
  first mode on the one-mode model, but in the FEM loop the measured δ also carries the higher,
  undamped modes, and the non-collocated feedback destabilised them (spillover; measured, see
  README). The shaper uses θ and ω only, which the modes do not move.

Taps: L = 1/(f1 dt) samples; w_i = 1/L for i < ⌊L⌋ and w_⌊L⌋ = (L − ⌊L⌋)/L, summing to 1.
"""
from __future__ import annotations

import math

import control
import numpy as np

from .lqr import LQR, linearized_model


def moving_average_taps(f1: float, dt: float) -> np.ndarray:
    """Taps of the one-period moving average [-], sum 1, length ⌈1/(f1 dt)⌉ (f1 [Hz], dt [s])."""
    if not (math.isfinite(f1) and f1 > 0 and dt > 0):
        raise ValueError(f"need a finite first frequency f1 > 0, got {f1!r} Hz")
    length = 1.0 / (f1 * dt)
    if length < 2.0:
        raise ValueError(f"the mode period 1/f1 = {1 / f1:.4g} s spans fewer than two samples of "
                         f"{dt:g} s: sample faster")
    n = int(math.floor(length))
    frac = length - n
    taps = np.full(n + (1 if frac > 1e-9 else 0), 1.0 / length)
    if frac > 1e-9:
        taps[-1] = frac / length
    return taps


def shaper_response(taps, f, dt: float) -> np.ndarray:
    """Frequency response S(e^{j2πf dt}) of the taps at frequencies f [Hz]."""
    z = np.exp(-2j * math.pi * np.outer(np.atleast_1d(f), np.arange(len(taps))) * dt)
    return z @ np.asarray(taps)


def shaped_model(props, theta_ref: float, dt: float, taps):
    """(A, B) of the c2d rigid model + summed error + the shaper's delay line.

    State (δθ, ω, z, u_{k−1}, ..., u_{k−N}) with N = len(taps) − 1 (the past commanded torque
    deviations [N m]); input the commanded deviation u_k; the plant gets Σ taps_i u_{k−i}.
    """
    sysd = control.c2d(linearized_model(props, theta_ref), dt, method="zoh")
    ad, bd = np.asarray(sysd.A), np.asarray(sysd.B)[:, 0]
    n = len(taps) - 1
    a = np.zeros((3 + n, 3 + n))
    b = np.zeros((3 + n, 1))
    a[:2, :2] = ad
    a[:2, 3:] = np.outer(bd, taps[1:])
    b[:2, 0] = bd * taps[0]
    a[2, 0], a[2, 2] = dt, 1.0
    if n:
        b[3, 0] = 1.0
        a[4:, 3:-1] = np.eye(n - 1)
    return a, b


class ShapedLQR(LQR):
    """Gravity feed-forward + LQR on the rigid model with the moving-average shaper at f1.

    props: rigid mass properties; f1 [Hz]: the FMU's first elastic frequency; theta_ref [rad],
    dt [s], u_max [N m], theta0 [rad], settle_time [s], band_fraction: as LQR.
    `update(theta_ref, theta, omega)` returns the applied (shaped) torque [N m].
    """

    def __init__(self, props, f1: float, theta_ref: float, dt: float, u_max: float,
                 theta0: float = 0.0, settle_time: float = 2.0, band_fraction: float = 0.02):
        self.taps = moving_average_taps(f1, dt)
        super().__init__(props, theta_ref, dt, u_max, theta0=theta0, settle_time=settle_time,
                         band_fraction=band_fraction)
        self.f1 = float(f1)
        self.rigid_K = self.K
        self.A, self.B = shaped_model(props, theta_ref, self.dt, self.taps)
        q = np.zeros_like(self.A)
        q[:3, :3] = self.Q
        self.Q = q
        K, _, poles = control.dlqr(self.A, self.B, self.Q, self.R)
        self.K = np.asarray(K)[0]
        self.closed_loop_poles = poles
        self.reset()

    def reset(self):
        self.z = 0.0
        self.history = np.zeros(len(self.taps) - 1)  # past commanded deviations [N m]

    def update(self, theta_ref: float, theta: float, omega: float) -> float:
        ff = self.feed_forward(theta_ref)
        err = theta - theta_ref
        v = ff - float(self.K @ np.concatenate([[err, omega, self.z], self.history]))
        u = min(max(v, -self.u_max), self.u_max)
        dz = self.dt * err
        pushes = -self.K[2] * dz
        if abs(err) <= self.band and (u == v or (v > u and pushes < 0) or (v < u and pushes > 0)):
            self.z += dz
        applied = ff + self.taps[0] * (u - ff) + float(self.taps[1:] @ self.history)
        if len(self.history):
            self.history = np.concatenate([[u - ff], self.history[:-1]])
        return min(max(applied, -self.u_max), self.u_max)  # round-off only: a convex combination
