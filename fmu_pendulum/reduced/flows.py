"""The reduced model's time step: the exact flows of the Strang splitting E(h/2) ∘ R(h) ∘ E(h/2).

R: θ, L with the elastic coordinates and momenta frozen, a one-degree-of-freedom pendulum
integrated by a symmetric Störmer–Verlet composition (Yoshida 4th or 8th order, sub-stepped so
that the rate times the sub-step stays below a bound); E: the elastic oscillators with θ, L
frozen, propagated exactly in an eigenbasis of their pre-stressed stiffness (`model` docstring;
the eigenbasis of a grid cell, `bases`). The whole step runs in that eigenbasis: q and q̇ enter
it once and leave it once, and the products the rigid flow needs are one matrix product of the
coordinates (`bases.EigenCell.B`).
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
    decay = np.exp(-half * tau)
    if x2.min() >= 1e-8:            # every mode underdamped (the common case)
        wd = np.sqrt(w2)
        return decay * np.cos(wd * tau), decay * np.sin(wd * tau) / wd
    C, S = np.empty_like(lam), np.empty_like(lam)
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


class Scratch:
    """Work arrays of one model's step for m elastic coordinates, with the views the step reads:
    every use overwrites them entirely (but the constant entries of `ell` and the real part of
    `arg`, +0 throughout), so they carry nothing from one step to the next (numpy's per-array
    overhead is most of a step's cost at this size)."""

    def __init__(self, m: int):
        self.ell = np.zeros(6 + m)      # (1, ω², sin θ, cos θ, Mz_c, Mz_s, 2ω u)
        self.ell[0] = 1.0               # stays (and Mz_s stays 0 for a follower drive)
        self.ell_u = self.ell[6:]
        # a scalar factor as a 0-d array, written right before the product that reads it: numpy
        # multiplies by it sooner than by a Python float
        self.k = np.empty(())
        self.lf = np.empty(2 * m)       # [λ̃; modal force]
        self.lam, self.force = self.lf[:m], self.lf[m:]
        self.qs, self.w, self.t = np.empty(m), np.empty(m), np.empty(m)
        self.z, self.e = np.empty(m, complex), np.empty(m, complex)
        self.zr, self.zi = self.z.real, self.z.imag
        # −iwτ: only its imaginary part is written, the real part stays +0 (exp of it is 1)
        self.arg = np.zeros(m, complex)
        self.arg_i = self.arg.imag
        self.bx = np.empty(5 * m + 5)   # `bases.EigenCell.B` x: Gx, quadratic forms, lin
        self.gx, self.blin = self.bx[:m], self.bx[5 * m:]
        self.bquad = self.bx[m:5 * m].reshape(4, m)
        self.bq, self.quad = np.empty(m + 5), np.empty(4)
        self.bq_head, self.bq_lin = self.bq[:m], self.bq[m:]
        # [x; u] in the eigenbasis: entering, after the first and after the second half step
        self.X0, self.X1, self.X2 = np.empty((2, m)), np.empty((2, m)), np.empty((2, m))
        (self.x0, self.u0), (self.x1, self.u1), (self.x2, self.u2) = self.X0, self.X1, self.X2


class StrangFlows:
    """The sub-flows of `model.ReducedPendulum`'s step (module docstring) and the moment and work
    of the drive; the model provides `_scratch` (`Scratch`)."""

    @staticmethod
    def _schedule(coeffs, n, h):
        """Kick and drift lengths of n sub-steps of a Verlet composition, kicks merged (FSAL)."""
        drifts = [g * h / n for _ in range(n) for g in coeffs]
        kicks = [0.5 * drifts[0]] + [0.5 * (a + b) for a, b in zip(drifts[:-1], drifts[1:])]
        return kicks + [0.5 * drifts[-1]], drifts

    def _strang(self, th, L, qv, aq, Mz, dt):
        """One step E(dt/2) ∘ R(dt) ∘ E(dt/2) from θ, L, [q; q̇] (2, m) with a·q = aq; returns
        (θ, L, [q; q̇], dissipated energy [J]). Rows: Xᵀ = [q; q̇]ᵀ V is [x; u] = Vᵀ[q; q̇]."""
        tau = 0.5 * dt
        s, c = math.sin(th), math.cos(th)
        om = L / (self._I0 + 2.0 * aq)
        cell = self._bases.cell(th, s, c, om * om)
        sc = self._scratch
        np.dot(qv, cell.V, out=sc.X0)
        d1 = self._elastic(sc.x0, sc.u0, cell, s, c, om, Mz, tau, sc.x1, sc.u1)
        th, L, aq = self._rigid(th, L, sc.x1, sc.u1, cell, Mz, dt)
        s, c = math.sin(th), math.cos(th)
        om = L / (self._I0 + 2.0 * aq)
        cell2, x, u = self._bases.cell(th, s, c, om * om), sc.x1, sc.u1
        if cell2 is not cell:       # into the other basis: x' = V₂ᵀ V x
            np.dot(np.dot(sc.X1, cell.V.T), cell2.V, out=sc.X0)
            x, u = sc.x0, sc.u0
        d2 = self._elastic(x, u, cell2, s, c, om, Mz, tau, sc.x2, sc.u2)
        return th, L, np.dot(sc.X2, cell2.VT, out=np.empty_like(qv)), d1 + d2

    def _elastic(self, x, u, cell, s, c, om, Mz, tau, x1, u1):
        """E(τ): exact flow of q̈ + C q̇ + K(θ, ω) q = f over τ with θ, L frozen, f = Fm z + 2ω G q̇
        held, C the modal damping (`_damped_modes`, none when undamped), in the coordinates
        x = Vᵀq, u = Vᵀq̇ of the cell's eigenbasis; writes the new x, u into x1, u1, returns the
        energy the damping dissipated [J].

        K = diag(Ω²) + ω²(K_G,c − I) + sin θ K_G,x + cos θ K_G,y is the stiffness with the
        centrifugal softening and the preload stiffening (stiffening.py) at the frozen θ and ω,
        diagonal in the cell's basis up to the bounded coupling of `bases`; no stiffness term is
        explicit (a held stiffness δ amplifies by 1 + δ/Ω²·(1 − cos Ωτ) per half step: measured
        unstable on very_soft). The frame rate is needed to first order in q:
        ω = L/(I₀ + 2aᵀq) (with L/I₀ the tip error on very_soft grows from 11 to 13 %)."""
        sc = self._scratch
        # [λ̃; Vᵀ(F + 2ωGq̇)] in one product (`bases.EigenCell.LF`)
        ell, k = sc.ell, sc.k
        ell[1], ell[2], ell[3] = om * om, s, c
        if self.p.follower:
            ell[4] = Mz
        else:
            ell[4], ell[5] = Mz * c, Mz * s
        k[()] = 2.0 * om
        np.multiply(u, k, out=sc.ell_u)
        np.dot(cell.LF, sc.ell, out=sc.lf)
        lam = sc.lam
        if not lam[0] > 0.0:
            raise ReducedStepFailure(
                f"the pre-stressed body lost its stiffness (lowest eigenvalue {lam[0]:.4g} rad²/s² "
                f"at ω² = {om * om:.4g} rad²/s², θ = {math.atan2(s, c):.4g} rad): buckling, beyond "
                f"this model")
        qs = np.divide(sc.force, lam, out=sc.qs)   # static deflection
        if cell.damping is not None:
            dq1, u1[:], dissipated = self._damped_modes(lam, cell.damping, x - qs, u, tau)
            np.add(dq1, qs, out=x1)
            return dissipated
        # undamped: (x − q_s) + i u/w turns by e^(−iwτ) (w² = λ), the exact oscillator flow
        w, z, zr, zi, e = np.sqrt(lam, out=sc.w), sc.z, sc.zr, sc.zi, sc.e
        k[()] = -tau
        np.multiply(w, k, out=sc.arg_i)
        np.exp(sc.arg, out=e)
        np.subtract(x, qs, out=zr)
        np.divide(u, w, out=zi)
        np.multiply(z, e, out=z)
        np.add(zr, qs, out=x1)
        np.multiply(zi, w, out=u1)
        return 0.0

    @staticmethod
    def _damped_modes(lam, c, dq, vh, tau):
        """The exact flow of the modes y'' + cᵢ y' + λᵢ y = 0 over τ about their static
        deflection, with the modal damping cᵢ = β (Vᵀ diag(Ω²) V)ᵢᵢ: the stiffness-proportional
        damping of the unstressed body (`body.damping`) in the eigenbasis V of the pre-stressed
        stiffness (exactly β Ωᵢ² without preload); returns (y(τ), y'(τ), dissipated energy [J])."""
        C, S = damped_propagators(lam, c, tau)
        q1 = C * dq + S * (vh + 0.5 * c * dq)
        v1 = C * vh - S * (lam * dq + 0.5 * c * vh)
        dissipated = 0.5 * float(vh @ vh + lam @ (dq * dq) - v1 @ v1 - lam @ (q1 * q1))
        return q1, v1, dissipated

    def _rigid(self, th, L, x, u, cell, Mz, h):
        """R(h): θ, L with q and p = q̇ − ωGq frozen; updates q̇ (u, in the coordinates of the
        cell's basis) in place, returns θ, L and a·q.

        With Gq fixed: qᵀGq̇ = −(Gq)·q̇, J = I(q) − |Gq|², qᵀGp = −(Gq)·q̇ + ω₀|Gq|²."""
        sc = self._scratch
        np.dot(cell.B, x, out=sc.bx)
        gx = sc.gx
        qIq, kx, ky, gg = np.dot(sc.bquad, x, out=sc.quad).tolist()
        aq, cxq, cyq, tqq, jqq = sc.blin.tolist()
        gv = float(np.dot(gx, u))
        Iq = self._I0 + 2.0 * aq + qIq
        om0 = (L + gv) / Iq
        c = -gv + om0 * gg
        iJ = 1.0 / (Iq - gg)
        T0, Pc, Ps = self._torque_coefficients(kx, ky, cxq, cyq, tqq, jqq, Mz)
        if Pc == 0.0 and Ps == 0.0:  # constant moment: one Verlet step is exact
            th += h * (L + 0.5 * h * T0 - c) * iJ
            L += h * T0
            self.stats["rigid_stages"] += 1
        else:
            th, L = self._verlet(th, L, T0, Pc, Ps, c, iJ, om0, h)
        # p frozen: q̇ = p + ω G q follows the new rate
        k = sc.k
        k[()] = (L - c) * iJ - om0
        np.add(u, np.multiply(gx, k, out=sc.t), out=u)
        return th, L, aq

    def _torque_coefficients(self, kx, ky, cxq, cyq, tqq, jqq, Mz):
        """Moment about the pivot τ(θ) = T₀ + P_c cos θ + P_s sin θ for frozen q [N m] from
        qᵀK_x q, qᵀK_y q, c_x·q, c_y·q, t_q·q, j_q·q."""
        Sx, Sy = self._gx + cxq - 0.5 * kx, self._gy + cyq - 0.5 * ky
        if self.p.follower:
            return Mz, Sx, -Sy
        return 0.0, Sx + Mz * (1.0 - jqq), -Sy - Mz * tqq

    @staticmethod
    def _dead_potential(th, P, Mz) -> float:
        """Potential of the fixed-direction drive traction, −Mz f_tᵀ R(θ)(X + Φq) [J]."""
        tqq, jqq = P[4], P[5]
        return -Mz * (math.sin(th) * (1.0 - jqq) + math.cos(th) * tqq)

    def _verlet(self, th, L, T0, Pc, Ps, c, iJ, om0, h):
        """θ, L after h of L̇ = T₀ + P_c cos θ + P_s sin θ, θ̇ = (L − c)/J by the composition."""
        # the moment varies with the pendulum frequency and, spinning, with the rate itself
        rate = max(math.sqrt((abs(Pc) + abs(Ps)) * iJ), abs(om0))
        turn = rate * h
        if not turn <= _ETA4 * MAX_RIGID_STAGES:
            raise ReducedStepFailure(f"rate {rate:.3g} rad/s over h = {h!r} s would need "
                                     f"more than {MAX_RIGID_STAGES} rigid sub-steps")
        n4 = max(1, math.ceil(turn / _ETA4))
        n8 = max(1, math.ceil(turn / _ETA8))
        key = (4, n4, h) if 3 * n4 <= 15 * n8 else (8, n8, h)
        sched = self._schedules.get(key)
        if sched is None:
            if len(self._schedules) >= 16:
                self._schedules.pop(next(iter(self._schedules)))
            sched = self._schedules[key] = self._schedule(_Y4 if key[0] == 4 else _Y8,
                                                          key[1], h)
        kicks, drifts = sched
        cos, sin = math.cos, math.sin
        for k, d in zip(kicks, drifts):
            L += k * (T0 + Pc * cos(th) + Ps * sin(th))
            th += d * (L - c) * iJ
        L += kicks[-1] * (T0 + Pc * cos(th) + Ps * sin(th))
        self.stats["rigid_stages"] += len(drifts)
        return th, L
