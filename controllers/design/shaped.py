"""Flexibility-aware LQR with a one-period moving-average input shaper on the torque.

The design chosen for the flexible-link scene, and why:

- The FEM body has no structural damping (the energy-momentum integrator keeps the elastic
  energy), so every mode the torque excites rings for ever; the residual vibration is set by the
  torque's spectrum at the modes, ``|U(f_n)|``, once the torque stops changing.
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
  it; same Bryson weights, integral action and anti-windup as `controllers.design.lqr.LQR`.
- It measures θ and ω only, which the modes do not move: there is no feedback through the
  flexible dynamics, so nothing the one-mode model leaves out can be destabilised by it
  (examples/tip_feedback.py is the tip-deflection feedback that was rejected for that).

Taps: L = 1/(f1 dt) samples; w_i = 1/L for i < ⌊L⌋ and w_⌊L⌋ = (L − ⌊L⌋)/L, summing to 1.
"""
from __future__ import annotations

import math

import numpy as np

from .discrete import discretize_with_integral, linearized_model
from .lqr import LQR


def moving_average_taps(f1: float, dt: float) -> np.ndarray:
    """Taps of the one-period moving average.

    Parameters
    ----------
    f1 : float
        First elastic frequency [Hz]; its period must span at least two samples.
    dt : float
        Sample time [s].

    Returns
    -------
    ndarray, shape (⌈1/(f1 dt)⌉,)
        The weights [-], summing to 1.
    """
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
    """Frequency response of the shaper.

    Parameters
    ----------
    taps : array_like, shape (L,)
        The shaper's weights.
    f : float or array_like, shape (m,)
        Frequencies [Hz].
    dt : float
        Sample time [s].

    Returns
    -------
    ndarray, shape (m,)
        S(e^{j2πf dt}), complex.
    """
    z = np.exp(-2j * math.pi * np.outer(np.atleast_1d(f), np.arange(len(taps))) * dt)
    return z @ np.asarray(taps)


def shaped_model(props, theta_ref: float, dt: float, taps):
    """The design model: c2d rigid model + summed error + the shaper's delay line.

    Parameters
    ----------
    props, theta_ref
        The plant and the linearisation angle [rad], as `controllers.design.discrete`'s
        `linearized_model`.
    dt : float
        Sample time [s].
    taps : ndarray, shape (N + 1,)
        The shaper's weights.

    Returns
    -------
    A : ndarray, shape (3 + N, 3 + N)
        State (δθ, ω, z, u_{k−1}, ..., u_{k−N}): the past commanded torque deviations [N m]
        after the rigid model with integral action.
    B : ndarray, shape (3 + N, 1)
        Input: the commanded deviation u_k; the plant gets Σ taps_i u_{k−i}.
    """
    a3, b3 = discretize_with_integral(linearized_model(props, theta_ref), dt)
    bd = b3[:2, 0]
    n = len(taps) - 1
    a = np.zeros((3 + n, 3 + n))
    b = np.zeros((3 + n, 1))
    a[:3, :3] = a3
    a[:2, 3:] = np.outer(bd, taps[1:])
    b[:2, 0] = bd * taps[0]
    if n:
        b[3, 0] = 1.0
        a[4:, 3:-1] = np.eye(n - 1)
    return a, b


class ShapedLQR(LQR):
    """Gravity feed-forward + LQR on the rigid model with the moving-average shaper at f1.

    Parameters
    ----------
    props : fmu_pendulum.rigid.RigidProperties
        Rigid mass properties.
    f1 : float
        The FMU's first elastic frequency [Hz].
    theta_ref, dt, u_max, theta0, settle_time, band_fraction
        As `controllers.design.lqr.LQR`: set point [rad], sample time [s], saturation [N m],
        start [rad], settling time [s], band [-].

    Attributes
    ----------
    taps : ndarray
        The shaper's weights.
    rigid_K : ndarray, shape (3,)
        The gain of the rigid LQR with the same weights (for comparison).
    K : ndarray, shape (3 + N,)
        The gain on (δθ, ω, z, pending torques).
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
        self.solve()

    def reset(self):
        """Clear the summed error and the shaper's pending torques."""
        self.z = 0.0
        self.history = np.zeros(len(self.taps) - 1)  # past commanded deviations [N m]

    def update(self, theta_ref: float, theta: float, omega: float) -> float:
        """One sample: the LQR on (δθ, ω, z, pending torques), then the shaper.

        Parameters
        ----------
        theta_ref, theta, omega : float
            As `controllers.design.lqr.LQR.update` [rad, rad, rad/s].

        Returns
        -------
        float
            The applied (shaped) torque Mz [N m], a convex combination of saturated commands.
        """
        ff = self.feed_forward(theta_ref)
        err = theta - theta_ref
        v = ff - float(self.K @ np.concatenate([[err, omega, self.z], self.history]))
        u = min(max(v, -self.u_max), self.u_max)
        self.integrate(err, u, v, self.K[2])
        applied = ff + self.taps[0] * (u - ff) + float(self.taps[1:] @ self.history)
        if len(self.history):
            self.history = np.concatenate([[u - ff], self.history[:-1]])
        return min(max(applied, -self.u_max), self.u_max)  # round-off only: a convex combination
