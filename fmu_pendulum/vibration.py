"""The full model's excited-body step rule: refine the internal step while the first elastic mode
vibrates on a spinning body.

The 0.01 s step resolves the rigid swing and the quasi-static deformation, not the free vibration
of a soft or slender body: a torque jump on `soft_torque` (E = 1e8, first mode 20.6 Hz) starts a
vibration the undamped body keeps, and while the body spins, that vibration and the rotation
exchange energy through the centrifugal and Coriolis terms. There the default step puts θ 9.6e-3
rad off the converged solution, while the same vibration on a body held still (`soft_hold`) or a
slow swing (`soft`) costs < 1e-4. The rule measures that coupling at the start of every
communication step from the state alone (no extra solve):

    Q = (E₁ / m g₀ ℓ) · ω² / Ω₁ · min(1, e(Ω₁ h) · Ω₁ · 1 s)     [rad/s]

* E₁ = ½ q̇² + ½ Ω₁² (q − q_s)²: the first mode's vibration energy about its quasi-static
  deflection q_s = φ₁ᵀ f / Ω₁² under the upcoming loads (drive torque, body-frame gravity,
  centrifugal; the Euler force is orthogonal to φ₁ in the mean-axis frame), with q = φ₁ᵀ M u_body
  and q̇ = φ₁ᵀ M u̇_body from the co-rotated displacement and the last stage's rate;
* ω² / Ω₁: the scale of the spin–vibration coupling (zero on a body held still, small for a
  mode far above the spin);
* e(Ω₁ h): the relative phase error of the unrefined composition on a linear oscillator of the
  first mode (exact for the midpoint rule: a rotation by 2·atan(γΩ₁h/2) per stage γh), so a
  resolved mode (very_soft, Ω₁h = 0.41) weighs little.

Measured at the defaults (H = 0.01, 1 s; probes of this session, the flex_cost table in
docs/benchmarks.md): the scenes that meet 1e-4 rad without refinement have Q ≤ 1.6e-3
(slender_torque's maximum; median 8.5e-5), very_soft ≤ 1.2e-3, soft ≤ 4.2e-4, steel_torque ≤ 2e-7;
the two that do not have medians of 1.7e-3 (slender_2mm_torque, 1.5e-3 at its first step) and
~1e-2 (soft_torque). The refinement switches on above EXCITED_COUPLING and off below
EXCITED_RELEASE (hysteresis: Q passes through zero twice per vibration period); the state
carries the flag, so replays are bit for bit. While on, the communication step is taken in
internal steps of at most EXCITED_DT with Suzuki's composition. Why it must be on from the first
step: a run that starts coarse keeps the wrong vibration phase (slender_2mm_torque refined from
its fourth step: 1.0e-4 rad and 7 rejected steps; from the first: 4.8e-5 and none). EXCITED_DT
from suzuki4 on soft_torque's default mesh: 0.005 / 0.0033 / 0.0025 / 0.0017 s are 1.1e-3 /
2.0e-4 / 7.4e-5 / 2.2e-5 rad off 0.00125 s (fourth order); on the 2 mm rod 0.0025 s is 9.9e-5 off.
Against the converged references (twice-finer mesh): soft_torque 9.6e-3 -> 4.1e-5 rad at ~5x the
cost, slender_2mm_torque 3.1e-4 -> 4.8e-5 at ~0.7x (the refined steps converge without the
default step's rejections). With EXCITED_COUPLING at 1e-3 the rule also refines 10 % of
slender_torque's steps (+30-50 % cost, θ unchanged at 5.8e-5) and 5 of very_soft's 200
(benchmarks/results/excited_rule.md: every scene with the rule on and off).

Bodies whose cantilever estimate of the first frequency (beam.py, 4-6x below the pinned body's
Ω₁ on the scenes) exceeds GATE_OMEGA skip the check and never compute the mode: the steel
default (estimate 1,400 rad/s, Ω₁ = 5,940) has Q ≤ 2e-7 under ±2 N m, four decades below.
"""
from __future__ import annotations

import functools
import math

from .beam import cantilever_frequency
from .corotation import rotate_by

EXCITED_COUPLING = 1e-3  # Q above which the step is refined [rad/s]
EXCITED_RELEASE = 2e-4   # ... and below which a refined run goes back to the default step
EXCITED_DT = 0.0017      # largest internal step while refined [s]
GATE_OMEGA = 1000.0      # cantilever frequency estimate above which the rule is off [rad/s]
PHASE_HORIZON = 1.0      # the phase error's horizon in Q [s]
SPIN_LOOKAHEAD = 0.25    # Q takes the spin rate the held torque builds up within this [s]


def phase_error(gammas, x: float) -> float:
    """Relative phase error of the composition with stage fractions `gammas` of the midpoint
    rule on ÿ + Ω² y = 0 at x = Ω h [-]."""
    return abs(1.0 - sum(2.0 * math.atan(0.5 * g * x) for g in gammas) / x)


class FirstModeMonitor:
    """Q of the module docstring for a full model's state; the first mode is computed on first
    use (`modes.compute_basis`, 0.1-0.3 s on the default meshes)."""

    def __init__(self, model):
        self.m = model
        self.active = cantilever_frequency(model.p) <= GATE_OMEGA

    @functools.cached_property
    def _mode(self):
        m = self.m
        basis = m.modes
        phi = basis.Phi[:, 0]
        w1 = 2.0 * math.pi * float(basis.frequencies[0])
        Mphi = m._M @ phi
        b_drive = float(phi @ m.ops.f_torque)
        b_centrifugal = float(Mphi @ m._X)
        return phi, Mphi, w1, b_drive, b_centrifugal

    def energy(self, state, omega: float, Mz: float) -> float:
        """E₁ [J] of the state with the torque Mz [N m] held over the next step."""
        m = self.m
        phi, Mphi, w1, b_drive, b_cf = self._mode
        nV = m.nV
        u_body = rotate_by(m._X + state.u[:nV], -state.theta) - m._X
        q = float(Mphi @ u_body)
        qd = 0.0 if state.du_bar is None else float(Mphi @ state.du_bar[:nV])
        load = omega * omega * b_cf
        phi_world = None
        if m._f_grav is not None:
            phi_world = rotate_by(phi, state.theta)  # φᵀ R(−θ) f = (R(θ) φ)ᵀ f
            load += float(phi_world @ m._f_grav)
        if m.p.follower:
            load += Mz * b_drive
        elif Mz != 0.0:
            phi_world = rotate_by(phi, state.theta) if phi_world is None else phi_world
            load += Mz * float(phi_world @ m.ops.f_torque)
        q_s = load / (w1 * w1)
        return 0.5 * qd * qd + 0.5 * w1 * w1 * (q - q_s) ** 2

    def coupling(self, state, omega: float, alpha: float, Mz: float, h: float, gammas) -> float:
        """Q [rad/s] for a step of internal steps h [s] of the composition `gammas`, at the
        spin rate ω [rad/s] or the one the rigid acceleration α [rad/s²] reaches within
        SPIN_LOOKAHEAD, whichever is larger."""
        if not self.active:
            return 0.0
        w1 = self._mode[2]
        phase = min(1.0, phase_error(gammas, w1 * h) * w1 * PHASE_HORIZON)
        spin = max(abs(omega), abs(omega + alpha * SPIN_LOOKAHEAD))
        return self.energy(state, omega, Mz) / self.m.mgl * spin * spin / w1 * phase
