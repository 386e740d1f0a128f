"""Full-fidelity FEM pendulum: nonlinear plane-stress elastodynamics with an energy–momentum scheme.

Time integration (Simo & Tarnow 1992; README, "The full model's integrator"): with u_n, v_n
known and the drive torque held constant over [t_n, t_n+1],

    M (v_n+1 − v_n)/dt = f_ext(u_mid) − ∫ h F_mid S(C_avg) : ∇w dx − Bᵀλ,     B u_n+1 = 0,
    (u_n+1 − u_n)/dt = (v_n + v_n+1)/2,

with F_mid = I + ∇(u_n + u_n+1)/2 and C_avg = (C_n + C_n+1)/2, S(C_avg) with Gonzalez's
discrete-gradient correction (elastic.py). Because the stress is symmetric and pushed forward with
the midpoint gradient, the scheme conserves angular momentum exactly, and the correction makes
the internal work equal the strain energy change, so energy is conserved exactly for the
Neo-Hookean law too (without it: to O(|ΔC|³)), which is what keeps long spins and swings
bounded where plain Newmark on total-Lagrangian displacements blows up. There is no acceleration
state, so a torque that jumps between steps acts over the whole step (no half-step lag). The step
is composed to fourth order (`stepping.COMPOSITIONS`).

Nonlinear solve: quasi-Newton with the co-rotated tangent (2/dt²) M + ½ K_T(ū) of tangent.py
(K_T with the stress stiffening of the deformation ū it was built at; ū = 0, the small-strain
K₀, until the body deforms enough to matter), rotated to the current angle as Q_mid A Q_n+1ᵀ.
Each iteration is one vectorized residual (elastic.py), one back-substitution and two vector
rotations, accelerated by Anderson mixing of the last updates (`AndersonHistory`); the
predictor carries the last stage's co-rotated deformation rate on. An iteration not converged
after `refresh_after` iterations refreshes the tangent at the iterate, after `full_after` it
switches to full Newton (the exact tangent, tangent.py); one that runs away (newton.DIVERGED)
goes back to its best iterate and on in full Newton, whose updates are cut back until the
residual decreases. A step whose Newton iteration fails is retried as two half steps, recursively; when that also
fails, `NewtonFailure` is raised with the state unchanged.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import ngsolve as ngs
import numpy as np
from ngsolve import (BilinearForm, Cof, FESpace, GridFunction, Grad, Id, InnerProduct,
                     NumberSpace, Parameter, ds, specialcf)

from .beam import cantilever_frequency, static_deflection
from .corotation import perp, rotate_by, rotate_exactly, rotate_with_pair, unwrap
from .elastic import ElasticForce
from .errors import StepFailure
from .geometry import HINGE, make_mesh
from .linear import assemble, torque_weight
from .material import NeoHookean
from .modes import ModalBasis, compute_basis
from .params import PendulumParams
from .rigid import RigidProperties
from .newton import (AUTO_YOSHIDA_TURN, AUTO_YOSHIDA_UP_TO, DIVERGED,  # noqa: F401
                     LINE_SEARCH_HALVINGS, SCHEMES, TOL_ENERGY, TOL_FLOOR, TOL_REL, G_SCALE,
                     PREDICT_REFLECT, AndersonHistory, SolverOptions, midpoint_suffices)
from .stepping import COMPOSITIONS, SteppedModel, check_initial
from .stress import FieldOutputs
from .tangent import CorotatedTangent, ExactTangent
from .vibration import EXCITED_COUPLING, EXCITED_RELEASE, FirstModeMonitor


ngs.SetNumThreads(1)  # one thread: bit-for-bit reproducible assembly and solves


class NewtonFailure(StepFailure):
    """The nonlinear solve of a step did not converge, even after step halving."""
    kind = "Newton failure"


@dataclass
class FEMState:
    """Everything the integrator needs to continue: restoring it reproduces the run bit for bit."""
    t: float
    u: np.ndarray        # displacement and hinge multipliers
    v: np.ndarray        # velocity (multiplier entries unused)
    theta: float         # unwrapped rigid proxy angle
    Mz_last: float
    work: float          # work done by the drive torque since the start [J]
    geo_rot: float = 0.0  # geometric stiffness along the rigid rotation at the end of the step
    u_tan: np.ndarray | None = None   # co-rotated displacement of the Newton tangent (None: 0)
    du_bar: np.ndarray | None = None  # co-rotated displacement rate of the last stage [m/s]
    excited: bool = False  # the last advance() ran under the excited-body rule (vibration.py)
    dt_last: float = 0.0   # the last stage's step [s]: dt_last·du_bar is its co-rotated increment

    def copy(self) -> "FEMState":
        def c(a):
            return None if a is None else a.copy()
        return FEMState(self.t, self.u.copy(), self.v.copy(), self.theta, self.Mz_last,
                        self.work, self.geo_rot, c(self.u_tan), c(self.du_bar), self.excited,
                        self.dt_last)


class FullPendulum(SteppedModel, FieldOutputs):
    """Deformable pendulum driven by a follower torque at the hinge (the "full" fidelity).

    Parameters are a `PendulumParams`; θ0 [rad] and ω0 [rad/s] set a rigid initial rotation and
    rigid velocity field. Use `step(Mz, dt)` or `advance(Mz, H, dt_max)` (stepping.py); read
    `theta`, `omega`, `alpha`, `energy()`, `angular_momentum()`; `stress()` only when stresses
    are wanted.
    """

    def __init__(self, params: PendulumParams | None = None, theta0: float = 0.0,
                 omega0: float = 0.0, options: SolverOptions | None = None, mesh=None):
        self.p = (params or PendulumParams()).validate()
        self.theta0, self.omega0 = check_initial(theta0, omega0)
        self.opt = options or SolverOptions()
        if self.opt.scheme not in SCHEMES:
            raise ValueError(f"unknown scheme {self.opt.scheme!r}, choose from {sorted(SCHEMES)}")
        self.dtheta_max = self.opt.dtheta_max
        self.tol_u = self.opt.tol_u if self.opt.tol_u is not None else \
            max(TOL_FLOOR, TOL_REL * static_deflection(self.p))
        self.mesh = mesh if mesh is not None else make_mesh(self.p)
        self.material = NeoHookean(self.p)
        self.rigid = RigidProperties.from_mesh(self.mesh, self.p)
        self.mgl = self.rigid.mass * G_SCALE * self.rigid.l_com  # energy scale [J]
        self.tol_energy = TOL_ENERGY * self.mgl
        self.ops = assemble(self.mesh, self.p)
        self.stats = {"steps": 0, "stages": 0, "newton_iterations": 0, "rejections": 0,
                      "factorizations": 0, "tangent_refreshes": 0, "full_newton_steps": 0,
                      "excited_steps": 0, "newton_restarts": 0, "line_search_cuts": 0}
        self.vibration = FirstModeMonitor(self)
        self._omega_estimate = cantilever_frequency(self.p)  # ≤ the first elastic one [rad/s]
        self._excited = False
        self._omega_of, self._omega = None, 0.0  # `omega` of the state object _omega_of
        self._build_spaces()
        self._build_forms()
        self._precompute_vectors()
        self.tangent = CorotatedTangent(self.fes, self.nV, self.p, self.material,
                                        self.elastic.rules, self._hinge_form(), self._X, self._M)
        self.reset()

    # ------------------------------------------------------------------ setup
    def _build_spaces(self):
        self.V = self.ops.V
        q = NumberSpace(self.mesh, definedon=self.mesh.Boundaries(HINGE))
        self.fes = FESpace([self.V, q, q])           # [x-components | y-components | λx, λy]
        self.nV = self.V.ndof
        self.gf = GridFunction(self.fes)             # u_n+1 (the Newton iterate)
        self.gf_old = GridFunction(self.fes)         # u_n
        self._u = self.gf.vec.FV().NumPy()
        self._u_old = self.gf_old.vec.FV().NumPy()
        self._tmp = self.gf.vec.CreateVector()
        self._tmp2 = self.gf.vec.CreateVector()

    def _cf(self, expr):
        if not self.opt.compile:
            return expr
        return expr.Compile(realcompile=self.opt.realcompile, wait=True)

    def _hinge_form(self):
        """κ ∫ (u·μ + w·λ) ds: the hinge rows B u = 0 and their reactions Bᵀλ, scaled by κ = E h
        to the size of the stiffness entries."""
        (u, lx, ly), (w, mx, my) = self.fes.TnT()
        return self._kappa * (u[0] * mx + u[1] * my + w[0] * lx + w[1] * ly) * ds(HINGE)

    def _build_forms(self):
        p, mat = self.p, self.material
        (u, _, _), (w, _, _) = self.fes.TnT()
        un = self.gf_old.components[0]  # u_n
        self._kappa = p.E * p.thickness
        self.elastic = ElasticForce(self.mesh, self.V, mat, p.order, p.thickness)
        rules = self.elastic.rules
        # follower traction at the midpoint configuration, t0 = p0 w(X) cof(F_mid) N
        self._p0 = Parameter(0.0)
        Fb = Id(2) + 0.5 * (Grad(u).Trace() + Grad(un).Trace())
        t_follow = self._p0 * torque_weight(p) * (Cof(Fb) * specialcf.normal(2))
        self._a_follow = BilinearForm(self.fes, nonassemble=True)
        self._a_follow += self._cf(-InnerProduct(t_follow, w)) * ds(HINGE)
        self.exact = ExactTangent(self.fes, p, mat, rules, self._hinge_form(), un, self._cf,
                                  t_follow if p.follower else None)

    def _precompute_vectors(self):
        ops, p = self.ops, self.p
        self._X = ops.X                      # reference positions
        self._M = ops.M.copy()  # without the stored zeros of the x-y coupling blocks (half
        self._M.eliminate_zeros()  # its entries): the same products, bit for bit, at half the work
        self._MX = ops.M @ ops.X
        self._s_vec, self._c_vec = ops.s_vec, ops.c_vec
        self._c0 = float(ops.X @ self._MX)
        self._f_grav = ops.f_grav if p.gravity else None
        self._f_fixed = None if p.follower else ops.f_torque
        self.terms = ("elastic", "inertia", "hinge",
                      "follower_torque" if p.follower else "fixed_torque") \
            + (("gravity",) if p.gravity else ())

    # ------------------------------------------------------------------ state
    def reset(self):
        """Back to the initial rigid state (θ0, ω0) at t = 0."""
        xr = rotate_by(self._X, self.theta0)
        u = np.zeros(self.fes.ndof)
        u[: self.nV] = xr - self._X
        v = np.zeros(self.fes.ndof)
        v[: self.nV] = self.omega0 * perp(xr)
        self._zero_tan = np.zeros(self.nV)
        self._state = FEMState(0.0, u, v, self.theta0, 0.0, 0.0)

    def get_state(self) -> FEMState:
        return self._state.copy()

    def set_state(self, state: FEMState):
        if state.u.shape != (self.fes.ndof,) or state.v.shape != (self.fes.ndof,) or any(
                a is not None and a.shape != (self.nV,) for a in (state.u_tan, state.du_bar)):
            raise ValueError("state does not belong to this mesh")
        self._state = state.copy()

    def _set_time(self, t: float):
        self._state.t = t

    def state_from_fields(self, t, theta, u, v, Mz_last, work) -> FEMState:
        """The state of a global displacement u and velocity v (n,) at the proxy angle θ, with
        no Newton history (hinge multipliers 0, reference tangent): a hand-over (auto.py)."""
        uf, vf = np.zeros(self.fes.ndof), np.zeros(self.fes.ndof)
        uf[: self.nV], vf[: self.nV] = u, v
        return FEMState(float(t), uf, vf, float(theta), float(Mz_last), float(work))

    # ------------------------------------------------------------------ outputs
    @property
    def ndof(self) -> int:
        """Unknowns of the nonlinear system (displacement and hinge multipliers)."""
        return self.fes.ndof

    @property
    def t(self) -> float:
        return self._state.t

    @property
    def theta(self) -> float:
        """Rigid proxy angle [rad], unwrapped (continuous over full turns)."""
        return self._state.theta

    @property
    def omega(self) -> float:
        """Rigid proxy angular velocity L/I about the pivot [rad/s]."""
        st = self._state
        if self._omega_of is not st:  # states are replaced, never changed in place
            xc = self._X + st.u[: self.nV]
            self._omega = self._angular_momentum(xc, st.v) / float(xc @ (self._M @ xc))
            self._omega_of = st
        return self._omega

    @property
    def alpha(self) -> float:
        """Angular acceleration consistent with the held torque at the current θ [rad/s²]."""
        return float(self.rigid.alpha(self.theta, self._state.Mz_last))

    def angular_momentum(self) -> float:
        """Angular momentum about the pivot [kg m²/s]."""
        return self._angular_momentum(self._X + self._state.u[: self.nV], self._state.v)

    def energy(self) -> dict:
        """Kinetic, strain and gravity energy and their total [J], and the drive's work [J]."""
        st, nV = self._state, self.nV
        kin = 0.5 * float(st.v[:nV] @ (self._M @ st.v[:nV]))
        strain = self.elastic.energy(st.u[:nV])
        grav = 0.0 if self._f_grav is None else -float(self._f_grav @ (self._X + st.u[:nV]))
        return {"kinetic": kin, "strain": strain, "gravity": grav,
                "total": kin + strain + grav, "work": st.work}

    def displacement_vector(self) -> np.ndarray:
        """Global displacement coefficients on the vector space (n,) [m]."""
        return self._state.u[: self.nV].copy()

    @functools.cached_property
    def modes(self) -> ModalBasis:
        """The body's first normal mode (`modes.compute_basis`), computed on first use."""
        return compute_basis(self.ops, 1, [])

    # ------------------------------------------------------------------ stepping
    def step(self, Mz: float, dt: float):
        self._excited = False  # a single step is taken as asked
        super().step(Mz, dt)

    def _min_internal_steps(self, Mz: float, H: float, n: int) -> int:
        """The excited-body rule (vibration.py): with scheme "auto", internal steps of at most
        opt.excited_dt with Suzuki's composition from the step where the first mode's coupling
        Q to the spin exceeds EXCITED_COUPLING until it falls below EXCITED_RELEASE."""
        self._excited = False
        if self.opt.scheme != "auto" or self.opt.excited_dt is None:
            return n
        q = self.vibration.coupling(self._state, self.omega,
                                    float(self.rigid.alpha(self.theta, Mz)), Mz, H / n,
                                    self._composition(H / n, Mz))
        if q <= (EXCITED_RELEASE if self._state.excited else EXCITED_COUPLING):
            return n
        self._excited = True
        self.stats["excited_steps"] += 1
        return max(n, math.ceil(H / self.opt.excited_dt - 1e-9))

    def _step(self, Mz: float, dt: float):
        self._step_halving(Mz, dt, self.opt.max_halvings)
        self.stats["steps"] += 1

    def _step_halving(self, Mz, dt, halvings):
        saved = self._state.copy()
        try:
            for gamma in self._composition(dt, Mz):
                self._solve_step(Mz, gamma * dt)
        except NewtonFailure:
            if halvings <= 0:
                raise
            self._state = saved
            self.stats["rejections"] += 1
            self._step_halving(Mz, dt / 2, halvings - 1)
            self._step_halving(Mz, dt / 2, halvings - 1)

    def _composition(self, dt: float, Mz: float):
        """The stage fractions of the internal step dt [s] under the held torque Mz [N m];
        "auto" (newton.py): Suzuki's 5 stages while excited, above AUTO_YOSHIDA_UP_TO or a
        turn of AUTO_YOSHIDA_TURN, else the midpoint rule alone where its error on the rigid
        proxy stays within EM2_BUDGET, else Yoshida's 3."""
        scheme = self.opt.scheme
        if scheme == "auto":
            om = self.omega
            if self._excited or abs(dt) > AUTO_YOSHIDA_UP_TO or abs(om * dt) > AUTO_YOSHIDA_TURN:
                scheme = "suzuki4"
            elif midpoint_suffices(self.rigid, self.theta, om, Mz, dt):
                scheme = "em2"
            else:
                scheme = "yoshida4"
        return COMPOSITIONS[scheme]

    def _solve_step(self, Mz: float, dt: float):
        """One energy–momentum step of dt (a stage of the composition)."""
        st = self._state
        self._u_old[:] = st.u
        self._p0.Set(Mz / self.ops.D if self.p.follower else 0.0)
        self._u_tan = self._zero_tan if st.u_tan is None else st.u_tan
        self._predict(st, Mz, dt)
        self.elastic.begin_step(self._u_old[: self.nV])
        geo_rot = self._newton(st, Mz, dt)
        self._finish_step(st, Mz, dt, geo_rot)
        self.stats["stages"] += 1

    def _predict(self, st: FEMState, Mz: float, dt: float):
        """Initial iterate: the last configuration rotated rigidly about the pivot by the rigid
        Taylor increment, mapped through the midpoint rule's rotation kinematics (a rotation by
        ω·dt becomes 2·atan(ω·dt/2)), with the elastic part extrapolated: on a body whose
        modes the stage does not resolve (cantilever estimate of the first one times |dt| at
        least newton.PREDICT_REFLECT) the midpoint rule reflects every mode about its
        quasi-static state (q_n+1 − q_s ≈ −(q_n − q_s) for Ω|dt| ≫ 1), so the iterate starts
        from the configuration before the last stage (q_s taken as the last stage's mid-point);
        otherwise the last stage's co-rotated elastic rate is carried on."""
        nV, u, uo = self.nV, self._u, self._u_old
        om = self.omega
        dth = 2.0 * math.atan(0.5 * self.rigid.taylor_increment(st.theta, om, Mz, dt))
        xo = self._X + uo[:nV]
        if st.du_bar is not None:
            if self._omega_estimate * abs(dt) >= PREDICT_REFLECT:
                xo = xo - st.dt_last * rotate_by(st.du_bar, st.theta)
            else:
                xo = xo + dt * rotate_by(st.du_bar, st.theta)
        u[:nV] = rotate_by(xo, dth) - self._X
        u[nV:] = uo[nV:]

    def _constant_loads(self, Mz: float) -> np.ndarray:
        """External loads that do not depend on u: gravity and a fixed-direction drive [N]."""
        f = np.zeros(self.fes.ndof)
        if self._f_grav is not None:
            f[: self.nV] += self._f_grav
        if self._f_fixed is not None and Mz != 0.0:
            f[: self.nV] += Mz * self._f_fixed
        return f

    def _newton(self, st: FEMState, Mz: float, dt: float) -> float:
        """Solve the step for self._u; returns the geometric stiffness along the rotation."""
        opt, nV = self.opt, self.nV
        c = 2.0 / dt ** 2
        f_const = self._constant_loads(Mz)
        Mv = self._M @ (self._u_old[:nV] + dt * st.v[:nV])  # inertia: c M (u − u_n − dt v_n)
        torque_on = self.p.follower and Mz != 0.0
        full, last = False, math.inf
        history = AndersonHistory(opt.anderson)
        best_energy, best_u = math.inf, None  # the quasi-Newton iterate with the least error
        residual = None  # the residual's (geo_rot, xMx) when the line search left it at self._u
        restarted = False
        for it in range(1, opt.max_iter + 1):
            if residual is None:
                residual = self._residual(c, Mv, f_const, torque_on)
            geo_rot, xMx = residual
            residual = None
            if full:
                dun, sigma = self._full_newton_update(c), 1.0
                energy = abs(float(self._tmp.FV().NumPy() @ dun))
            else:
                dun, sigma, energy = self._quasi_newton_update(st, dt, c * xMx)
            self.stats["newton_iterations"] += 1
            if not full and best_u is not None and \
                    not (energy < DIVERGED * best_energy and np.all(np.isfinite(dun))):
                self._u[:] = best_u  # runs away: full Newton from the best iterate (newton.py)
                full, last, restarted = True, math.inf, True
                self.stats["full_newton_steps"] += 1
                self.stats["newton_restarts"] += 1
                continue
            if not np.all(np.isfinite(dun)):
                raise NewtonFailure("non-finite Newton update")
            if not full and energy < best_energy:
                best_energy, best_u = energy, self._u.copy()
            err = float(np.max(np.abs(dun[:nV])))
            before = None if full else self._u.copy()
            if full and err >= self.tol_u:
                residual = self._line_search(dun, c, Mv, f_const, torque_on)
            else:
                self._apply_update(self._u, dun, sigma)
            verdict = self._convergence(it, err, last, full, energy)
            if verdict == "converged":
                if restarted:  # the reference tangent ran away: the next stages get one here
                    self._u_tan = rotate_by(self._X + self._u[:nV],
                                            -self._proxy_angle(self._u)) - self._X
                    self.stats["tangent_refreshes"] += 1
                return geo_rot
            if verdict == "refresh":  # the deformation has moved away from the tangent's
                self._u_tan = rotate_by(self._X + self._u[:nV], -self._proxy_angle(self._u)) \
                    - self._X
                self.stats["tangent_refreshes"] += 1
                history.clear()
            elif verdict == "full":
                full = True
                self.stats["full_newton_steps"] += 1
            elif before is not None:
                history.accelerate(before, self._u)
            last = err
        raise NewtonFailure(f"Newton did not converge in {opt.max_iter} iterations "
                            f"(|du| = {err:.3e} m)")

    def _line_search(self, dun, c, Mv, f_const, torque_on):
        """u ← u − λ dun with the largest λ = 2⁻ᵏ, k ≤ LINE_SEARCH_HALVINGS, whose residual is
        finite and smaller in norm, or else the λ whose residual is least; returns that
        residual's (geo_rot, xMx), left in self._tmp for the next iteration. NewtonFailure when
        no λ gives a finite residual (every trial inverts an element)."""
        r0 = float(np.linalg.norm(self._tmp.FV().NumPy()))
        start = self._u.copy()
        lam, best = 1.0, (math.inf, None)
        for _ in range(LINE_SEARCH_HALVINGS + 1):
            self._u[:] = start
            self._apply_update(self._u, lam * dun)
            out = self._residual(c, Mv, f_const, torque_on)
            r = float(np.linalg.norm(self._tmp.FV().NumPy()))
            if math.isfinite(r) and r <= (1.0 - 1e-4 * lam) * r0:
                return out
            if r < best[0]:
                best = (r, lam)
            lam *= 0.5
            self.stats["line_search_cuts"] += 1
        if best[1] is None:
            self._u[:] = start
            raise NewtonFailure(f"every full-Newton trial step inverts an element (residual "
                                f"norm {r0:.3e} N)")
        self._u[:] = start
        self._apply_update(self._u, best[1] * dun)
        return self._residual(c, Mv, f_const, torque_on)

    def _residual(self, c: float, Mv: np.ndarray, f_const: np.ndarray, torque_on: bool):
        """Residual of the step at the iterate self._u into self._tmp; returns (the geometric
        stiffness along the rotation ½ f_int·x, xᵀM x)."""
        nV, u, kap = self.nV, self._u, self._kappa
        rn = self._tmp.FV().NumPy()
        rn[:nV] = self.elastic.force(u[:nV])
        xc = self._X + u[:nV]
        Mu = self._M @ u[:nV]
        # geometric stiffness along the rotation ½∫h tr(S C) ≈ ½ f_int·x, used from the last
        # step's converged end (at an unconverged iterate the elastic error's stress swamps it)
        geo_rot = 0.5 * float(rn[:nV] @ xc)
        rn[:nV] += kap * (self.ops.B.T @ u[nV:nV + 2])   # hinge reaction Bᵀλ
        rn[nV:nV + 2] = kap * (self.ops.B @ u[:nV])      # hinge constraint B u
        if torque_on:
            self._a_follow.Apply(self.gf.vec, self._tmp2)
            rn += self._tmp2.FV().NumPy()
        rn[:nV] += c * (Mu - Mv)
        rn -= f_const
        return geo_rot, float(xc @ (self._MX + Mu))

    def _full_newton_update(self, c: float) -> np.ndarray:
        """Newton update with the exact tangent at the iterate (assembled and factorized)."""
        self.stats["factorizations"] += 1
        return self.exact.solve(c, self.gf.vec, self._tmp)

    def _quasi_newton_update(self, st: FEMState, dt: float, inertia: float):
        """Update with the rotated tangent Q_mid A Q_n+1ᵀ (stress pushed forward with F_mid,
        strain at F_n+1, the hinge rows the other way round) and the rotation scale σ: the ratio
        of the rotated tangent's slope along the rotation to the true one."""
        n_fact = self.tangent.factorizations
        inv, geo_tan = self.tangent.inverse(dt, self._u_tan)
        self.stats["factorizations"] += self.tangent.factorizations - n_fact
        th_new = unwrap(st.theta, self._proxy_angle(self._u))
        th_mid = 0.5 * (st.theta + th_new)
        rn = self._tmp.FV().NumPy()
        rn[:] = rotate_with_pair(rn, self.nV, -th_mid, -th_new)
        self._tmp2.data = inv * self._tmp
        y = self._tmp2.FV().NumPy()
        energy = abs(float(rn @ y))  # rᵀA⁻¹r in the co-rotated frame [J]
        dun = rotate_with_pair(y, self.nV, th_new, th_mid)
        sigma = (inertia + geo_tan) / (math.cos(0.5 * (th_new - st.theta))
                                       * (inertia + st.geo_rot))
        return dun, sigma, energy

    def _convergence(self, it: int, err: float, last: float, full: bool,
                     energy: float = 0.0) -> str:
        """The verdict after an update of max-norm err [m] and tangent energy norm² energy [J]:
        "converged", "refresh" (rebuild the tangent at the iterate), "full" (switch to full
        Newton) or "continue"; raises NewtonFailure when full Newton diverges."""
        tol, opt = self.tol_u, self.opt
        # stop when the update, or the error left after it (err · contraction rate), is below
        # the tolerance; the latter saves the last, confirming iteration. The rate is that of
        # the plain quasi-Newton (err/last) only up to the second iteration: later iterates
        # are Anderson combinations, and their ratio is no contraction rate.
        rate_known = it == 2 or (it > 2 and (full or opt.anderson <= 0))
        if (err < tol or (rate_known and err * err < 0.1 * tol * last)) \
                and energy <= self.tol_energy:
            return "converged"
        if full:
            if it >= opt.full_after + 2 and err > last:
                raise NewtonFailure(f"Newton diverges (|du| {err:.3e} after {it} iterations)")
            return "continue"
        # Anderson-accelerated updates are not monotone, so the tangent is judged by the count
        if it == opt.full_after:
            return "full"
        if it == opt.refresh_after:
            return "refresh"
        return "continue"

    def _finish_step(self, st: FEMState, Mz: float, dt: float, geo_rot: float):
        """New velocity, the drive's work over the step and the unwrapped angle."""
        nV, u, uo = self.nV, self._u, self._u_old
        v_new = np.zeros_like(st.v)
        v_new[:nV] = 2.0 / dt * (u[:nV] - uo[:nV]) - st.v[:nV]
        work = st.work
        if Mz != 0.0 and self.p.follower:
            self._a_follow.Apply(self.gf.vec, self._tmp2)
            work -= float(self._tmp2.FV().NumPy()[:nV] @ (u[:nV] - uo[:nV]))
        elif Mz != 0.0:
            work += Mz * float(self._f_fixed @ (u[:nV] - uo[:nV]))
        theta_new = unwrap(st.theta, self._proxy_angle(u))
        du_bar = (rotate_by(self._X + u[:nV], -theta_new)
                  - rotate_by(self._X + uo[:nV], -st.theta)) / dt
        self._state = FEMState(st.t + dt, u.copy(), v_new, theta_new, Mz, work, geo_rot,
                               self._u_tan, du_bar, self._excited, dt)

    # ------------------------------------------------------------------ helpers
    def _apply_update(self, u, du, sigma=1.0):
        """u ← u − du with the rigid rotation of −du scaled by σ and applied exactly."""
        nV = self.nV
        u[:nV] = rotate_exactly(self._X + u[:nV], -du[:nV], self._M, sigma) - self._X
        u[nV:] -= du[nV:]

    def _proxy_angle(self, u) -> float:
        uV = u[: self.nV]
        return math.atan2(float(self._s_vec @ uV), self._c0 + float(self._c_vec @ uV))

    def _angular_momentum(self, xc, v) -> float:
        return float(perp(xc) @ (self._M @ v[: self.nV]))

