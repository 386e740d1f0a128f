"""Reduced ("floating frame of reference") pendulum: rigid rotation θ plus a few elastic shapes.

Kinematics (Shabana, *Dynamics of Multibody Systems*, ch. 5; the mean-axis frame of
`fmu_pendulum.body.modes`): a material point with reference position X is at

    x = R(θ) (X + Φ q),     Φ (n × m) body-frame shapes, ΦᵀMΦ = I, ΦᵀKΦ = diag(Ω²),

on the same NGSolve mesh, space and material as the full model, linearized about the reference
configuration (`fmu_pendulum.body.operators.assemble`). With J the +90° rotation of every vector dof,
a = ΦᵀMX, G = ΦᵀJᵀMΦ (antisymmetric), I(q) = XᵀMX + 2aᵀq + qᵀq, the exact Lagrangian gives

    T = ½ ω² I(q) + ω qᵀG q̇ + ½ q̇ᵀq̇,     L = ∂T/∂ω = ω I(q) + qᵀG q̇   (angular momentum)
    dL/dt = τ(θ, q)                                                         (rigid rotation)
    q̈ + Ω² q = ω²(a + q) + 2ω G q̇ + ω̇ G q + F(θ, Mz)                       (elastic)

centrifugal ω²(a + q), Coriolis 2ωGq̇ and Euler ω̇Gq terms; F holds gravity rotated into the body
frame and the drive traction. The follower drive acts on θ with exactly Mz (D normalizes its
traction, weight x/r_rod on the hinge edge, to unit moment) and loads the modes with Mz Φᵀf_t;
a fixed-direction drive is a dead load of the same traction (its torque falls as cos θ).
The mean-axis frame makes aᵀ… the only rigid/elastic mass coupling at q = 0 (Xᵀ Jᵀ M Φ = 0).

Time step (one of size h, torque held; `flows`): Strang splitting E(h/2) ∘ R(h) ∘ E(h/2) of
  R: θ, L with the elastic coordinates and momenta p = q̇ − ωGq frozen: a one-degree-of-freedom
     pendulum L̇ = T₀ + P_c cos θ + P_s sin θ, θ̇ = (L − qᵀGp)/(I(q) − |Gq|²), integrated by a
     symmetric Störmer–Verlet composition (Yoshida 4th or 8th order, sub-stepped so that the rate
     times the sub-step stays below a bound) -- exact when the torque is constant;
  E: q, q̇ with θ, L frozen: the oscillators q̈ + K(θ, ω) q = f with the pre-stressed stiffness
     K = diag(Ω²) − ω² I + ω² D_c + sin θ D_x + cos θ D_y (centrifugal softening and the preload
     stiffening of `stiffening`) diagonalized (the eigenbasis of a cell of a (θ, ω²) grid, the
     coupling it leaves out bounded at every half step, `bases`) and propagated exactly
     with the force f (slow loads, Coriolis) held over the half step, so no mode is amplified
     or phase-distorted at any Ω h and a constant load gives the exact static deflection.

The preload terms enter the Lagrangian too (inertia I(q) − qᵀD_c q, gravity potential
+ ½qᵀ(sin θ D_x + cos θ D_y)q). Validity (`validity`): `deflection_ratio`, `validity_margin`,
`spin_limit`; a body whose static deflection under gravity exceeds 5 % of its length is refused
at construction.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..body.corotation import perp, rotate_by
from ..body.geometry import make_mesh
from ..body.material import NeoHookean
from ..body.modes import ConstrainedSolver, ModalBasis, compute_basis, frame_constraints
from ..body.operators import assemble
from ..body.outputs import ElasticOutputs
from ..accuracy import Accuracy
from ..params import PendulumParams
from ..rigid import RigidProperties
from ..stepping import (SteppedModel, check_initial, check_inputs, check_positive, peak_rate,
                        steps_at_rate)
from .bases import BasisCache
from .flows import ReducedStepFailure, Scratch, StrangFlows
from .stiffening import Shortening, stretch_stiffness
from .validity import DEFLECTION_LIMIT, MAX_SPIN_FRACTION, ValidityRange, error_rate

DEFAULT_N_MODES = 8  # tip deflection converged to 0.6 % on very_soft (4: 5.9 %, 12: 0.5 %)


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
    dissipated: float = 0.0  # energy the modal damping dissipated since the start [J]
    estimate: float = 0.0    # the θ error estimate so far [rad] (`validity.error_rate`)

    def copy(self) -> "ReducedState":
        """A deep copy (arrays copied)."""
        return ReducedState(self.t, self.theta, self.L, self.q.copy(), self.v.copy(),
                            self.Mz_last, self.work, self.dissipated, self.estimate)


class ReducedPendulum(StrangFlows, ValidityRange, SteppedModel, ElasticOutputs):
    """Floating-frame reduced pendulum with the full model's interface (the "reduced" fidelity).

    Parameters
    ----------
    params : PendulumParams, optional
        The body (default: the steel defaults).
    theta0, omega0 : float
        Initial rigid angle [rad] and rate [rad/s]; the body starts undeformed.
    n_modes : int
        Normal modes in the basis; 2–5 static correction shapes are added (torque traction,
        body-frame gravity, centrifugal, rotated traction for a fixed load).
    mesh : ngsolve.Mesh, optional
        A mesh of the body (`body.geometry.make_mesh` by default).
    accuracy : fmu_pendulum.accuracy.Accuracy, optional
        What the run asks of θ (a step whose error estimate leaves theta_tol is refused).
    guard : bool
        True: steps beyond the validated range are refused (`validity`). False only to
        measure the model's error beyond it.

    Raises
    ------
    TooSoftForReduced
        The body's static deflection under gravity is beyond linear elasticity.
    """

    fidelity_name = "reduced"

    def __init__(self, params: PendulumParams | None = None, theta0: float = 0.0,
                 omega0: float = 0.0, n_modes: int = DEFAULT_N_MODES, mesh=None,
                 guard: bool = True, accuracy: Accuracy | None = None):
        self.p = (params or PendulumParams()).validate()
        self.accuracy = accuracy or Accuracy()
        self.theta0, self.omega0 = check_initial(theta0, omega0)
        if int(n_modes) != n_modes or n_modes < 0:
            raise ValueError(f"n_modes must be an integer >= 0, got {n_modes!r}")
        self.spin_fraction = MAX_SPIN_FRACTION if guard else math.inf
        self.deflection_limit = DEFLECTION_LIMIT if guard else math.inf
        self.mesh = mesh if mesh is not None else make_mesh(self.p)
        self.material = NeoHookean(self.p)
        self.rigid = RigidProperties.from_mesh(self.mesh, self.p)
        self.ops = assemble(self.mesh, self.p)
        self._precompute(int(n_modes))
        # the Kelvin–Voigt factor [s] (`body.damping`)
        self.beta = self.modal.damping_beta if self.p.damping_ratio else 0.0
        self._scratch = Scratch(self.m)
        self._bases = BasisCache(self._Om2, self._Kc, self._Kx, self._Ky, self._G, self._Fm,
                                 self._lin, self.beta)
        self.stats = {"steps": 0, "rigid_stages": 0}
        self._schedules = {}
        self.reset()

    # ------------------------------------------------------------------ setup
    def _precompute(self, n_modes: int):
        """The basis and every product of it the steps need."""
        p, ops = self.p, self.ops
        M, X = ops.M, ops.X
        ns = X.shape[0] // 2
        f_t = ops.f_torque                         # drive traction per unit torque, body frame
        f_grav = ops.f_grav * (p.g_eff / p.g) if p.g > 0 else np.zeros_like(ops.f_grav)
        solver = ConstrainedSolver(ops, frame_constraints(ops))
        self.modes: ModalBasis = compute_basis(ops, n_modes, self._basis_loads(), solver)
        Phi = self.modes.Phi
        self.m = Phi.shape[1]
        self._Om2 = self.modes.omega2.copy()
        self._Om = np.sqrt(self._Om2)
        self._Om1 = float(self._Om[0])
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
        self._lin = np.vstack([self._a, self._cx, self._cy, self._tq, self._jq])
        self._f_t, self._f_grav = f_t, f_grav
        self._precompute_preloads(solver, f_t, f_grav, ns)
        # (I − K_c) q and lin q: the products of `_products`
        self._Bm = np.vstack([np.eye(self.m) - self._Kc, self._lin])

    def _basis_loads(self) -> list:
        """The body-frame loads whose static responses join the basis."""
        p, ops = self.p, self.ops
        loads = [ops.f_torque, ops.M @ ops.X]      # drive traction, centrifugal field
        if p.gravity and p.g > 0:
            # body-frame gravity, both directions (J acts dof-wise: M has equal x/y blocks)
            loads += [ops.f_grav, perp(ops.f_grav)]
        if not p.follower:
            loads.append(perp(ops.f_torque))       # dead load seen from the rotating frame
        return loads

    def _precompute_preloads(self, solver, f_t, f_grav, ns: int):
        """The preloads' static responses, the validated range's deflection scales, the preload
        stiffening and its shortening field (`stiffening`)."""
        p, ops, X = self.p, self.ops, self.ops.X
        fy = f_grav[ns:]
        # preloads per unit ω², sin θ, cos θ: centrifugal field, body-frame gravity x and y
        pre = np.column_stack([ops.M @ X, np.concatenate([fy, 0 * fy]), f_grav])
        self._u_pre = solver.solve(pre)          # (n, 3) static responses with inertia relief
        self._check_static_deflection(ns)
        u_c, u_t, length = self._u_pre[:, 0], solver.solve(f_t)[:, 0], p.l_center + p.r_head
        self._defl_c = float(np.max(np.hypot(u_c[:ns], u_c[ns:]))) / length   # per (rad/s)²
        self._defl_t = float(np.max(np.hypot(u_t[:ns], u_t[ns:]))) / length   # per N m
        self._Kc, self._Kx, self._Ky = stretch_stiffness(self.mesh, ops.V, self.material, p,
                                                         self.modes.Phi, self._u_pre)
        self.shortening = Shortening(pre, self._u_pre, (self._Kc, self._Kx, self._Ky))

    # ------------------------------------------------------------------ state
    def reset(self):
        """Back to the rigid initial state (θ0, ω0), undeformed, at t = 0."""
        qv = np.zeros((2, self.m))
        self._commit(0.0, self.theta0, self.omega0 * self._I0, qv, 0.0, 0.0, 0.0,
                     self._products(qv[0]), 0.0)

    def _commit(self, t, th, L, qv, Mz, work, dissipated, P, estimate):
        """Make (t, θ, L, [q; q̇] (2, m), Mz, work, dissipated, the error estimate) the state;
        P = `_products(q)`. The array is never written into afterwards (a step makes a new one)."""
        self._t, self._th, self._L, self._qv = t, th, L, qv
        self._q, self._v = qv[0], qv[1]
        self._Mz, self._work, self._diss, self._P = Mz, work, dissipated, P
        self._est = estimate
        self._om = L / (self._I0 + 2.0 * P[1] + P[0])     # `_inertia_of`, inline (every step)

    def _products(self, q) -> tuple:
        """(qᵀ(I − K_c)q, a·q, c_x·q, c_y·q, t_q·q, j_q·q): what ω, the drive's work and the next
        step need of q, a pure function of the state."""
        sc = self._scratch
        np.dot(self._Bm, q, out=sc.bq)
        return (float(np.dot(sc.bq_head, q)), *sc.bq_lin.tolist())

    def _inertia_of(self, P) -> float:
        """I(q) of `_inertia` from the products P of q."""
        return self._I0 + 2.0 * P[1] + P[0]

    def get_state(self) -> ReducedState:
        """A copy of the state (`ReducedState`): restoring it reproduces the continuation bit for bit."""
        return ReducedState(self._t, self._th, self._L, self._q.copy(), self._v.copy(),
                            self._Mz, self._work, self._diss, self._est)

    def set_state(self, state: ReducedState):
        """Restore a state of `get_state` (ValueError if it has another number of elastic coordinates)."""
        if np.shape(state.q) != (self.m,) or np.shape(state.v) != (self.m,):
            raise ValueError(f"state does not belong to this model ({self.m} elastic coordinates)")
        qv = np.array([state.q, state.v], dtype=float)
        self._commit(float(state.t), float(state.theta), float(state.L), qv,
                     float(state.Mz_last), float(state.work), float(state.dissipated),
                     self._products(qv[0]), float(state.estimate))

    def _set_time(self, t: float):
        self._t = t

    # ------------------------------------------------------------------ outputs
    @property
    def t(self) -> float:
        """Time [s]."""
        return self._t

    @property
    def theta(self) -> float:
        """Frame angle [rad], unwrapped; equals the full model's best-fit rotation proxy."""
        return self._th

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
        return self._om

    @property
    def alpha(self) -> float:
        """L̇ / I [rad/s²]: the moment about the pivot under the held torque over the inertia."""
        _, kx, ky = self._second_order(self._q)
        _, _, cxq, cyq, tqq, jqq = self._P
        T0, Pc, Ps = self._torque_coefficients(kx, ky, cxq, cyq, tqq, jqq, self._Mz)
        th = self._th
        return (T0 + Pc * math.cos(th) + Ps * math.sin(th)) / self._inertia_of(self._P)

    @property
    def error_estimate(self) -> float:
        """|θ − converged θ| so far, estimated [rad]: the measured error law of the validated
        range (`validity.error_rate`) charged for every step at its deflection ratio."""
        return self._est

    def angular_momentum(self) -> float:
        """Angular momentum about the pivot [kg m²/s]."""
        return self._L

    def energy(self) -> dict:
        """Kinetic, strain, gravity energy and total [J], and the drive work [J]."""
        q, v = self._q, self._v
        om = self._frame_rate(self._L, q, v)
        vel = v - om * (self._G @ q)  # p = q̇ − ωGq: T = ½ω²(I − |Gq|²) + ½|p|²
        Gq = self._G @ q
        kin = 0.5 * om * om * (self._inertia(q) - float(Gq @ Gq)) + 0.5 * float(vel @ vel)
        strain = 0.5 * float(self._Om2 @ (q * q))
        grav = self._gravity_energy(self._th, q)
        return {"kinetic": kin, "strain": strain, "gravity": grav,
                "total": kin + strain + grav, "work": self._work, "dissipated": self._diss}

    def _gravity_energy(self, th, q) -> float:
        """−f_gravᵀ x, zero at the pivot height, as in the full model [J]."""
        _, kx, ky = self._second_order(q)
        Sx = self._gx + float(self._cx @ q) - 0.5 * kx
        Sy = self._gy + float(self._cy @ q) - 0.5 * ky
        return -(math.sin(th) * Sx + math.cos(th) * Sy)

    def elastic_displacement(self) -> np.ndarray:
        """Body-frame elastic displacement Φq as a coefficient vector (n,) [m]."""
        return self.modes.Phi @ self._q

    def tip_deflection(self) -> float:
        """As FieldOutputs.tip_deflection (the body-frame field is Φq), without the field."""
        return float(self._tip_q @ self._q)

    def displacement_vector(self) -> np.ndarray:
        """Global displacement R(θ)(X + Φq) − X as coefficients on the vector space (n,) [m]."""
        return rotate_by(self.ops.X + self.elastic_displacement(), self.theta) - self.ops.X

    @property
    def frame_rate(self) -> float:
        """θ̇ of the body frame [rad/s] (handover.py maps states through it)."""
        return self._frame_rate(self._L, self._q, self._v)

    def pre_stressed_eigenvalues(self, theta: float, omega: float) -> np.ndarray:
        """The eigenvalues of the pre-stressed modal stiffness K(θ, ω²) (`bases`), ascending
        [1/s²]."""
        return self._bases.exact(theta, omega * omega).LF[: self.m, 0].copy()

    # ------------------------------------------------------------------ stepping
    def advance(self, Mz: float, H: float, dt_max: float):
        """`SteppedModel.advance`: equal internal steps by the rule of `stepping.internal_steps`
        (with `rigid_alpha`), landing on t + H; atomic."""
        Mz, H = check_inputs(Mz, H)
        dt_max = check_positive("dt_max", dt_max)
        self.advance_at(Mz, H, dt_max, peak_rate(self._om, self.rigid_alpha(Mz), H))

    def advance_at(self, Mz: float, H: float, dt_max: float, peak_rate: float):
        """`advance` for a caller that has checked Mz [N m], H [s] and dt_max [s]
        (`stepping.check_inputs`, `stepping.check_positive`) and has the step's peak rate
        max(|ω|, |ω + α H|) [rad/s] (α: `rigid_alpha`), as fidelity auto does."""
        n = steps_at_rate(H, dt_max, peak_rate, self.dtheta_max, Mz)
        self._atomic(Mz, H / n, n, self._t + H)

    def rigid_alpha(self, Mz: float) -> float:
        """`rigid.RigidProperties.alpha` at the current θ [rad/s²], in floats."""
        r = self.rigid
        return (Mz - r.mass * r.g * r.l_com * math.sin(self._th)) / r.inertia

    def checkpoint(self) -> tuple:
        """The state without copies, for `restore` (a step replaces the state's arrays and never
        writes into them): what `get_state` is, cheaper, for a caller that only rolls back."""
        return (self._t, self._th, self._L, self._qv, self._Mz, self._work, self._diss, self._P,
                self._est)

    def restore(self, checkpoint: tuple):
        """Back to the state of a `checkpoint` of this model."""
        self._commit(*checkpoint)

    def _atomic(self, Mz: float, dt: float, n: int, t_end: float):
        """`SteppedModel._atomic` with a `checkpoint`."""
        saved = self.checkpoint()
        try:
            for _ in range(n):
                self._step(Mz, dt)
        except BaseException:
            self.restore(saved)
            raise
        self._t = t_end  # no accumulated round-off in the communication time

    def _step(self, Mz: float, dt: float):
        """One Strang step of dt [s] with the torque Mz [N m] held (module docstring)."""
        th0, P0 = self._th, self._P
        th1, L1, qv, dissipated = self._strang(th0, self._L, self._qv, P0[1], Mz, dt)
        P = self._products(qv[0])
        work = self._work
        if Mz != 0.0:
            if self.p.follower:  # the drive turns with the frame and the modes' t_q·q
                work += Mz * (th1 - th0 + (P[4] - P0[4]))
            else:
                work += self._dead_potential(th0, P0, Mz) - self._dead_potential(th1, P, Mz)
        # q·q is in P[0]; q̇ follows from finite θ, L and q (exact propagation)
        if not math.isfinite(th1 + L1 + P[0]):
            raise ReducedStepFailure(f"non-finite state after a step of {dt!r} s with Mz={Mz!r}")
        # the body-frame elasticity is linearized: its measured error grows with the deflection
        # ratio ε and with ω/Ω₁ (`validity`); beyond the validated range the step is refused
        omega = L1 / self._I0
        margin, eps = self.margin_and_ratio(omega, Mz)
        if margin < 0.0:
            raise ReducedStepFailure(
                f"spin rate {omega:.4g} rad/s with Mz = {Mz:.4g} N m: deflection ratio "
                f"{eps:.3g} (limit {self.deflection_limit:.3g}) or "
                f"|ω| above {self.spin_fraction} of the first elastic frequency "
                f"({self._Om[0]:.4g} rad/s), outside the validated range of the reduced model")
        self._commit(self._t + dt, th1, L1, qv, Mz, work, self._diss + dissipated, P,
                     self._est + dt * error_rate(eps))
        self.stats["steps"] += 1
