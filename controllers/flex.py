"""Flexibility-aware LQR: rigid + one-mode model, tip-deflection estimator, integral action.

Why this design and not a notch or an input shaper: the FEM body has no structural damping (the
energy-momentum integrator conserves the elastic energy), so whatever the swing excites in the
first mode rings for ever. A notch on the torque or a ZV shaper on the reference only avoids
*exciting* the mode, and neither survives the saturated, sampled torque of a fast swing (the
saturation re-creates the torque steps the notch removed; the shaper shapes the reference, not
the feedback torque). Feeding back the measured tip deflection adds the damping the body lacks,
so any residual vibration decays, whatever excited it.

Model (the FMU's calculated parameters, `fmu_pendulum.body.modes.ModalProperties`): the mean-axis
rotation and the first mode are decoupled,

    I θ'' = Mz − m g ℓ sin θ,      δ'' + Ω₁² δ = Ω₁² κ Mz,      Ω₁ = 2π f1,

with δ the tip deflection [m] and κ the tip compliance [m/(N m)]. Linearised about θ_ref and
discretised with `control.c2d` (zero-order hold), augmented by the summed error z, the state is
x = (θ − θ_ref [rad], ω [rad/s], δ [m], δ' [m/s], z [rad s]); `control.dlqr` gives u = u_ff − K x.

θ and ω are measured (FMU outputs); (δ, δ') come from a steady-state Kalman filter (`control.dlqe`)
on the mode driven by the applied torque, measuring δ_meas = δ + d with a constant bias d: the
quasi-static deflection that gravity and the hinge load give and the one-mode model does not (it
is not fed back). Bryson weights as in `controllers.lqr`, plus δ_max = vib_fraction·|κ|·u_margin
(a tenth of the quasi-static tip deflection the torque budget can make) and δ'_max = Ω₁ δ_max.
"""
from __future__ import annotations

import math

import control
import numpy as np

from .lqr import LQR, bryson_weights


def rigid_mode_model(props, f1: float, kappa: float, theta_ref: float) -> control.StateSpace:
    """Continuous rigid + one-mode model about θ_ref: state (δθ, ω, δ, δ'), input δMz [N m],
    outputs (δθ, ω, δ)."""
    w2 = (2.0 * math.pi * f1) ** 2
    stiffness = props.mass * props.g * props.l_com * math.cos(theta_ref)
    a = np.zeros((4, 4))
    a[0, 1], a[1, 0], a[2, 3], a[3, 2] = 1.0, -stiffness / props.inertia, 1.0, -w2
    b = np.array([[0.0], [1.0 / props.inertia], [0.0], [w2 * kappa]])
    c = np.zeros((3, 4))
    c[0, 0] = c[1, 1] = c[2, 2] = 1.0
    return control.ss(a, b, c, np.zeros((3, 1)))


def augmented_flex_model(props, f1, kappa, theta_ref, dt):
    """(A, B) of the c2d rigid + one-mode model augmented by z, state (δθ, ω, δ, δ', z)."""
    sysd = control.c2d(rigid_mode_model(props, f1, kappa, theta_ref), dt, method="zoh")
    a = np.zeros((5, 5))
    a[:4, :4] = sysd.A
    a[4, 0], a[4, 4] = dt, 1.0
    b = np.zeros((5, 1))
    b[:4, 0] = np.asarray(sysd.B)[:, 0]
    return a, b


def flex_weights(props, f1, kappa, theta0, theta_ref, u_max, settle_time, band,
                 vib_fraction=1.0):
    """Bryson Q (5×5, on δθ, ω, δ, δ', z) and R: the rigid LQR's, plus the mode's sizes."""
    q3, r = bryson_weights(props, theta0, theta_ref, u_max, settle_time, band)
    margin = 1.0 / math.sqrt(r[0, 0])
    d_max = vib_fraction * abs(kappa) * margin
    q = np.zeros((5, 5))
    q[np.ix_([0, 1, 4], [0, 1, 4])] = q3
    q[2, 2] = 1.0 / d_max ** 2
    q[3, 3] = 1.0 / (2.0 * math.pi * f1 * d_max) ** 2
    return q, r


def mode_estimator(a_mode, b_mode, kappa, u_max, noise_fraction=1e-3, bias_fraction=1e-2):
    """Steady-state Kalman filter of (δ, δ', d) from δ_meas = δ + d, the torque known.

    Noise sizes relative to the quasi-static deflection of the full torque |κ| u_max: measurement
    σ_v = noise_fraction of it, a random-walk bias σ_d = bias_fraction of it per sample, and a
    torque disturbance of 5 % of u_max entering like the torque. Returns (A_e, B_e, C_e, M) with M
    the filter (current-estimate) gain: x̂ = x̂⁻ + M (y − C_e x̂⁻).
    """
    scale = abs(kappa) * u_max
    a_e = np.zeros((3, 3))
    a_e[:2, :2], a_e[2, 2] = a_mode, 1.0
    b_e = np.zeros((3, 1))
    b_e[:2, 0] = b_mode
    c_e = np.array([[1.0, 0.0, 1.0]])
    g = np.zeros((3, 2))
    g[:2, 0], g[2, 1] = b_mode, 1.0
    qn = np.diag([(0.05 * u_max) ** 2, (bias_fraction * scale) ** 2])
    rn = np.array([[(noise_fraction * scale) ** 2]])
    _, p, _ = control.dlqe(a_e, g, c_e, qn, rn)
    m = p @ c_e.T @ np.linalg.inv(c_e @ p @ c_e.T + rn)
    return a_e, b_e, c_e, m


class FlexLQR(LQR):
    """Gravity feed-forward + LQR on (θ, ω, δ̂, δ̂', z) with the tip-deflection estimator.

    props: rigid mass properties; f1 [Hz] and kappa [m/(N m)]: the FMU's `f1`, `tip_compliance`;
    theta_ref [rad], dt [s], u_max [N m], settle_time [s], band_fraction: as `controllers.lqr.LQR`.
    `update(theta_ref, theta, omega, tip_deflection=δ [m])` once per sample.
    """

    measurements = ("tip_deflection",)

    def __init__(self, props, f1: float, kappa: float, theta_ref: float, dt: float,
                 u_max: float, theta0: float = 0.0, settle_time: float = 2.0,
                 band_fraction: float = 0.02, vib_fraction: float = 10.0):
        if not (math.isfinite(f1) and f1 > 0 and kappa != 0.0):
            raise ValueError(f"no elastic mode to design for (f1 {f1!r} Hz, kappa {kappa!r})")
        if not math.isfinite(u_max):
            raise ValueError("the flexible design needs a finite torque budget u_max")
        self.f1, self.kappa = float(f1), float(kappa)
        step = abs(theta_ref - theta0)
        band = band_fraction * step
        Q, R = flex_weights(props, f1, kappa, theta0, theta_ref, u_max, settle_time, band,
                            vib_fraction)
        super().__init__(props, theta_ref, dt, u_max, Q=Q[np.ix_([0, 1, 4], [0, 1, 4])], R=R,
                         theta0=theta0, settle_time=settle_time, band_fraction=band_fraction)
        self.rigid_K = self.K  # the rigid LQR of the same weights (for comparison only)
        self.Q = Q
        self.A, self.B = augmented_flex_model(props, f1, kappa, theta_ref, self.dt)
        K, _, poles = control.dlqr(self.A, self.B, self.Q, self.R)
        self.K = np.asarray(K)[0]
        self.closed_loop_poles = poles
        self.A_e, self.B_e, self.C_e, self.M = mode_estimator(
            self.A[2:4, 2:4], self.B[2:4, 0], kappa, u_max)
        self.estimator_poles = np.linalg.eigvals(self.A_e - self.A_e @ self.M @ self.C_e)
        self.reset()

    def reset(self):
        self.z = 0.0
        self.x_pred = np.zeros(3)  # a priori estimate of (δ, δ', d)

    def update(self, theta_ref: float, theta: float, omega: float,
               tip_deflection: float = 0.0) -> float:
        xe = self.x_pred + self.M[:, 0] * (tip_deflection - float(self.C_e[0] @ self.x_pred))
        err = theta - theta_ref
        x = np.array([err, omega, xe[0], xe[1], self.z])
        v = self.feed_forward(theta_ref) - float(self.K @ x)
        u = min(max(v, -self.u_max), self.u_max)
        dz = self.dt * err
        pushes = -self.K[4] * dz
        if abs(err) <= self.band and (u == v or (v > u and pushes < 0) or (v < u and pushes > 0)):
            self.z += dz
        # the mode is driven by the torque actually applied, δMz = u − (the equilibrium torque)
        self.x_pred = self.A_e @ xe + self.B_e[:, 0] * (u - self.feed_forward(theta_ref))
        return u


def loop_at_input(ctrl) -> control.StateSpace:
    """Loop transfer L(z) broken at the plant input, on the design's rigid + one-mode model for
    FlexLQR (estimator included) or on the rigid model for LQR: u_in → K x (negative feedback)."""
    a, b, k, dt = ctrl.A, ctrl.B, ctrl.K, ctrl.dt
    if not isinstance(ctrl, FlexLQR):
        return control.ss(a, b, k.reshape(1, -1), 0.0, dt)
    # plant + integrator s = (δθ, ω, δ, δ', z), estimator a-priori state x̂⁻ (δ, δ', d)
    m, c_e = ctrl.M[:, 0], ctrl.C_e[0]
    # current estimate x̂ = (I − M C_e) x̂⁻ + M δ (the linear model has no bias: δ_meas = δ)
    proj = np.eye(3) - np.outer(m, c_e)
    sel = np.zeros((3, 5))
    sel[:, 2] = m
    f = np.zeros((8, 8))
    f[:5, :5] = a
    f[5:, :5] = ctrl.A_e @ sel
    f[5:, 5:] = ctrl.A_e @ proj
    g = np.concatenate([b[:, 0], ctrl.B_e[:, 0]]).reshape(-1, 1)
    # K x with x = (δθ, ω, x̂_δ, x̂_δ', z)
    h = np.zeros((1, 8))
    h[0, [0, 1, 4]] = k[[0, 1, 4]]
    h[0, :5] += k[2] * sel[0] + k[3] * sel[1]
    h[0, 5:] = k[2] * proj[0] + k[3] * proj[1]
    return control.ss(f, g, h, 0.0, dt)


def margins(ctrl, n: int = 20_000) -> dict:
    """Margins of the discrete loop L = `loop_at_input(ctrl)` on a dense grid of n frequencies,
    logarithmic from 1e-3 rad/s to Nyquist (python-control's frequency response).

    The loops have a double integrator and the integral action, so they are conditionally
    stable (the phase is near -180 deg below crossover) and the classic margins depend on which
    crossing one picks; `control.stability_margins` returned crossings that changed with the 7th
    digit of the mass here. Reported: stability_margin min |1 + L| [-] (the distance of the
    Nyquist curve to -1, robust), phase_margin_deg the smallest 180 − |∠L| over the gain
    crossovers |L| = 1 [deg], gain_margin_db the upper gain margin 20 log10(1/|L|) at the phase
    crossovers with |L| < 1 [dB] (inf if there is none).
    """
    loop = loop_at_input(ctrl)
    w = np.logspace(-3, math.log10(math.pi / loop.dt), n)
    resp = np.asarray(loop(np.exp(1j * w * loop.dt))).reshape(-1)
    mag, ang = np.abs(resp), np.angle(resp)
    cross_g = np.nonzero(np.diff(np.sign(mag - 1.0)))[0]
    pm = [180.0 - abs(math.degrees(ang[i])) for i in cross_g]
    cross_p = np.nonzero((np.diff(np.sign(resp.imag)) != 0) & (resp.real[:-1] < 0))[0]
    gm = [-20.0 * math.log10(mag[i]) for i in cross_p if mag[i] < 1.0]
    return {"gain_margin_db": min(gm) if gm else math.inf,
            "phase_margin_deg": min(pm) if pm else math.inf,
            "stability_margin": float(np.abs(1.0 + resp).min())}
