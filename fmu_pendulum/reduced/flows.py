"""The reduced model's time step: the exact flows of the Strang splitting E(h/2) ∘ R(h) ∘ E(h/2).

R: θ, L with the elastic coordinates and momenta frozen, a one-degree-of-freedom pendulum
integrated by a symmetric Störmer–Verlet composition (Yoshida 4th or 8th order, sub-stepped so
that the rate times the sub-step stays below a bound); E: the elastic oscillators with θ, L
frozen, diagonalized per half step and propagated exactly (`model` docstring).
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import StepFailure
from ..stepping import COMPOSITIONS

# rigid sub-flow: Störmer–Verlet composed by Yoshida to 4th or 8th order
_Y4, _Y8 = COMPOSITIONS["yoshida4"], COMPOSITIONS["yoshida8"]
# sub-step bounds on (rate × sub-step): the global θ error on the swing stays ≲ 1e-10 rad per s
_ETA4 = 0.005
_ETA8 = 0.1
MAX_RIGID_STAGES = 100_000  # per elastic step; a torque that needs more is refused


class ReducedStepFailure(StepFailure):
    """The step left the reduced model's validity or produced a non-finite state; the state is
    left unchanged."""
    kind = "reduced-model step failure"


def damped_propagators(lam: np.ndarray, c: np.ndarray, tau: float):
    """C = e^(−cτ/2) cos(ω_d τ) and S = e^(−cτ/2) sin(ω_d τ)/ω_d of the oscillators
    y'' + c y' + λ y = 0, ω_d² = λ − c²/4 (cosh and sinh where overdamped), so that
    y(τ) = C y₀ + S (y₀' + c y₀/2) and y'(τ) = C y₀' − S (λ y₀ + c y₀'/2).

    Parameters
    ----------
    lam, c : ndarray, shape (m,)
        Stiffness λ [1/s²] and damping c [1/s] per mode.
    tau : float
        The time [s].

    Returns
    -------
    C, S : ndarray, shape (m,)
        The propagators [-] and [s].
    """
    half = 0.5 * c
    w2 = lam - half * half
    x2 = w2 * tau * tau
    C, S = np.empty_like(lam), np.empty_like(lam)
    decay = np.exp(-half * tau)
    near = np.abs(x2) < 1e-8        # nearly critical: the series of cos and sin(x)/x
    C[near] = decay[near] * (1.0 - 0.5 * x2[near])
    S[near] = decay[near] * tau * (1.0 - x2[near] / 6.0)
    under = (w2 > 0) & ~near
    wd = np.sqrt(w2[under])
    C[under] = decay[under] * np.cos(wd * tau)
    S[under] = decay[under] * np.sin(wd * tau) / wd
    over = (w2 < 0) & ~near          # overdamped: both exponentials without overflow
    kap = np.sqrt(-w2[over])
    ep, em = np.exp((kap - half[over]) * tau), np.exp(-(kap + half[over]) * tau)
    C[over] = 0.5 * (ep + em)
    S[over] = (ep - em) / (2.0 * kap)
    return C, S


class StrangFlows:
    """The sub-flows of `model.ReducedPendulum`'s step (module docstring)."""

    @staticmethod
    def _schedule(coeffs, n, h):
        """Kick and drift lengths of n sub-steps of a Verlet composition, kicks merged (FSAL)."""
        drifts = [g * h / n for _ in range(n) for g in coeffs]
        kicks = [0.5 * drifts[0]] + [0.5 * (a + b) for a, b in zip(drifts[:-1], drifts[1:])]
        return kicks + [0.5 * drifts[-1]], drifts

    def _elastic(self, y, th, L, Mz, tau):
        """E(τ): exact flow of q̈ + C q̇ + K(θ, L) q = f over τ with θ, L frozen, f = Fm z + 2ω G q̇
        held, C the modal damping (`_damped_modes`, none when undamped); returns the new
        extended vector and the energy the damping dissipated [J].

        K = diag(Ω²) + ω²(K_G,c − I) + sin θ K_G,x + cos θ K_G,y is the stiffness with the
        centrifugal softening and the preload stiffening (stiffening.py) at the frozen θ and ω,
        diagonalized per half step (eigh, m × m); no stiffness term is explicit (a held
        stiffness δ amplifies by 1 + δ/Ω²·(1 − cos Ωτ) per half step: measured unstable on
        very_soft). The frame rate is needed to first order in q: ω = L/(I₀ + 2aᵀq) (with L/I₀
        the tip error on very_soft grows from 11 to 13 %).
        y is the extended vector [q; q̇; Gq; cx·q; cy·q; t_q·q; j_q·q; a·q]."""
        m = self.m
        om = L / (self._I0 + 2.0 * float(y[-1]))
        c, s = math.cos(th), math.sin(th)
        om2 = om * om
        z = np.array((s, c, Mz, 0.0, om2) if self.p.follower else (s, c, Mz * c, Mz * s, om2))
        lam, V, w, cw, sw = self._oscillators(th, om2, tau)
        q, v = y[:m], y[m:2 * m]
        qh, vh = V.T @ q, V.T @ v
        qs = (V.T @ (self._Fm @ z + (2.0 * om) * (self._G @ v))) / lam   # static deflection
        dq = qh - qs
        if self.beta:
            q1h, v1h, dissipated = self._damped_modes(lam, V, dq, vh, tau)
            q1, v1 = V @ (qs + q1h), V @ v1h
        else:
            q1 = V @ (qs + cw * dq + (sw / w) * vh)
            v1 = V @ (cw * vh - (w * sw) * dq)
            dissipated = 0.0
        return np.concatenate((q1, v1, self._Cg @ q1)), dissipated

    def _damped_modes(self, lam, V, dq, vh, tau):
        """The exact flow of the modes y'' + cᵢ y' + λᵢ y = 0 over τ about their static
        deflection, with the modal damping cᵢ = β (Vᵀ diag(Ω²) V)ᵢᵢ: the stiffness-proportional
        damping of the unstressed body (`body.damping`) in the eigenbasis V of the pre-stressed
        stiffness (exactly β Ωᵢ² without preload); returns (y(τ), y'(τ), dissipated energy [J])."""
        c = self.beta * ((V * V).T @ self._Om2)
        C, S = damped_propagators(lam, c, tau)
        q1 = C * dq + S * (vh + 0.5 * c * dq)
        v1 = C * vh - S * (lam * dq + 0.5 * c * vh)
        dissipated = 0.5 * float(vh @ vh + lam @ (dq * dq) - v1 @ v1 - lam @ (q1 * q1))
        return q1, v1, dissipated

    def _oscillators(self, th, om2, tau):
        """Eigen-decomposition (λ, V) of K(θ, ω²), its frequencies w and cos/sin(w τ)."""
        K = self._Kbase + om2 * self._Kc + math.sin(th) * self._Kx + math.cos(th) * self._Ky
        K[self._diag] += self._Om2 - om2
        lam, V = np.linalg.eigh(K)
        if not lam[0] > 0.0:
            raise ReducedStepFailure(
                f"the pre-stressed body lost its stiffness (lowest eigenvalue {lam[0]:.4g} rad²/s² "
                f"at ω² = {om2:.4g} rad²/s², θ = {th:.4g} rad): buckling, beyond this model")
        w = np.sqrt(lam)
        return lam, V, w, np.cos(w * tau), np.sin(w * tau)

    def _rigid(self, th, L, y, Mz, h):
        """R(h): θ, L with q and p = q̇ − ωGq frozen; updates q̇ in y in place, returns θ, L.

        With Gq fixed: qᵀGq̇ = −(Gq)·q̇, J = I(q) − |Gq|², qᵀGp = −(Gq)·q̇ + ω₀|Gq|²."""
        m = self.m
        q, v, Gq = y[:m], y[m:2 * m], y[2 * m:3 * m]
        gv, gg = float(Gq @ v), float(Gq @ Gq)
        Iq = self._I0 + 2.0 * float(y[-1]) + float(q @ (q - self._Kc @ q))
        om0 = (L + gv) / Iq
        c = -gv + om0 * gg
        iJ = 1.0 / (Iq - gg)
        T0, Pc, Ps = self._torque_coefficients(y, Mz)
        if Pc == 0.0 and Ps == 0.0:  # constant moment: one Verlet step is exact
            th += h * (L + 0.5 * h * T0 - c) * iJ
            L += h * T0
            self.stats["rigid_stages"] += 1
        else:
            # the moment varies with the pendulum frequency and, spinning, with the rate itself
            rate = max(math.sqrt((abs(Pc) + abs(Ps)) * iJ), abs(om0))
            if not rate * h <= _ETA4 * MAX_RIGID_STAGES:
                raise ReducedStepFailure(f"rate {rate:.3g} rad/s over h = {h!r} s would need "
                                         f"more than {MAX_RIGID_STAGES} rigid sub-steps")
            n4 = max(1, math.ceil(rate * h / _ETA4))
            n8 = max(1, math.ceil(rate * h / _ETA8))
            key = (4, n4, h) if 3 * n4 <= 15 * n8 else (8, n8, h)
            sched = self._schedules.get(key)
            if sched is None:
                if len(self._schedules) >= 16:
                    self._schedules.pop(next(iter(self._schedules)))
                sched = self._schedules[key] = self._schedule(
                    _Y4 if key[0] == 4 else _Y8, key[1], h)
            kicks, drifts = sched
            cos, sin = math.cos, math.sin
            for k, d in zip(kicks, drifts):
                L += k * (T0 + Pc * cos(th) + Ps * sin(th))
                th += d * (L - c) * iJ
            L += kicks[-1] * (T0 + Pc * cos(th) + Ps * sin(th))
            self.stats["rigid_stages"] += len(drifts)
        v += ((L - c) * iJ - om0) * Gq   # p frozen: q̇ = p + ω G q follows the new rate
        return th, L
