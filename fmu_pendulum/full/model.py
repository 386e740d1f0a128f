"""Full-fidelity FEM pendulum: nonlinear plane-stress elastodynamics with an energy–momentum scheme.

Time integration (Simo & Tarnow 1992; the guide's page on physics and integrator): with u_n, v_n
known and the drive torque held constant over [t_n, t_n+1],

    M (v_n+1 − v_n)/dt = f_ext(u_mid) − ∫ h F_mid S(C_avg) : ∇w dx − Bᵀλ,     B u_n+1 = 0,
    (u_n+1 − u_n)/dt = (v_n + v_n+1)/2,

with F_mid = I + ∇(u_n + u_n+1)/2 and C_avg = (C_n + C_n+1)/2, S(C_avg) with Gonzalez's
discrete-gradient correction (`elastic`). Because the stress is symmetric and pushed forward with
the midpoint gradient, the scheme conserves angular momentum exactly, and the correction makes
the internal work equal the strain energy change, so energy is conserved exactly for the
Neo-Hookean law too (without it: to O(|ΔC|³)), which is what keeps long spins and swings
bounded where plain Newmark on total-Lagrangian displacements blows up. There is no acceleration
state, so a torque that jumps between steps acts over the whole step (no half-step lag). The step
is composed to fourth order (`stepping.COMPOSITIONS`, chosen per internal step by `schemes`).

Nonlinear solve (`newton`): quasi-Newton with the co-rotated tangent (2/dt²) M + ½ K_T(ū) of
`tangent`, Anderson acceleration and the safeguards of an iteration that goes wrong, from the
initial iterate of `predictor`. A step whose Newton iteration fails is retried as two half
steps, recursively; when that also fails, `NewtonFailure` is raised with the state unchanged.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..body.beam import cantilever_frequency, static_deflection
from ..body.corotation import perp, rotate_by, unwrap
from ..body.geometry import SpaceCheck, make_mesh
from ..body.material import NeoHookean
from ..body.modes import ModalBasis, compute_basis
from ..body.operators import assemble
from ..body.outputs import ElasticOutputs
from ..accuracy import Accuracy
from ..params import G_EARTH, PendulumParams
from ..rigid import RigidProperties
from ..stepping import MAX_INTERNAL_STEPS, SteppedModel, StepRefused, check_initial
from .accuracy import Shadow, choose_mesh, estimate, within_budget
from .forms import FullForms
from .newton import (TOL_ENERGY, TOL_ENERGY_DAMPED, TOL_FLOOR, TOL_REL, NewtonFailure,
                     NewtonIteration, WorkBudget, WorkBudgetExceeded)
from .options import SolverOptions
from .predictor import predicted_positions
from .schemes import SCHEMES, composition, damped_internal_steps
from .tangent import CorotatedTangent
from .transient import TRANSIENT_MODES, TransientMonitor
from .vibration import EXCITED_COUPLING, EXCITED_RELEASE, FirstModeMonitor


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
    dissipated: float = 0.0  # energy the structural damping dissipated since the start [J]
    shadow: Shadow | None = None  # the rigid-proxy shadow pair of the time error (`accuracy`)

    def copy(self) -> "FEMState":
        """A deep copy (arrays copied)."""
        def c(a):
            return None if a is None else a.copy()
        return FEMState(self.t, self.u.copy(), self.v.copy(), self.theta, self.Mz_last,
                        self.work, self.geo_rot, c(self.u_tan), c(self.du_bar), self.excited,
                        self.dt_last, self.dissipated, self.shadow)


class FullPendulum(FullForms, NewtonIteration, SteppedModel, ElasticOutputs):
    """Deformable pendulum driven by a torque at the hinge: the "full" fidelity.

    Parameters
    ----------
    params : PendulumParams, optional
        The body (default: the steel defaults).
    theta0, omega0 : float
        A rigid initial rotation [rad] and rigid velocity field of rate omega0 [rad/s].
    options : SolverOptions, optional
        Time scheme and Newton settings.
    mesh : ngsolve.Mesh, optional
        A mesh of the body (`body.geometry.make_mesh` by default).
    accuracy : fmu_pendulum.accuracy.Accuracy, optional
        theta_tol [rad] and horizon [s] of the run: the mesh and the internal steps keep the
        error estimate within it (`accuracy.choose_mesh`, `accuracy.within_budget`), and a step
        whose estimate leaves it is refused. None (the default): the mesh and the steps as
        configured, the estimate reported but not enforced (the FMU and `make_model` always pass
        one).

    Notes
    -----
    Advance with ``step(Mz, dt)`` or ``advance(Mz, H, dt_max)`` (`stepping.SteppedModel`); read
    `theta`, `omega`, `alpha`, ``energy()``, ``angular_momentum()``, ``stress()`` (`ElasticOutputs`).
    """

    fidelity_name = "full"
    enforces_theta_tol = True

    def __init__(self, params: PendulumParams | None = None, theta0: float = 0.0,
                 omega0: float = 0.0, options: SolverOptions | None = None, mesh=None,
                 accuracy: Accuracy | None = None):
        self.p = (params or PendulumParams()).validate()
        self.accuracy = accuracy
        self.theta0, self.omega0 = check_initial(theta0, omega0)
        self.opt = options or SolverOptions()
        if self.opt.scheme not in SCHEMES:
            raise ValueError(f"unknown scheme {self.opt.scheme!r}, choose from {sorted(SCHEMES)}")
        self.dtheta_max = self.opt.dtheta_max
        self.tol_u = self.opt.tol_u if self.opt.tol_u is not None else \
            max(TOL_FLOOR, TOL_REL * static_deflection(self.p))
        if mesh is None and accuracy is not None:  # the mesh theta_tol allows
            self.p, self.mesh, self.rigid, self.space = choose_mesh(self.p, accuracy)
        else:
            self.mesh = mesh if mesh is not None else make_mesh(self.p)
            self.rigid = RigidProperties.from_mesh(self.mesh, self.p)
            self.space = SpaceCheck.of(self.p, self.rigid)
        self.material = NeoHookean(self.p)
        self.mgl = self.rigid.mass * G_EARTH * self.rigid.l_com  # energy scale [J]
        self.tol_energy = (TOL_ENERGY_DAMPED if self.p.damping_ratio else TOL_ENERGY) * self.mgl
        self.ops = assemble(self.mesh, self.p)
        self.beta = self.modal.damping_beta if self.p.damping_ratio else 0.0  # Kelvin–Voigt [s]
        self.stats = {"steps": 0, "stages": 0, "newton_iterations": 0, "rejections": 0,
                      "factorizations": 0, "tangent_refreshes": 0, "full_newton_steps": 0,
                      "excited_steps": 0, "newton_restarts": 0, "line_search_cuts": 0,
                      "accuracy_refinements": 0, "transient_steps": 0}
        self._omega_estimate = cantilever_frequency(self.p)  # ≤ the first elastic one [rad/s]
        self._excited = self._refined = False  # the excited-body rule's flag, any rule's
        self._omega_of, self._omega = None, 0.0  # `omega` of the state object _omega_of
        self.budget = WorkBudget(1)  # the Newton work the current communication step may spend
        self._build_spaces()
        self._build_forms()
        self._precompute_vectors()
        self.vibration = FirstModeMonitor(self.p, self.ops, self._M, self._f_grav, self.mgl,
                                          lambda: self.modes)
        self.transient = TransientMonitor(self.p, self.ops, self._M, self._f_grav, self.beta,
                                          lambda: compute_basis(self.ops, TRANSIENT_MODES, []))
        self.tangent = CorotatedTangent(self.fes, self.nV, self.p, self.material,
                                        self.elastic.rules, self._hinge_form(), self._X, self._M,
                                        self.beta)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self):
        """Back to the initial rigid state (θ0, ω0) at t = 0."""
        xr = rotate_by(self._X, self.theta0)
        u = np.zeros(self.fes.ndof)
        u[: self.nV] = xr - self._X
        v = np.zeros(self.fes.ndof)
        v[: self.nV] = self.omega0 * perp(xr)
        self._zero_tan = np.zeros(self.nV)
        self._state = FEMState(0.0, u, v, self.theta0, 0.0, 0.0,
                               shadow=Shadow.start(self.theta0, self.omega0))

    def get_state(self) -> FEMState:
        """A copy of the state (`FEMState`): restoring it reproduces the continuation bit for bit."""
        return self._state.copy()

    def set_state(self, state: FEMState):
        """Restore a state of `get_state` (ValueError if it belongs to another mesh)."""
        if state.u.shape != (self.fes.ndof,) or state.v.shape != (self.fes.ndof,) or any(
                a is not None and a.shape != (self.nV,) for a in (state.u_tan, state.du_bar)):
            raise ValueError("state does not belong to this mesh")
        self._state = state.copy()

    def _set_time(self, t: float):
        self._state.t = t

    def state_from_fields(self, t, theta, u, v, Mz_last, work, dissipated=0.0) -> FEMState:
        """The state of a global displacement u and velocity v (n,) at the proxy angle θ, with
        no Newton history (hinge multipliers 0, reference tangent): a hand-over (`auto`)."""
        uf, vf = np.zeros(self.fes.ndof), np.zeros(self.fes.ndof)
        uf[: self.nV], vf[: self.nV] = u, v
        return FEMState(float(t), uf, vf, float(theta), float(Mz_last), float(work),
                        dissipated=float(dissipated))

    # ------------------------------------------------------------------ outputs
    @property
    def ndof(self) -> int:
        """Unknowns of the nonlinear system (displacement and hinge multipliers)."""
        return self.fes.ndof

    @property
    def t(self) -> float:
        """Time [s]."""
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
        """Kinetic, strain and gravity energy and their total [J], the drive's work and the
        energy the damping dissipated [J] (total + dissipated − work is conserved)."""
        st, nV = self._state, self.nV
        kin = 0.5 * float(st.v[:nV] @ (self._M @ st.v[:nV]))
        strain = self.elastic.energy(st.u[:nV])
        grav = 0.0 if self._f_grav is None else -float(self._f_grav @ (self._X + st.u[:nV]))
        return {"kinetic": kin, "strain": strain, "gravity": grav,
                "total": kin + strain + grav, "work": st.work, "dissipated": st.dissipated}

    @property
    def error_estimate(self) -> float:
        """The estimate of |θ − converged θ| so far [rad] (`accuracy.estimate`)."""
        return estimate(self._state.shadow, self.space.rate)

    def displacement_vector(self) -> np.ndarray:
        """Global displacement coefficients on the vector space (n,) [m]."""
        return self._state.u[: self.nV].copy()

    @functools.cached_property
    def modes(self) -> ModalBasis:
        """The body's first normal mode (`modes.compute_basis`), computed on first use."""
        return compute_basis(self.ops, 1, [])

    # ------------------------------------------------------------------ stepping
    def step(self, Mz: float, dt: float):
        """Advance by dt [s] with Mz [N m] held, as one internal step of the scheme (no excited-body
        refinement); atomic."""
        self._excited = self._refined = False  # a single step is taken as asked
        super().step(Mz, dt)

    def _min_internal_steps(self, Mz: float, H: float, n: int) -> int:
        """With scheme "auto": the excited-body rule (`_excited_steps`) and, on a damped body,
        the damped-transient rule (`transient`) and enough midpoint steps where damping rules the
        compositions out (`schemes.damped_internal_steps`)."""
        self._excited = self._refined = False
        if self.opt.scheme != "auto":
            return self._accurate_steps(Mz, H, n)
        if self.opt.excited_dt is not None:
            n = self._excited_steps(Mz, H, n)
        self._refined = self._excited
        if self.beta:
            n, transient = self.transient.internal_steps(self._state, self.rigid, self.theta,
                                                         self.omega, Mz, H, n, self._excited)
            self._refined |= transient
            self.stats["transient_steps"] += transient
            n = damped_internal_steps(self.rigid, self.theta, self.omega, Mz, H, n, self.beta)
        return self._accurate_steps(Mz, H, n)

    def _accurate_steps(self, Mz: float, H: float, n: int) -> int:
        """n, doubled until the composed steps keep the time error within its share of the
        step's error budget (`accuracy.within_budget`); StepRefused past MAX_INTERNAL_STEPS.
        n as it is without an accuracy."""
        if self.accuracy is None:
            return n
        while not within_budget(self.rigid, self.theta, self.omega, Mz, H, n,
                                self._composition(H / n, Mz), self.accuracy, self.t):
            if 2 * n > MAX_INTERNAL_STEPS:
                raise StepRefused(f"keeping theta within theta_tol = {self.accuracy.theta_tol:g} "
                                  f"rad over H = {H!r} s would need more than "
                                  f"{MAX_INTERNAL_STEPS} internal steps")
            n *= 2
            self.stats["accuracy_refinements"] += 1
        return n

    def _excited_steps(self, Mz: float, H: float, n: int) -> int:
        """The excited-body rule (`vibration`): internal steps of at most opt.excited_dt with
        Suzuki's composition from the step where the first mode's coupling Q to the spin
        exceeds EXCITED_COUPLING until it falls below EXCITED_RELEASE."""
        q = self.vibration.coupling(self._state, self.omega,
                                    float(self.rigid.alpha(self.theta, Mz)), Mz, H / n,
                                    self._composition(H / n, Mz))
        if q <= (EXCITED_RELEASE if self._state.excited else EXCITED_COUPLING):
            return n
        self._excited = True
        self.stats["excited_steps"] += 1
        return max(n, math.ceil(H / self.opt.excited_dt - 1e-9))

    def _atomic(self, Mz: float, dt: float, n: int, t_end: float):
        """`stepping.SteppedModel._atomic` with the Newton work of the n internal steps bounded
        (`newton.WorkBudget`)."""
        self.budget = WorkBudget(n)
        super()._atomic(Mz, dt, n, t_end)

    def _step(self, Mz: float, dt: float):
        start, omega = self._state, self.omega
        gammas = self._composition(dt, Mz)
        self._step_halving(Mz, dt, self.opt.max_halvings)
        shadow = start.shadow or Shadow.start(start.theta, omega)
        self._state.shadow = shadow.step(self.rigid, Mz, dt, gammas, self.theta)
        self.stats["steps"] += 1

    def _step_halving(self, Mz, dt, halvings):
        saved = self._state.copy()
        try:
            for gamma in self._composition(dt, Mz):
                self._solve_step(Mz, gamma * dt)
        except NewtonFailure as e:
            if halvings <= 0 or isinstance(e, WorkBudgetExceeded):
                raise
            self._state = saved
            self.stats["rejections"] += 1
            self._step_halving(Mz, dt / 2, halvings - 1)
            self._step_halving(Mz, dt / 2, halvings - 1)

    def _composition(self, dt: float, Mz: float):
        """The stage fractions of the internal step dt [s] under the held torque Mz [N m]
        (`schemes.composition`)."""
        return composition(self.opt.scheme, self.rigid, self.theta, self.omega, Mz, dt,
                           self._refined, self.beta)

    def _solve_step(self, Mz: float, dt: float):
        """One energy–momentum step of dt (a stage of the composition)."""
        st = self._state
        self._u_old[:] = st.u
        self._stage_Mz = Mz
        self._p0.Set(Mz / self.ops.D if self.p.follower else 0.0)  # until the first residual
        self._u_tan = self._zero_tan if st.u_tan is None else st.u_tan
        self._predict(st, Mz, dt)
        self.elastic.begin_step(self._u_old[: self.nV], dt)
        geo_rot = self._newton(st, Mz, dt)
        self._finish_step(st, Mz, dt, geo_rot)
        self.stats["stages"] += 1

    def _predict(self, st: FEMState, Mz: float, dt: float):
        """Initial iterate of the stage (`predictor`): the last configuration turned by the
        rigid Taylor increment through the midpoint rule's rotation kinematics."""
        nV, u, uo = self.nV, self._u, self._u_old
        om = self.omega
        dth = 2.0 * math.atan(0.5 * self.rigid.taylor_increment(st.theta, om, Mz, dt))
        u[:nV] = predicted_positions(self._X + uo[:nV], st.theta, st.du_bar, st.dt_last, dt,
                                     self._omega_estimate, dth) - self._X
        u[nV:] = uo[nV:]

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
            rn += self._follower_forces(self._stage_Mz)
        rn[:nV] += c * (Mu - Mv)
        rn -= f_const
        return geo_rot, float(xc @ (self._MX + Mu))

    def _finish_step(self, st: FEMState, Mz: float, dt: float, geo_rot: float):
        """New velocity, the drive's work and the dissipated energy over the step, and the
        unwrapped angle."""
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
        dissipated = st.dissipated + self.elastic.dissipation(u[:nV]) if self.beta \
            else st.dissipated
        self._state = FEMState(st.t + dt, u.copy(), v_new, theta_new, Mz, work, geo_rot,
                               self._u_tan, du_bar, self._excited, dt, dissipated, st.shadow)

    def _proxy_angle(self, u) -> float:
        uV = u[: self.nV]
        return math.atan2(float(self._s_vec @ uV), self._c0 + float(self._c_vec @ uV))

    def _angular_momentum(self, xc, v) -> float:
        return float(perp(xc) @ (self._M @ v[: self.nV]))

