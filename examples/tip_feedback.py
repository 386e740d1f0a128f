"""The rejected tip-feedback design, archived: LQR on the rigid + one-mode model with a
tip-deflection estimator and integral action.

    python examples/tip_feedback.py --scene soft --controller tipfb --duration 1

runs it in the experiment of `controllers.experiment` (every option of that command applies; the
designs offered are the experiment's plus ``tipfb``). It was rejected for the flexible link: in
the FEM loop the measured tip deflection also carries the higher, undamped modes, which the
non-collocated feedback destabilises (spillover; docs/guide/flexible_link.md, where its
measured run is the last row of the table). The chosen design is the shaped LQR,
`controllers.design.shaped`.

Why it was tried: the FEM body has no structural damping (the energy-momentum integrator
conserves the elastic energy), so whatever the swing excites in the first mode rings for ever.
Feeding back the measured tip deflection adds the damping the body lacks, so on the one-mode
model any residual vibration decays, whatever excited it.

Model (the FMU's calculated parameters f1 and tip_compliance): the mean-axis rotation and the
first mode are decoupled,

    I θ'' = Mz − m g ℓ sin θ,      δ'' + Ω₁² δ = Ω₁² κ Mz,      Ω₁ = 2π f1,

with δ the tip deflection [m] and κ the tip compliance [m/(N m)]. Linearised about θ_ref and
discretised with zero-order hold, augmented by the summed error z
(`controllers.design.discrete.discretize_with_integral`), the state is
x = (θ − θ_ref [rad], ω [rad/s], δ [m], δ' [m/s], z [rad s]); `control.dlqr` gives u = u_ff − K x.

θ and ω are measured (FMU outputs); (δ, δ') come from a steady-state Kalman filter (`control.dlqe`)
on the mode driven by the applied torque, measuring δ_meas = δ + d with a constant bias d: the
quasi-static deflection that gravity and the hinge load give and the one-mode model does not (it
is not fed back). Bryson weights as in `controllers.design.lqr`, plus δ_max = vib_fraction·|κ|·
u_margin and δ'_max = Ω₁ δ_max.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import control
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # this checkout's controllers
from controllers.design.defaults import DESIGNS, Design, has_mode  # noqa: E402
from controllers.design.discrete import discretize_with_integral, gravity_stiffness  # noqa: E402
from controllers.design.lqr import LQR, bryson_weights  # noqa: E402


def rigid_mode_model(props, f1: float, kappa: float, theta_ref: float) -> control.StateSpace:
    """Continuous rigid + one-mode model about θ_ref: state (δθ, ω, δ, δ'), input δMz [N m],
    outputs (δθ, ω, δ)."""
    w2 = (2.0 * math.pi * f1) ** 2
    stiffness = gravity_stiffness(props, theta_ref)
    a = np.zeros((4, 4))
    a[0, 1], a[1, 0], a[2, 3], a[3, 2] = 1.0, -stiffness / props.inertia, 1.0, -w2
    b = np.array([[0.0], [1.0 / props.inertia], [0.0], [w2 * kappa]])
    c = np.zeros((3, 4))
    c[0, 0] = c[1, 1] = c[2, 2] = 1.0
    return control.ss(a, b, c, np.zeros((3, 1)))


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


class TipFeedbackLQR(LQR):
    """Gravity feed-forward + LQR on (θ, ω, δ̂, δ̂', z) with the tip-deflection estimator.

    props: rigid mass properties; f1 [Hz] and kappa [m/(N m)]: the FMU's `f1`, `tip_compliance`;
    theta_ref [rad], dt [s], u_max [N m], settle_time [s], band_fraction: as
    `controllers.design.lqr.LQR`. `update(theta_ref, theta, omega, tip_deflection=δ [m])` once
    per sample.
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
        self.A, self.B = discretize_with_integral(rigid_mode_model(props, f1, kappa, theta_ref),
                                                  self.dt)
        self.A_e, self.B_e, self.C_e, self.M = mode_estimator(
            self.A[2:4, 2:4], self.B[2:4, 0], kappa, u_max)
        self.estimator_poles = np.linalg.eigvals(self.A_e - self.A_e @ self.M @ self.C_e)
        self.solve()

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
        self.integrate(err, u, v, self.K[4])
        # the mode is driven by the torque actually applied, δMz = u − (the equilibrium torque)
        self.x_pred = self.A_e @ xe + self.B_e[:, 0] * (u - self.feed_forward(theta_ref))
        return u

    def loop_at_input(self) -> control.StateSpace:
        """Loop transfer L(z) broken at the plant input, on the design's rigid + one-mode model,
        estimator included: u_in → K x (negative feedback)."""
        a, b, k, dt = self.A, self.B, self.K, self.dt
        # plant + integrator s = (δθ, ω, δ, δ', z), estimator a-priori state x̂⁻ (δ, δ', d)
        m, c_e = self.M[:, 0], self.C_e[0]
        # current estimate x̂ = (I − M C_e) x̂⁻ + M δ (the linear model has no bias: δ_meas = δ)
        proj = np.eye(3) - np.outer(m, c_e)
        sel = np.zeros((3, 5))
        sel[:, 2] = m
        f = np.zeros((8, 8))
        f[:5, :5] = a
        f[5:, :5] = self.A_e @ sel
        f[5:, 5:] = self.A_e @ proj
        g = np.concatenate([b[:, 0], self.B_e[:, 0]]).reshape(-1, 1)
        # K x with x = (δθ, ω, x̂_δ, x̂_δ', z)
        h = np.zeros((1, 8))
        h[0, [0, 1, 4]] = k[[0, 1, 4]]
        h[0, :5] += k[2] * sel[0] + k[3] * sel[1]
        h[0, 5:] = k[2] * proj[0] + k[3] * proj[1]
        return control.ss(f, g, h, 0.0, dt)


def _tip_feedback(props, theta0, theta_ref, dt, u_max, settle_time, modal):
    if not has_mode(modal):
        ctrl, info = DESIGNS["lqr"].build(props, theta0, theta_ref, dt, u_max, settle_time, modal)
        info["no_mode"] = 1.0
        return ctrl, info
    ctrl = TipFeedbackLQR(props, modal[0], modal[1], theta_ref, dt, u_max, theta0=theta0,
                          settle_time=settle_time)
    return ctrl, {"f1": ctrl.f1, "kappa": ctrl.kappa, **{f"K{i}": k for i, k in enumerate(ctrl.K)},
                  "band": ctrl.band}


TIP_FEEDBACK = Design("tipfb", "LQR with tip-deflection feedback (rejected: unstable on the soft "
                      "FEM, spillover)", _tip_feedback, modal=True)


if __name__ == "__main__":
    from controllers.experiment.cli import main

    sys.exit(main(designs={**DESIGNS, TIP_FEEDBACK.name: TIP_FEEDBACK}))
