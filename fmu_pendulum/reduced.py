"""Reduced ("floating frame of reference") pendulum: rigid rotation θ plus a few elastic shapes.

Kinematics (Shabana, *Dynamics of Multibody Systems*, ch. 5; the mean-axis frame of
`fmu_pendulum.modes`): a material point with reference position X is at

    x = R(θ) (X + Φ q),     Φ (n × m) body-frame shapes, ΦᵀMΦ = I, ΦᵀKΦ = diag(Ω²),

on the same NGSolve mesh, space and material as the full model, linearized about the reference
configuration (`fmu_pendulum.linear.assemble`). With J the +90° rotation of every vector dof,
a = ΦᵀMX, G = ΦᵀJᵀMΦ (antisymmetric), I(q) = XᵀMX + 2aᵀq + qᵀq, the exact Lagrangian gives

    T = ½ ω² I(q) + ω qᵀG q̇ + ½ q̇ᵀq̇,     L = ∂T/∂ω = ω I(q) + qᵀG q̇   (angular momentum)
    dL/dt = τ(θ, q)                                                         (rigid rotation)
    q̈ + Ω² q = ω²(a + q) + 2ω G q̇ + ω̇ G q + F(θ, Mz)                       (elastic)

centrifugal ω²(a + q), Coriolis 2ωGq̇ and Euler ω̇Gq terms; F holds gravity rotated into the body
frame and the drive traction. The follower drive acts on θ with exactly Mz (D normalizes its
traction, weight x/r_rod on the hinge edge, to unit moment) and loads the modes with Mz Φᵀf_t;
a fixed-direction drive is a dead load of the same traction (its torque falls as cos θ).
The mean-axis frame makes aᵀ… the only rigid/elastic mass coupling at q = 0 (Xᵀ Jᵀ M Φ = 0).

Time step (one of size h, torque held): Strang splitting E(h/2) ∘ R(h) ∘ E(h/2) of
  R: θ, L with the elastic coordinates and momenta p = q̇ − ωGq frozen: a one-degree-of-freedom
     pendulum L̇ = T₀ + P_c cos θ + P_s sin θ, θ̇ = (L − qᵀGp)/(I(q) − |Gq|²), integrated by a
     symmetric Störmer–Verlet composition (Yoshida 4th or 8th order, sub-stepped so that the rate
     times the sub-step stays below a bound) -- exact when the torque is constant;
  E: q, q̇ with θ, L frozen: the oscillators q̈ + K(θ, ω) q = f with the pre-stressed stiffness
     K = diag(Ω²) − ω² I + ω² D_c + sin θ D_x + cos θ D_y (centrifugal softening and the preload
     stiffening of `fmu_pendulum.stiffening`) diagonalized (eigh, m × m) and propagated exactly
     with the force f (slow loads, Coriolis) held over the half step, so no mode is amplified
     or phase-distorted at any Ω h and a constant load gives the exact static deflection.
The preload terms enter the Lagrangian too (inertia I(q) − qᵀD_c q, gravity potential
+ ½qᵀ(sin θ D_x + cos θ D_y)q). Validity: `deflection_ratio`, `validity_margin`, `spin_limit`
(docs/reduced.md); a body whose static deflection under gravity exceeds 5 % of its length is
refused at construction.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from .corotation import perp, rotate_by
from .errors import StepFailure
from .geometry import make_mesh
from .linear import assemble
from .material import NeoHookean
from .modes import ModalBasis, _ConstrainedSolver, compute_basis, frame_constraints
from .params import PendulumParams
from .rigid import RigidProperties
from .stepping import COMPOSITIONS, SteppedModel, check_initial
from .stiffening import geometric_stiffness, stretch_stiffness
from .stress import FieldOutputs

DEFAULT_N_MODES = 8  # tip deflection converged to 0.6 % on very_soft (4: 5.9 %, 12: 0.5 %)
# rigid sub-flow: Störmer–Verlet composed by Yoshida to 4th or 8th order
_Y4, _Y8 = COMPOSITIONS["yoshida4"], COMPOSITIONS["yoshida8"]
# sub-step bounds on (rate × sub-step): measured global θ error on the swing ≲ 1e-10 rad per s
_ETA4 = 0.005
_ETA8 = 0.1
_MAX_RIGID_STAGES = 100_000  # per elastic step; a torque that needs more is refused
_MAX_SPIN_FRACTION = 0.5      # |ω|/Ω₁ above which steps are refused (beyond the measured range)
MAX_STATIC_DEFLECTION = 0.05  # static deflection under gravity / body length refused at init
# deflection ratio ε beyond which steps are refused (benchmarks/results/reduced_flex.md): the
# measured θ error per simulated second is ≈ 2e-5 (ε/1.5e-3)^1.4 rad for gravity/centrifugal
# deflection and reaches 1e-4 rad at a drive deflection of 3.0e-3 (2.2e-3 → 3.2e-5 rad on
# slender_2mm_torque against its converged reference, flex_cost.md; 1.0e-2 → 9.3e-3 on soft),
# hence the limit and the weight 4e-3/3.0e-3
DEFLECTION_LIMIT = 4e-3
W_DRIVE = 1.35  # weight of the drive deflection in ε (it bends the rod at the hinge)


class TooSoftForReduced(ValueError):
    """The body's linear static deflection (`ratio` of its length) is beyond this model."""

    def __init__(self, ratio: float, message: str):
        super().__init__(message)
        self.ratio = ratio


class ReducedStepFailure(StepFailure):
    """The step left the reduced model's validity or produced a non-finite state; the state is
    left unchanged."""
    kind = "reduced-model step failure"


@dataclass
class ReducedState:
    """Everything the integrator needs; restoring it reproduces the run bit for bit."""
    t: float
    theta: float          # frame angle = full model's best-fit proxy [rad], unwrapped
    L: float              # angular momentum about the pivot [kg m²/s]
    q: np.ndarray         # (m,) modal coordinates [√kg m]
    v: np.ndarray         # (m,) their rates
    Mz_last: float        # torque of the last step [N m]
    work: float           # work done by the drive since the start [J]

    def copy(self) -> "ReducedState":
        return ReducedState(self.t, self.theta, self.L, self.q.copy(), self.v.copy(),
                            self.Mz_last, self.work)


class ReducedPendulum(SteppedModel, FieldOutputs):
    """Floating-frame reduced pendulum with the full model's interface (fidelity protocol).

    n_modes normal modes (frequencies in `modes.frequencies` [Hz]) plus 2–5 static correction
    shapes (torque traction, body-frame gravity, centrifugal, rotated traction for a fixed load).
    """

    # preload stiffening (stiffening.py): True = stretch_stiffness (default), "sid" = the SID
    # geometric stiffness alone, False = the linear body (for measurements)
    stiffening = True
    spin_fraction = _MAX_SPIN_FRACTION
    deflection_limit = DEFLECTION_LIMIT

    def __init__(self, params: PendulumParams | None = None, theta0: float = 0.0,
                 omega0: float = 0.0, n_modes: int = DEFAULT_N_MODES, mesh=None):
        self.p = (params or PendulumParams()).validate()
        self.theta0, self.omega0 = check_initial(theta0, omega0)
        if int(n_modes) != n_modes or n_modes < 0:
            raise ValueError(f"n_modes must be an integer >= 0, got {n_modes!r}")
        self.mesh = mesh if mesh is not None else make_mesh(self.p)
        self.material = NeoHookean(self.p)
        self.rigid = RigidProperties.from_mesh(self.mesh, self.p)
        self.ops = assemble(self.mesh, self.p)
        self._precompute(int(n_modes))
        self.stats = {"steps": 0, "rigid_stages": 0}
        self._schedules = {}
        self.reset()

    # ------------------------------------------------------------------ setup
    def _precompute(self, n_modes: int):
        p, ops = self.p, self.ops
        M, X = ops.M, ops.X
        ns = X.shape[0] // 2
        f_t = ops.f_torque                         # drive traction per unit torque, body frame
        f_grav = ops.f_grav * (p.g_eff / p.g) if p.g > 0 else np.zeros_like(ops.f_grav)
        loads = [f_t, M @ X]                       # drive traction, centrifugal field
        if p.gravity and p.g > 0:
            # body-frame gravity, both directions (J acts dof-wise: M has equal x/y blocks)
            loads += [ops.f_grav, perp(ops.f_grav)]
        if not p.follower:
            loads.append(perp(f_t))                # dead load seen from the rotating frame
        solver = _ConstrainedSolver(ops, frame_constraints(ops))
        self.modes: ModalBasis = compute_basis(ops, n_modes, loads, solver)
        Phi = self.modes.Phi
        self.m = Phi.shape[1]
        self._loads_at = 3 * self.m  # offset of (cx·q, cy·q, t_q·q, j_q·q, a·q) in the extended vector
        self._Om2 = self.modes.omega2.copy()
        self._Om = np.sqrt(self._Om2)
        MPhi = M @ Phi
        self._tip_q = ops.T_head[0] @ Phi          # tip deflection per modal coordinate [m]
        self._I0 = float(X @ (M @ X))
        self._a = Phi.T @ (M @ X)
        G = -(Phi.T @ perp(MPhi))                  # ΦᵀJᵀMΦ, Jᵀ = −J
        self._G = 0.5 * (G - G.T)
        fy = f_grav[ns:]
        self._gx, self._gy = float(fy @ X[:ns]), float(fy @ X[ns:])
        self._cx, self._cy = Phi[:ns].T @ fy, Phi[ns:].T @ fy
        self._tq = Phi.T @ f_t
        self._jq = Phi.T @ perp(f_t)
        # body-frame force on the modes: F = Fm @ (sin θ, cos θ, Mz_c, Mz_s, ω²)
        self._Fm = np.column_stack([self._cx, self._cy, self._tq, -self._jq, self._a])
        self._Cg = np.vstack([self._G, self._cx, self._cy, self._tq, self._jq, self._a])
        self._f_t, self._f_grav = f_t, f_grav
        # preloads per unit ω², sin θ, cos θ: centrifugal field, body-frame gravity x and y
        pre = np.column_stack([M @ X, np.concatenate([fy, 0 * fy]), f_grav])
        self._u_pre = solver.solve(pre)          # (n, 3) static responses with inertia relief
        self._check_static_deflection(ns)
        length = p.l_center + p.r_head
        u_c, u_t = self._u_pre[:, 0], solver.solve(f_t)[:, 0]
        self._defl_c = float(np.max(np.hypot(u_c[:ns], u_c[ns:]))) / length   # per (rad/s)²
        self._defl_t = float(np.max(np.hypot(u_t[:ns], u_t[ns:]))) / length   # per N m
        if self.stiffening == "sid":
            KG = geometric_stiffness(self.mesh, ops.V, p, Phi, self._u_pre)
        elif self.stiffening:
            KG = stretch_stiffness(self.mesh, ops.V, self.material, p, Phi, self._u_pre)
        else:
            KG = np.zeros((3, self.m, self.m))
        self._Kc, self._Kx, self._Ky = KG
        self._Kbase = np.zeros((self.m, self.m))
        self._diag = np.diag_indices(self.m)

    def _check_static_deflection(self, ns: int):
        """static_deflection [m]: the largest nodal displacement of the linear static response to
        gravity, hanging or horizontal (0 with gravity off); ValueError when it exceeds
        MAX_STATIC_DEFLECTION of the body length l_center + r_head: the linear elasticity this
        model rests on no longer holds."""
        u = self._u_pre[:, 1:]
        self.static_deflection = float(np.max(np.hypot(u[:ns], u[ns:]))) if u.size else 0.0
        length = self.p.l_center + self.p.r_head
        self.static_deflection_ratio = self.static_deflection / length
        if not self.static_deflection_ratio <= MAX_STATIC_DEFLECTION:
            raise TooSoftForReduced(
                self.static_deflection_ratio,
                f"the body is too soft for the reduced (linear floating-frame) model: its static "
                f"deflection under gravity would be {self.static_deflection:.3g} m, "
                f"{100 * self.static_deflection_ratio:.3g} % of its length {length:.3g} m "
                f"(limit {100 * MAX_STATIC_DEFLECTION:.3g} %, beyond linear elasticity); "
                f"use fidelity full")

    def deflection_ratio(self, omega: float | None = None, Mz: float | None = None) -> float:
        """ε = (static deflection under gravity + ω² × centrifugal + W_DRIVE |Mz| × drive
        deflection per unit load) / body length [-]: the size of the body-frame deformation this
        model linearizes, at the current ω [rad/s] and held torque [N m] by default. Its measured θ error grows
        with ε (docs/reduced.md); steps beyond `deflection_limit` are refused."""
        om = self.omega if omega is None else omega
        mz = self._s.Mz_last if Mz is None else Mz
        return self.static_deflection_ratio + om * om * self._defl_c \
            + W_DRIVE * abs(mz) * self._defl_t

    @property
    def spin_limit(self) -> float:
        """The spin rate [rad/s] at which ε reaches `deflection_limit` with no torque (capped at
        `spin_fraction` Ω₁): the largest |ω| this model accepts."""
        room = max(0.0, self.deflection_limit - self.static_deflection_ratio)
        return min(math.sqrt(room / self._defl_c), self.spin_fraction * self._Om[0])

    def validity_margin(self, omega: float | None = None, Mz: float | None = None) -> float:
        """1 − ε/deflection_limit and 1 − |ω|/spin_limit, the smaller: > 0 inside the validated
        range, 0 at its edge (where the step is refused)."""
        om = self.omega if omega is None else omega
        return min(1.0 - self.deflection_ratio(om, Mz) / self.deflection_limit,
                   1.0 - abs(om) / (self.spin_fraction * self._Om[0]))

    @staticmethod
    def _schedule(coeffs, n, h):
        """Kick and drift lengths of n sub-steps of a Verlet composition, kicks merged (FSAL)."""
        drifts = [g * h / n for _ in range(n) for g in coeffs]
        kicks = [0.5 * drifts[0]] + [0.5 * (a + b) for a, b in zip(drifts[:-1], drifts[1:])]
        return kicks + [0.5 * drifts[-1]], drifts

    # ------------------------------------------------------------------ state
    def reset(self):
        """Back to the rigid initial state (θ0, ω0), undeformed, at t = 0."""
        m = self.m
        self._s = ReducedState(0.0, self.theta0, self.omega0 * self._I0, np.zeros(m),
                               np.zeros(m), 0.0, 0.0)
        self._y = self._extend(np.zeros(m), np.zeros(m))

    def _extend(self, q, v):
        """[q; q̇; Cg q]: the state with the products every sub-flow needs."""
        return np.concatenate([q, v, self._Cg @ q])

    def get_state(self) -> ReducedState:
        s = self._s.copy()
        s.q, s.v = self._y[: self.m].copy(), self._y[self.m:2 * self.m].copy()
        return s

    def set_state(self, state: ReducedState):
        if np.shape(state.q) != (self.m,) or np.shape(state.v) != (self.m,):
            raise ValueError(f"state does not belong to this model ({self.m} elastic coordinates)")
        self._s = state.copy()
        self._y = self._extend(np.asarray(state.q, float), np.asarray(state.v, float))

    def _set_time(self, t: float):
        self._s.t = t

    # ------------------------------------------------------------------ outputs
    @property
    def t(self) -> float:
        return self._s.t

    @property
    def theta(self) -> float:
        """Frame angle [rad], unwrapped; equals the full model's best-fit rotation proxy."""
        return self._s.theta

    def _inertia(self, q) -> float:
        """I(q) = (X + Φq)ᵀ M (X + Φq) − qᵀK_G,c q, inertia about the pivot [kg m²] (the last
        term: the second-order shortening, stiffening.py)."""
        return self._I0 + float(q @ (2.0 * self._a + q - self._Kc @ q))

    def _second_order(self, q):
        """(qᵀK_G,c q, qᵀK_G,x q, qᵀK_G,y q): the preload terms of the Lagrangian (stiffening.py)."""
        return float(q @ (self._Kc @ q)), float(q @ (self._Kx @ q)), float(q @ (self._Ky @ q))

    def _frame_rate(self, L, q, v) -> float:
        return (L - float(q @ (self._G @ v))) / self._inertia(q)

    @property
    def omega(self) -> float:
        """Angular momentum over current inertia L/I [rad/s] (the full model's proxy)."""
        return self._s.L / self._inertia(self._y[: self.m])

    @property
    def alpha(self) -> float:
        """L̇ / I [rad/s²]: the moment about the pivot under the held torque over the inertia."""
        q = self._y[: self.m]
        T0, Pc, Ps = self._torque_coefficients(self._y, self._s.Mz_last)
        th = self._s.theta
        return (T0 + Pc * math.cos(th) + Ps * math.sin(th)) / self._inertia(q)

    def angular_momentum(self) -> float:
        return self._s.L

    def energy(self) -> dict:
        """Kinetic, strain, gravity energy and total [J], and the drive work [J]."""
        m = self.m
        q, v = self._y[:m], self._y[m:2 * m]
        om = self._frame_rate(self._s.L, q, v)
        vel = v - om * (self._G @ q)  # p = q̇ − ωGq: T = ½ω²(I − |Gq|²) + ½|p|²
        Gq = self._G @ q
        kin = 0.5 * om * om * (self._inertia(q) - float(Gq @ Gq)) + 0.5 * float(vel @ vel)
        strain = 0.5 * float(self._Om2 @ (q * q))
        grav = self._gravity_energy(self._s.theta, q)
        return {"kinetic": kin, "strain": strain, "gravity": grav,
                "total": kin + strain + grav, "work": self._s.work}

    def _gravity_energy(self, th, q) -> float:
        """−f_gravᵀ x, zero at the pivot height, as in the full model [J]."""
        _, kx, ky = self._second_order(q)
        Sx = self._gx + float(self._cx @ q) - 0.5 * kx
        Sy = self._gy + float(self._cy @ q) - 0.5 * ky
        return -(math.sin(th) * Sx + math.cos(th) * Sy)

    def elastic_displacement(self) -> np.ndarray:
        """Body-frame elastic displacement Φq as a coefficient vector (n,) [m]."""
        return self.modes.Phi @ self._y[: self.m]

    def tip_deflection(self) -> float:
        """As FieldOutputs.tip_deflection (the body-frame field is Φq), without the field."""
        return float(self._tip_q @ self._y[: self.m])

    def displacement_vector(self) -> np.ndarray:
        """Global displacement R(θ)(X + Φq) − X as coefficients on the vector space (n,) [m]."""
        return rotate_by(self.ops.X + self.elastic_displacement(), self.theta) - self.ops.X

    @property
    def frame_rate(self) -> float:
        """θ̇ of the body frame [rad/s] (handover.py maps states through it)."""
        m = self.m
        return self._frame_rate(self._s.L, self._y[:m], self._y[m:2 * m])

    # ------------------------------------------------------------------ stepping
    def _step(self, Mz: float, dt: float):
        """One Strang step of dt [s] with the torque Mz [N m] held (module docstring)."""
        st = self._s
        th0, L0, y0 = st.theta, st.L, self._y
        y1 = self._elastic(y0, th0, L0, Mz, 0.5 * dt)
        th1, L1 = self._rigid(th0, L0, y1, Mz, dt)
        y2 = self._elastic(y1, th1, L1, Mz, 0.5 * dt)
        work = st.work
        if Mz != 0.0:
            la = self._loads_at
            if self.p.follower:  # t_q·q is carried in the extended vector
                work += Mz * (th1 - th0 + float(y2[la + 2] - y0[la + 2]))
            else:
                work += self._dead_potential(th0, y0, Mz) - self._dead_potential(th1, y2, Mz)
        if not (math.isfinite(th1) and math.isfinite(L1) and math.isfinite(y2.sum())):
            raise ReducedStepFailure(f"non-finite state after a step of {dt!r} s with Mz={Mz!r}")
        # the body-frame elasticity is linearized: its measured error grows with the deflection
        # ratio ε and with ω/Ω₁ (docs/reduced.md); beyond the validated range the step is refused
        omega = L1 / self._I0
        if self.validity_margin(omega, Mz) < 0.0:
            raise ReducedStepFailure(
                f"spin rate {omega:.4g} rad/s with Mz = {Mz:.4g} N m: deflection ratio "
                f"{self.deflection_ratio(omega, Mz):.3g} (limit {self.deflection_limit:.3g}) or "
                f"|ω| above {self.spin_fraction} of the first elastic frequency "
                f"({self._Om[0]:.4g} rad/s), outside the validated range of the reduced model")
        self._y = y2
        self._s = ReducedState(st.t + dt, th1, L1, st.q, st.v, Mz, work)
        self.stats["steps"] += 1

    def _elastic(self, y, th, L, Mz, tau):
        """E(τ): exact flow of q̈ + K(θ, L) q = f over τ with θ, L frozen, f = Fm z + 2ω G q̇ held.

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
        q1 = V @ (qs + cw * dq + (sw / w) * vh)
        v1 = V @ (cw * vh - (w * sw) * dq)
        return np.concatenate((q1, v1, self._Cg @ q1))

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

    def _torque_coefficients(self, y, Mz):
        """Moment about the pivot τ(θ) = T₀ + P_c cos θ + P_s sin θ for frozen q [N m]
        (y the extended vector)."""
        cxq, cyq, tqq, jqq = y[self._loads_at:self._loads_at + 4].tolist()
        _, kx, ky = self._second_order(y[:self.m])
        Sx, Sy = self._gx + cxq - 0.5 * kx, self._gy + cyq - 0.5 * ky
        if self.p.follower:
            return Mz, Sx, -Sy
        return 0.0, Sx + Mz * (1.0 - jqq), -Sy - Mz * tqq

    def _dead_potential(self, th, y, Mz) -> float:
        """Potential of the fixed-direction drive traction, −Mz f_tᵀ R(θ)(X + Φq) [J]."""
        tqq, jqq = y[self._loads_at + 2:self._loads_at + 4].tolist()
        return -Mz * (math.sin(th) * (1.0 - jqq) + math.cos(th) * tqq)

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
            if not rate * h <= _ETA4 * _MAX_RIGID_STAGES:
                raise ReducedStepFailure(f"rate {rate:.3g} rad/s over h = {h!r} s would need "
                                         f"more than {_MAX_RIGID_STAGES} rigid sub-steps")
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
