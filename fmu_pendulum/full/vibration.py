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

The thresholds come from the flexible scenes at the defaults, run with the rule on and off
(benchmarks/excited_rule.py): the scenes that meet 1e-4 rad without refinement stay below
EXCITED_COUPLING for most of their steps, the two that do not (soft_torque, slender_2mm_torque)
exceed it from their first step. The refinement switches on above EXCITED_COUPLING and off
below EXCITED_RELEASE (hysteresis: Q passes through zero twice per vibration period); the state
carries the flag, so replays are bit for bit. While on, the communication step is taken in
internal steps of at most EXCITED_DT with Suzuki's composition, the step that keeps
soft_torque within 1e-4 rad of its converged reference. It must be on from the first step: a
run that starts coarse keeps the wrong vibration phase.

Bodies whose cantilever estimate of the first frequency (`body.beam`, 4-6x below the pinned
body's Ω₁ on the scenes) exceeds GATE_OMEGA skip the check and never compute the mode: the steel
default (estimate 1,400 rad/s) has Q four decades below EXCITED_COUPLING under ±2 N m.
"""
from __future__ import annotations

import functools
import math

from ..body.beam import cantilever_frequency
from ..body.corotation import rotate_by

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
    """Q of the module docstring for the states of one full model.

    Parameters
    ----------
    p : PendulumParams
        The body's parameters (the gate on the cantilever frequency estimate).
    ops : LinearOperators
        The body's operators (reference positions, drive traction per unit torque).
    mass : scipy.sparse matrix, shape (n, n)
        The mass matrix M [kg].
    gravity_load : ndarray, shape (n,), or None
        The gravity load [N] (None: gravity off).
    energy_scale : float
        m g₀ ℓ [J].
    first_mode : callable
        Returns the body's `ModalBasis` with its first normal mode; called on first use (0.1-0.3 s
        on the default meshes).
    """

    def __init__(self, p, ops, mass, gravity_load, energy_scale: float, first_mode):
        self.p, self.ops, self.M, self.f_grav = p, ops, mass, gravity_load
        self.energy_scale = energy_scale
        self._first_mode = first_mode
        self.active = cantilever_frequency(p) <= GATE_OMEGA

    @functools.cached_property
    def _mode(self):
        return mode_vectors(self.ops, self.M, self._first_mode(), 0)

    def energy(self, state, omega: float, Mz: float) -> float:
        """E₁ [J] of the full model's state (`FEMState`) with the torque Mz [N m] held over the
        next step."""
        q, qd, q_s = modal_coordinates(self, self._mode, state, omega, Mz)
        w1 = self._mode[2]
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
        return self.energy(state, omega, Mz) / self.energy_scale * spin * spin / w1 * phase


def body_displacement(X, state):
    """The co-rotated displacement R(−θ)(X + u) − X (n,) [m] of the state (`FEMState`)."""
    return rotate_by(X + state.u[: X.shape[0]], -state.theta) - X


def modal_coordinates(monitor, mode, state, omega: float, Mz: float, u_body=None) -> tuple:
    """(q, q̇, q_s) of one normal mode in the full model's state (`FEMState`): its coordinate
    q = φᵀ M u_body [kg^½ m], rate and quasi-static value under the loads of the next step
    (drive torque Mz [N m] held, body-frame gravity, centrifugal at ω [rad/s]).

    `monitor` gives p, ops and f_grav; `mode` is (φ, Mφ, Ω [rad/s], φᵀ f_torque, (Mφ)ᵀ X);
    u_body: the state's `body_displacement` where the caller has it."""
    phi, Mphi, w, b_drive, b_cf = mode
    X = monitor.ops.X
    nV = X.shape[0]
    if u_body is None:
        u_body = body_displacement(X, state)
    q = float(Mphi @ u_body)
    qd = 0.0 if state.du_bar is None else float(Mphi @ state.du_bar[:nV])
    load = omega * omega * b_cf
    phi_world = None
    if monitor.f_grav is not None:
        phi_world = rotate_by(phi, state.theta)  # φᵀ R(−θ) f = (R(θ) φ)ᵀ f
        load += float(phi_world @ monitor.f_grav)
    if monitor.p.follower:
        load += Mz * b_drive
    elif Mz != 0.0:
        phi_world = rotate_by(phi, state.theta) if phi_world is None else phi_world
        load += Mz * float(phi_world @ monitor.ops.f_torque)
    return q, qd, load / (w * w)


def mode_vectors(ops, mass, basis, i: int) -> tuple:
    """(φ, Mφ, Ω [rad/s], φᵀ f_torque, (Mφ)ᵀ X) of normal mode i of `basis` (`ModalBasis`)."""
    phi = basis.Phi[:, i]
    Mphi = mass @ phi
    return (phi, Mphi, 2.0 * math.pi * float(basis.frequencies[i]), float(phi @ ops.f_torque),
            float(Mphi @ ops.X))
