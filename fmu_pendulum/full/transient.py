"""The full model's damped-transient step rule: on a damped body, resolve the low elastic modes
while the vibration a load change started has not yet decayed.

The 0.01 s communication step is one internal step of a fourth-order composition on the soft
bodies (Ω₁ h = 1.3 at E = 1e8). That follows the rigid swing and the quasi-static deformation,
but not a mode's free vibration: released, held or driven, a damped body starts ringing about its
quasi-static shape, and the tip error of that ringing is the error of its decaying phase. A mode
i of amplitude a_i (its tip displacement) that the step gets wrong by ε_i per radian of its
vibration accumulates the tip error a_i ε_i Ω_i t e^(−ζ_i Ω_i t), at most a_i ε_i / (e ζ_i), over
its decay. The rule keeps that within TIP_PHASE / e of the scene's tip scale S:

    ε_i(Ω_i h) ≤ TIP_PHASE · ζ_i · S / a_i     for each mode with ζ_i < 1 and a_i > TRANSIENT_FLOOR,

with S = max(|quasi-static tip|, max_i a_i). ε is the composition's error on the damped linear
mode (`mode_error`: its one-step eigenvalue against the exact e^(λh), per radian), the phase
error of `vibration.phase_error` when ζ = 0. The amplitudes come from the state alone at the start
of every communication step (no extra solve): a_i = |φ_i,tip| √(q̇_i² / Ω_i² + (q_i − q_s,i)²)
in the first TRANSIENT_MODES normal modes (`vibration.modal_coordinates`), so the requirement
relaxes as the ringing decays (ζ_i Ω_i per second) and returns with the next load change.

Where the composition the other rules chose misses it, the communication step is taken in the
cheapest number of internal steps (stages × steps) that meets it with the most accurate
composition stable on the damped body (`schemes.composition` with the excited flag: Suzuki's,
else Yoshida's, else the midpoint rule where `schemes.damped_internal_steps` allows it), at most
TRANSIENT_MAX_STEPS (where none of those meets it, the one closest to it). An overdamped mode
(ζ ≥ 1) has no phase to keep. TIP_PHASE leaves the 2 %-of-peak tip criterion of the damped
scenes a margin of about 2.5 (the soft release at ε/ζ = 0.014 measured 0.6 % of its peak tip).
Undamped bodies skip the rule (their ringing does not decay; the excited-body rule of `vibration`
handles what of it matters). On damped steel (945 Hz at ζ₁ = 2 %) the start of a release or a hold
rings at 1e-8 to 1e-7 m of tip for about 0.06 s; following it costs up to TRANSIENT_MAX_STEPS
internal steps in the first four to six communication steps, after which the ringing is below
TRANSIENT_FLOOR and the step is one internal step again. TRANSIENT_FLOOR is the damped scenes'
least tip tolerance (2 % of a 1e-8 m peak) over 2.
"""
from __future__ import annotations

import cmath
import functools
import math

from .schemes import composition, damped_step_allowed
from .vibration import body_displacement, modal_coordinates, mode_vectors

TRANSIENT_MODES = 4        # normal modes whose ringing the rule follows
TIP_PHASE = 0.02           # allowed ε_i / ζ_i at a_i = S [-]
TRANSIENT_FLOOR = 1e-10    # tip amplitude below which a mode's ringing is ignored [m]
TRANSIENT_MAX_STEPS = 64   # internal steps per communication step the rule may ask for


def mode_error(gammas, x: float, zeta: float) -> float:
    """Relative error per radian of the composition with stage fractions `gammas` of the midpoint
    rule on q̈ + 2ζΩ q̇ + Ω² q = 0 at x = Ω h [-]: |μ / e^(λ h) − 1| / x, with μ the step's
    eigenvalue on the mode's eigenvalue λ = Ω (−ζ + i √(1 − ζ²)), ζ < 1 (the stages' Cayley
    transforms commute on one mode)."""
    lam = complex(-zeta, math.sqrt(1.0 - zeta * zeta)) * x
    mu = 1.0
    for g in gammas:
        mu *= (1.0 + 0.5 * g * lam) / (1.0 - 0.5 * g * lam)
    return abs(mu * cmath.exp(-lam) - 1.0) / x


class TransientMonitor:
    """The rule of the module docstring for the states of one damped full model.

    Parameters
    ----------
    p : PendulumParams
        The body's parameters (the gate on the cantilever frequency estimate).
    ops : LinearOperators
        The body's operators (reference positions, drive traction, tip functional).
    mass : scipy.sparse matrix, shape (n, n)
        The mass matrix M [kg].
    gravity_load : ndarray, shape (n,), or None
        The gravity load [N] (None: gravity off).
    beta : float
        The Kelvin–Voigt factor β [s] (0: undamped, the rule is off).
    basis : callable
        Returns a `ModalBasis` with at least TRANSIENT_MODES normal modes; called on first use.
    """

    def __init__(self, p, ops, mass, gravity_load, beta: float, basis):
        self.p, self.ops, self.M, self.f_grav, self.beta = p, ops, mass, gravity_load, beta
        self._basis = basis
        self.active = beta > 0.0

    @functools.cached_property
    def _modes(self) -> list:
        b = self._basis()
        modes = [mode_vectors(self.ops, self.M, b, i) for i in range(TRANSIENT_MODES)]
        return [(m, self.ops.tip_deflection(m[0]), 0.5 * self.beta * m[2]) for m in modes]

    def amplitudes(self, state, omega: float, Mz: float) -> tuple:
        """([(Ω_i [rad/s], ζ_i, a_i [m])], S [m]) of the state (`FEMState`) under the torque Mz
        [N m] held over the next step."""
        rows, quasi = [], 0.0
        u_body = body_displacement(self.ops.X, state)
        for mode, tip, zeta in self._modes:
            q, qd, q_s = modal_coordinates(self, mode, state, omega, Mz, u_body)
            w = mode[2]
            rows.append((w, zeta, abs(tip) * math.hypot(qd / w, q - q_s)))
            quasi += q_s * tip
        return rows, max(abs(quasi), max(r[2] for r in rows))

    def internal_steps(self, state, rigid, theta: float, omega: float, Mz: float, H: float,
                       n: int, excited: bool) -> tuple:
        """(internal step count ≥ n, whether the rule refines) for the communication step H [s]
        from `state` at θ [rad], ω [rad/s] under the held Mz [N m]; n and `excited` are the other
        rules' choice (`schemes.composition`)."""
        if not self.active:
            return n, False
        rows, scale = self.amplitudes(state, omega, Mz)
        rows = [(w, z, scale / a) for w, z, a in rows if z < 1.0 and a > TRANSIENT_FLOOR]

        def excess(k: int, refined: bool):
            """(the largest ε_i over its allowance, stages) at k internal steps."""
            gammas = composition("auto", rigid, theta, omega, Mz, H / k, refined, self.beta)
            return max(mode_error(gammas, w * H / k, z) / (TIP_PHASE * z * r)
                       for w, z, r in rows), k * len(gammas)

        if not rows or excess(n, excited)[0] <= 1.0:
            return n, False
        # the cheapest k that meets it; none within TRANSIENT_MAX_STEPS: the closest
        best, best_cost, closest = None, math.inf, (math.inf, n)
        for k in range(n, TRANSIENT_MAX_STEPS + 1):
            if k >= best_cost:  # no composition has fewer than one stage
                break
            h = H / k
            if not damped_step_allowed(rigid, theta, omega, Mz, h, self.beta):
                continue
            x, cost = excess(k, True)
            closest = min(closest, (x, k))
            if x <= 1.0 and cost < best_cost:
                best, best_cost = k, cost
        return (closest[1] if best is None else best), True
