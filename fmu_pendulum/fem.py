"""Full-fidelity FEM pendulum: nonlinear plane-stress elastodynamics with an energy–momentum scheme.

Time integration (Simo & Tarnow 1992; README, "The full model's integrator"): with u_n, v_n known and the
drive torque held constant over [t_n, t_n+1],

    M (v_n+1 − v_n)/dt = f_ext(u_mid) − ∫ h F_mid S(C_avg) : ∇w dx − Bᵀλ,     B u_n+1 = 0,
    (u_n+1 − u_n)/dt = (v_n + v_n+1)/2,

with F_mid = I + ∇(u_n + u_n+1)/2 and C_avg = (C_n + C_n+1)/2. Because the stress is evaluated at
the averaged right Cauchy–Green tensor and pushed forward with the midpoint gradient, the scheme
conserves angular momentum exactly and energy exactly for a quadratic energy in C (to O(|ΔC|³) for
Neo-Hookean, i.e. to round-off for steel strains), which is what keeps long spins and swings
bounded where plain Newmark on total-Lagrangian displacements blows up. There is no acceleration
state, so a torque that jumps between steps acts over the whole step (no half-step lag).

Nonlinear solve: quasi-Newton with the reference tangent (2/dt²) M + ½ K₀, factorized once per dt
and rotated to the current angle (the tangent of a rigidly rotated body is Q K₀ Qᵀ with Q the
block rotation of all vector dofs and of the two hinge multipliers). Each iteration is then one
vectorized residual (quadrature.py), one back-substitution and two vector rotations. If it contracts slowly (large
rotation per step) the step switches to full Newton with the exact, non-symmetric tangent.
A step whose Newton iteration fails is rejected and retried as two half steps, recursively; when
that also fails, `NewtonFailure` is raised with the state unchanged.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import ngsolve as ngs
import numpy as np
from ngsolve import (BilinearForm, CF, Cof, FESpace, GridFunction, Grad, Id, InnerProduct,
                     Integrate, LinearForm, NumberSpace, Parameter, Sym, VectorH1, ds, dx,
                     specialcf, x, y)

from .errors import StepFailure
from .geometry import HINGE, make_mesh
from .material import NeoHookean
from .params import PendulumParams
from .quadrature import QuadratureGradient
from .rigid import RigidProperties
from .stress import max_von_mises, stress_fields

ngs.SetNumThreads(1)  # one thread: bit-for-bit reproducible assembly and solves


class NewtonFailure(StepFailure):
    """The nonlinear solve of a step did not converge, even after step halving."""


MAX_INTERNAL_STEPS = 1000  # per advance(); a step that needs more is refused, not ground through


# Symmetric compositions of the (symmetric, second-order) energy-momentum step: fourth order in
# the slow rigid-body motion, every sub-step still conserving energy and angular momentum.
# Yoshida's triple jump (Phys. Lett. A 150, 1990) and Suzuki's five-stage fractal (ibid. 146).
_Y1 = 1.0 / (2.0 - 2.0 ** (1.0 / 3.0))
_S1 = 1.0 / (4.0 - 4.0 ** (1.0 / 3.0))
COMPOSITIONS = {
    "em2": (1.0,),
    "yoshida4": (_Y1, 1.0 - 2.0 * _Y1, _Y1),
    "suzuki4": (_S1, _S1, 1.0 - 4.0 * _S1, _S1, _S1),
}
# "auto": the cheaper composition that keeps θ within 1e-4 rad on the benchmark scenes for the
# step at hand (benchmarks/work_precision.py): Yoshida's 3 stages up to 0.015 s (1.1e-5 rad at
# 0.01, 1.7e-4 at 0.02), Suzuki's 5 above (6.6e-5 rad at 0.04). A communication step below
# dt_max forces a small internal step, where Suzuki's accuracy is wasted.
AUTO_YOSHIDA_UP_TO = 0.015
SCHEMES = tuple(COMPOSITIONS) + ("auto",)


@dataclass
class SolverOptions:
    scheme: str = "auto"        # one of SCHEMES
    tol_u: float = 1e-10        # Newton stops when max |Δu| < tol_u [m]
    max_iter: int = 25          # iterations per attempt
    slow_rate: float = 0.3      # quasi-Newton contraction above this switches to full Newton
    max_halvings: int = 6       # a failing step is split into at most 2**max_halvings sub-steps
    dtheta_max: float = 0.2     # largest rotation per internal step of advance() [rad]
    compile: bool = True        # compile the coefficient-function trees (Compile())
    realcompile: bool = False   # compile them to machine code (needs ngscxx, costs seconds once)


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

    def copy(self) -> "FEMState":
        return FEMState(self.t, self.u.copy(), self.v.copy(), self.theta, self.Mz_last,
                        self.work, self.geo_rot)


class FEMPendulum:
    """Deformable pendulum driven by a follower torque at the hinge.

    Parameters are a `PendulumParams`; θ0 [rad] and ω0 [rad/s] set a rigid initial rotation and
    rigid velocity field. Use `step(Mz, dt)` or `advance(Mz, H, dt_max)`; read `theta`, `omega`,
    `alpha`, `energy()`, `angular_momentum()`; `stress()` only when stresses are wanted.
    """

    def __init__(self, params: PendulumParams | None = None, theta0: float = 0.0,
                 omega0: float = 0.0, options: SolverOptions | None = None, mesh=None):
        self.p = (params or PendulumParams()).validate()
        for name, val in (("theta0", theta0), ("omega0", omega0)):
            if not math.isfinite(float(val)):
                raise ValueError(f"{name} must be finite, got {val!r}")
        self.opt = options or SolverOptions()
        if self.opt.scheme not in SCHEMES:
            raise ValueError(f"unknown scheme {self.opt.scheme!r}, choose from {sorted(SCHEMES)}")
        self.theta0, self.omega0 = float(theta0), float(omega0)
        self.mesh = mesh if mesh is not None else make_mesh(self.p)
        self.material = NeoHookean(self.p)
        self.rigid = RigidProperties.from_mesh(self.mesh, self.p)
        self.stats = {"steps": 0, "newton_iterations": 0, "rejections": 0,
                      "factorizations": 0, "full_newton_steps": 0}
        self._build_spaces()
        self._build_forms()
        self._precompute_vectors()
        self._inverses = {}
        self._trace = None  # set to a list to record (iteration, full Newton?, |du|)
        self.reset()

    # ------------------------------------------------------------------ setup
    def _build_spaces(self):
        p = self.p
        self.V = VectorH1(self.mesh, order=int(p.order))
        q = NumberSpace(self.mesh, definedon=self.mesh.Boundaries(HINGE))
        self.X = FESpace([self.V, q, q])
        self.nV = self.V.ndof
        self.ns = self.nV // 2                       # [x-components | y-components | λx, λy]
        self.gf = GridFunction(self.X)               # u_n+1 (the Newton iterate)
        self.gf_old = GridFunction(self.X)           # u_n
        self._u = self.gf.vec.FV().NumPy()
        self._u_old = self.gf_old.vec.FV().NumPy()
        self._tmp = self.gf.vec.CreateVector()
        self._tmp2 = self.gf.vec.CreateVector()

    def _cf(self, expr):
        if not self.opt.compile:
            return expr
        return expr.Compile(realcompile=self.opt.realcompile, wait=True)

    def _build_forms(self):
        p, mat = self.p, self.material
        h = p.thickness
        (u, lx, ly), (w, mx, my) = self.X.TnT()
        un = self.gf_old.components[0]
        self._kappa = p.E * h  # scales the hinge rows to the size of the stiffness entries
        kap = self._kappa
        hinge = kap * (u[0] * mx + u[1] * my + w[0] * lx + w[1] * ly) * ds(HINGE)

        # internal force of the energy-momentum scheme
        Fn1 = Id(2) + Grad(u)
        Fn = Id(2) + Grad(un)
        F_mid = Id(2) + 0.5 * (Grad(u) + Grad(un))
        C_avg = 0.5 * (Fn1.trans * Fn1 + Fn.trans * Fn)
        P = F_mid * mat.pk2(C_avg)
        # the residual evaluates the same force vectorized at the quadrature points
        self._quad = QuadratureGradient(self.mesh, self.V, int(p.order))

        # follower traction at the midpoint configuration, t0 = p0 ω(X) cof(F_mid) N
        N = specialcf.normal(2)
        self._weight = x / p.r_rod  # zero mean on the symmetric hinge edge: pure torque
        self._p0 = Parameter(0.0)
        Fb = Id(2) + 0.5 * (Grad(u).Trace() + Grad(un).Trace())
        t_follow = self._p0 * self._weight * (Cof(Fb) * N)
        self._a_follow = BilinearForm(self.X, nonassemble=True)
        self._a_follow += self._cf(-InnerProduct(t_follow, w)) * ds(HINGE)

        # exact tangent (fallback only): the same residual plus the inertia term
        self._c_mass = Parameter(1.0)  # 2/dt²
        self._a_tangent = BilinearForm(self.X)
        self._a_tangent += self._cf(h * InnerProduct(P, Grad(w))) * dx(intrules=self._quad.rules)
        self._a_tangent += self._c_mass * p.rho_area * InnerProduct(u, w) * dx
        self._a_tangent += hinge
        if p.follower:
            self._a_tangent += self._cf(-InnerProduct(t_follow, w)) * ds(HINGE)

        # reference tangent pieces
        self._mass = BilinearForm(self.X)
        self._mass += p.rho_area * InnerProduct(u, w) * dx
        self._mass.Assemble()
        # torque-to-traction map: D = ∫ ω (X × N)_z ds, so p0 = Mz / D
        self._D = Integrate(self._weight * (x * N[1] - y * N[0]), self.mesh,
                            definedon=self.mesh.Boundaries(HINGE))

    def _reference_inverse(self, dt: float):
        """((2/dt²) M + ½ K₀ with the hinge rows)⁻¹, factorized once per distinct dt."""
        dt = abs(dt)  # the matrix depends on dt² only; backward sub-steps share it
        inv = self._inverses.get(dt)
        if inv is None:
            p, mat = self.p, self.material
            (u, lx, ly), (w, mx, my) = self.X.TnT()
            kap = self._kappa
            a = BilinearForm(self.X, symmetric=True)
            eps_u, eps_w = Sym(Grad(u)), Sym(Grad(w))
            a += 2.0 / dt ** 2 * p.rho_area * InnerProduct(u, w) * dx
            a += 0.5 * p.thickness * InnerProduct(mat.hooke(eps_u), eps_w) \
                * dx(intrules=self._quad.rules)
            a += kap * (u[0] * mx + u[1] * my + w[0] * lx + w[1] * ly) * ds(HINGE)
            a.Assemble()
            inv = a.mat.Inverse(self.X.FreeDofs(), inverse="sparsecholesky")
            if len(self._inverses) >= 4:  # a variable-step master must not grow this forever
                self._inverses.pop(next(iter(self._inverses)))
            self._inverses[dt] = (a, inv)
            self.stats["factorizations"] += 1
        return self._inverses[dt][1]

    def _precompute_vectors(self):
        p = self.p
        w = self.X.TestFunction()[0]
        mesh = self.mesh

        def assemble(expr, region):
            lf = LinearForm(self.X)
            lf += expr * region
            lf.Assemble()
            return lf.vec.FV().NumPy()[: self.nV].copy()

        # hinge constraint rows ∫ w_x ds, ∫ w_y ds
        self._hinge = np.vstack([assemble(w[0], ds(HINGE)), assemble(w[1], ds(HINGE))])
        # best-fit rotation (tutorial proxy): s = ∫ X × u, c = ∫ X·(X + u), θ = atan2(s, c)
        self._s_vec = assemble(x * w[1] - y * w[0], dx)
        self._c_vec = assemble(x * w[0] + y * w[1], dx)
        self._c0 = Integrate(x * x + y * y, mesh)
        # reference positions as coefficient vector (exact in the isoparametric space)
        gX = GridFunction(self.V)
        gX.Set(CF((x, y)))
        self._X = gX.vec.FV().NumPy().copy()
        # external loads that do not depend on the state
        self._f_grav = assemble(-p.rho_area * p.g * w[1], dx) if p.gravity else None
        self.terms = ("elastic", "inertia", "hinge",
                      "follower_torque" if p.follower else "fixed_torque") \
            + (("gravity",) if p.gravity else ())
        N = specialcf.normal(2)
        self._f_fixed = None if p.follower else \
            assemble(self._weight * InnerProduct(N, w), ds(HINGE)) / self._D
        # M as a scipy matrix on the V block, for the momentum/energy dot products
        import scipy.sparse as sp
        rows, cols, vals = self._mass.mat.COO()
        M = sp.csr_matrix((np.asarray(vals), (np.asarray(rows), np.asarray(cols))),
                          shape=(self.X.ndof, self.X.ndof))
        self._M = M[: self.nV, : self.nV].tocsr()
        self._MX = self._M @ self._X

    # ------------------------------------------------------------------ state
    def reset(self):
        """Back to the initial rigid state (θ0, ω0) at t = 0."""
        c, s = math.cos(self.theta0), math.sin(self.theta0)
        xr = self._rotate_V(self._X, c, s)
        u = np.zeros(self.X.ndof)
        u[: self.nV] = xr - self._X
        v = np.zeros(self.X.ndof)
        v[: self.nV] = self.omega0 * self._perp(xr)
        self._state = FEMState(0.0, u, v, self.theta0, 0.0, 0.0)

    def get_state(self) -> FEMState:
        return self._state.copy()

    def set_state(self, state: FEMState):
        if state.u.shape != (self.X.ndof,) or state.v.shape != (self.X.ndof,):
            raise ValueError("state does not belong to this mesh")
        self._state = state.copy()

    # ------------------------------------------------------------------ outputs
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
        xc = self._X + self._state.u[: self.nV]
        return self._angular_momentum(xc, self._state.v) / float(xc @ (self._M @ xc))

    @property
    def alpha(self) -> float:
        """Angular acceleration consistent with the held torque at the current θ [rad/s²]."""
        return float(self.rigid.alpha(self.theta, self._state.Mz_last))

    def angular_momentum(self) -> float:
        """Angular momentum about the pivot [kg m²/s]."""
        return self._angular_momentum(self._X + self._state.u[: self.nV], self._state.v)

    def energy(self) -> dict:
        """Kinetic, strain and gravity energy and their total [J]; the strain part integrates."""
        st = self._state
        vV = st.v[: self.nV]
        kin = 0.5 * float(vV @ (self._M @ vV))
        strain = self._strain_energy(st.u)
        grav = 0.0
        if self._f_grav is not None:
            grav = -float(self._f_grav @ (self._X + st.u[: self.nV]))
        return {"kinetic": kin, "strain": strain, "gravity": grav,
                "total": kin + strain + grav, "work": st.work}

    def displacement(self):
        """Current displacement as an NGSolve GridFunction on the vector space."""
        g = GridFunction(self.V)
        g.vec.FV().NumPy()[:] = self._state.u[: self.nV]
        return g

    def stress(self):
        """(Cauchy stress, von Mises) GridFunctions of the current state [Pa]."""
        return stress_fields(self.mesh, self.material, self.p.order, self.displacement())

    def max_von_mises(self) -> float:
        """Largest von Mises stress of the current state [Pa]."""
        return max_von_mises(self.mesh, self.material, self.p.order, self.displacement())

    # ------------------------------------------------------------------ stepping
    def step(self, Mz: float, dt: float):
        """Advance by dt [s] with the drive torque Mz [N m] held over the step.

        Raises ValueError for a non-finite torque or a non-positive/non-finite step and
        NewtonFailure when the step cannot be solved; in both cases the state is unchanged.
        """
        Mz, dt = _check_inputs(Mz, dt)
        start = self._state.copy()
        try:
            self._step_halving(Mz, dt, self.opt.max_halvings)
        except BaseException:
            self._state = start
            raise
        self.stats["steps"] += 1

    def advance(self, Mz: float, H: float, dt_max: float):
        """Advance by H in n equal internal steps that land exactly on t + H; atomic.

        n = ⌈H/dt_max⌉, raised so that the pendulum turns by at most `options.dtheta_max` per
        internal step at the fastest rate the step reaches (predicted from ω and the rigid α):
        the time error grows with the rotation per step, so fast spins and hard torque steps
        get the steps they need and slow swings keep dt_max.
        """
        Mz, H = _check_inputs(Mz, H)
        if not (math.isfinite(dt_max) and dt_max > 0):
            raise ValueError(f"dt_max must be finite and > 0, got {dt_max!r}")
        om = self.omega
        peak_rate = max(abs(om), abs(om + self.rigid.alpha(self.theta, Mz) * H))
        steps = max(H / dt_max, peak_rate * H / self.opt.dtheta_max)
        if not steps <= MAX_INTERNAL_STEPS:
            raise NewtonFailure(f"the step would need {steps:.3g} internal steps (the pendulum "
                                f"reaches {peak_rate:.3g} rad/s over H = {H!r} s with "
                                f"Mz = {Mz!r} N m); more than {MAX_INTERNAL_STEPS} are refused")
        n = max(1, math.ceil(H / dt_max - 1e-9), math.ceil(peak_rate * H / self.opt.dtheta_max))
        t_end = self._state.t + H
        start = self._state.copy()
        try:
            for _ in range(n):
                self.step(Mz, H / n)
        except BaseException:
            self._state = start
            raise
        self._state.t = t_end  # no accumulated round-off in the communication time

    def _step_halving(self, Mz, dt, halvings):
        saved = self._state.copy()
        try:
            for gamma in self._composition(dt):
                self._solve_step(Mz, gamma * dt)
        except NewtonFailure:
            if halvings <= 0:
                raise
            self._state = saved
            self.stats["rejections"] += 1
            self._step_halving(Mz, dt / 2, halvings - 1)
            self._step_halving(Mz, dt / 2, halvings - 1)

    def _composition(self, dt: float):
        scheme = self.opt.scheme
        if scheme == "auto":
            scheme = "yoshida4" if dt <= AUTO_YOSHIDA_UP_TO else "suzuki4"
        return COMPOSITIONS[scheme]

    def _solve_step(self, Mz: float, dt: float):
        st, opt, nV = self._state, self.opt, self.nV
        u, uo = self._u, self._u_old
        uo[:] = st.u
        vn = st.v
        p0 = Mz / self._D
        self._p0.Set(p0 if self.p.follower else 0.0)
        torque_on = self.p.follower and Mz != 0.0
        f_const = np.zeros(self.X.ndof)  # external loads independent of u
        if self._f_grav is not None:
            f_const[:nV] += self._f_grav
        if not self.p.follower and Mz != 0.0:
            f_const[:nV] += Mz * self._f_fixed
        Mv = self._M @ (uo[:nV] + dt * vn[:nV])   # inertia: (2/dt²) M (u − u_n − dt v_n)
        c = 2.0 / dt ** 2

        # predictor: rigid rotation of the last configuration about the pivot
        dth = self._rigid_increment(st.theta, self.omega, Mz, dt)
        xo = self._X + uo[:nV]
        u[:nV] = self._rotate_V(xo, math.cos(dth), math.sin(dth)) - self._X
        u[nV:] = uo[nV:]

        inv = None
        last = math.inf
        full = False
        r = self._tmp
        self._begin_step(uo)
        rn = r.FV().NumPy()
        kap = self._kappa
        for it in range(1, opt.max_iter + 1):
            rn[:nV] = self._internal_force(u)
            xc = self._X + u[:nV]
            Mu = self._M @ u[:nV]
            Mx = self._MX + Mu
            # geometric stiffness along the rotation, ½∫h tr(S C) ≈ ½ f_int·x (virial of the
            # internal force); taken from the converged end of the last step, because at an
            # unconverged iterate the stress of the elastic error swamps it
            geo_rot = 0.5 * float(rn[:nV] @ xc)
            rn[:nV] += kap * (self._hinge.T @ u[nV:nV + 2])   # hinge reaction Bᵀλ
            rn[nV:nV + 2] = kap * (self._hinge @ u[:nV])      # hinge constraint B u
            if torque_on:
                self._a_follow.Apply(self.gf.vec, self._tmp2)
                rn += self._tmp2.FV().NumPy()
            rn[:nV] += c * (Mu - Mv)
            rn -= f_const
            if full:
                self._c_mass.Set(c)
                self._a_tangent.AssembleLinearization(self.gf.vec)
                du = (self._a_tangent.mat.Inverse(self.X.FreeDofs(), inverse="umfpack") * r)
                self.stats["factorizations"] += 1
                dun = du.Evaluate().FV().NumPy()
            else:
                if inv is None:
                    inv = self._reference_inverse(dt)
                # tangent of the rotated body ≈ Q_mid A₀ Q_n+1ᵀ: the stress is pushed forward
                # with F_mid (output side) and the strain is taken at F_n+1 (input side); the
                # hinge rows transform the other way round
                th_new = _unwrap(st.theta, self._proxy_angle(u))
                th_mid = 0.5 * (st.theta + th_new)
                rn[:] = self._rotate_X(rn, -th_mid, -th_new)
                self._tmp2.data = inv * r
                dun = self._rotate_X(self._tmp2.FV().NumPy(), th_new, th_mid)
            if not np.all(np.isfinite(dun)):
                raise NewtonFailure("non-finite Newton update")
            if full:
                sigma = 1.0
            else:
                # the rotated reference tangent sees the slope c·I/cos(Δθ/2) along the rotation
                half = 0.5 * (th_new - st.theta)
                inertia = c * float(xc @ Mx)
                sigma = inertia / (math.cos(half) * (inertia + st.geo_rot))
            self._apply_update(u, dun, sigma)
            self.stats["newton_iterations"] += 1
            err = float(np.max(np.abs(dun[:nV])))
            if self._trace is not None:
                self._trace.append((it, full, err))
            # stop when the update, or the error left after it (err · contraction rate), is
            # below the tolerance; the latter saves the last, confirming iteration
            if err < opt.tol_u or (it >= 2 and err * err < 0.1 * opt.tol_u * last):
                break
            # Judge the rate from the third iteration on: the second one typically takes back
            # the rotation that the first picked up from the follower traction's stiffness
            # (absent from the reference tangent) acting on the elastic error at the hinge.
            # Near the tolerance the rate is that of round-off-sized components; the
            # quasi-Newton finishes there in a step or two.
            if (not full and it >= 3 and err > opt.slow_rate * last
                    and err > 100 * opt.tol_u):
                full = True
                self.stats["full_newton_steps"] += 1
            elif full and it >= 3 and err > last:
                raise NewtonFailure(f"Newton diverges (|du| {err:.3e} after {it} iterations)")
            last = err
        else:
            raise NewtonFailure(f"Newton did not converge in {opt.max_iter} iterations "
                                f"(|du| = {err:.3e} m)")

        v_new = np.zeros_like(vn)
        v_new[:nV] = 2.0 / dt * (u[:nV] - uo[:nV]) - vn[:nV]
        work = st.work
        if Mz != 0.0:
            if self.p.follower:
                self._a_follow.Apply(self.gf.vec, self._tmp2)
                f_t = -self._tmp2.FV().NumPy()[:nV]
            else:
                f_t = Mz * self._f_fixed
            work += float(f_t @ (u[:nV] - uo[:nV]))
        theta_new = _unwrap(st.theta, self._proxy_angle(u))
        self._state = FEMState(st.t + dt, u.copy(), v_new, theta_new, Mz, work, geo_rot)

    # ------------------------------------------------------------------ elastic force
    def _begin_step(self, uo):
        """Cache F_n and C_n at the quadrature points for the step from uo."""
        H = self._quad.gradient(uo[: self.nV])
        g00, g01, g10, g11 = 1.0 + H[0], H[1], H[2], 1.0 + H[3]
        self._old_qp = (g00, g01, g10, g11,
                        g00 * g00 + g10 * g10, g00 * g01 + g10 * g11, g01 * g01 + g11 * g11)

    def _strain_energy(self, u) -> float:
        """h ∫ W(C) dx with the quadrature of the elastic force (so that the energy the scheme
        conserves is the one reported)."""
        H = self._quad.gradient(u[: self.nV])
        f00, f01, f10, f11 = 1.0 + H[0], H[1], H[2], 1.0 + H[3]
        W = self.material.energy_components(f00 * f00 + f10 * f10, f00 * f01 + f10 * f11,
                                            f01 * f01 + f11 * f11)
        return self.p.thickness * float(self._quad.weights @ W)

    def _internal_force(self, u) -> np.ndarray:
        """h ∫ F_mid S(C_avg) : ∇w dx for the step from the cached u_n to u (V block)."""
        H = self._quad.gradient(u[: self.nV])
        f00, f01, f10, f11 = 1.0 + H[0], H[1], H[2], 1.0 + H[3]
        g00, g01, g10, g11, c11, c12, c22 = self._old_qp
        s11, s12, s22 = self.material.pk2_components(
            0.5 * (f00 * f00 + f10 * f10 + c11), 0.5 * (f00 * f01 + f10 * f11 + c12),
            0.5 * (f01 * f01 + f11 * f11 + c22))
        m00, m01, m10, m11 = 0.5 * (f00 + g00), 0.5 * (f01 + g01), 0.5 * (f10 + g10), \
            0.5 * (f11 + g11)
        P = np.empty_like(H)
        P[0] = m00 * s11 + m01 * s12
        P[1] = m00 * s12 + m01 * s22
        P[2] = m10 * s11 + m11 * s12
        P[3] = m10 * s12 + m11 * s22
        return self.p.thickness * self._quad.integrate_against_gradient(P)

    # ------------------------------------------------------------------ helpers
    def _rigid_increment(self, th, om, Mz, dt) -> float:
        """Predicted Δθ over dt: rigid Taylor series to dt⁴, mapped through the scheme's
        rotation kinematics."""
        rp = self.rigid
        k = rp.mass * rp.g * rp.l_com / rp.inertia
        s, c = math.sin(th), math.cos(th)
        a = Mz / rp.inertia - k * s
        j = -k * c * om
        q = k * (s * om * om - c * a)
        exact = dt * (om + dt * (a / 2 + dt * (j / 6 + dt * q / 24)))
        # the midpoint rule on positions turns a rotation by ω·dt into 2·atan(ω·dt/2)
        return 2.0 * math.atan(0.5 * exact)

    def _apply_update(self, u, du, sigma=1.0):
        """u ← u − du, with the rigid-rotation part of −du scaled by sigma and applied as an
        exact rotation.

        A linearized rotation δθ·J x stretches the body by δθ²/2, a spurious strain far larger
        than the steel's real one that the next iteration would have to undo; rotating exactly
        removes it, so the iteration only has to resolve the elastic part.
        """
        nV = self.nV
        xc = self._X + u[:nV]
        d = -du[:nV]
        Mx = self._M @ xc
        n = self.ns
        dth = float(Mx[:n] @ d[n:2 * n] - Mx[n:2 * n] @ d[:n]) / float(xc @ Mx)
        u[:nV] = self._rotate_V(xc, math.cos(sigma * dth), math.sin(sigma * dth)) - self._X \
            + (d - dth * self._perp(xc))
        u[nV:] -= du[nV:]

    def _proxy_angle(self, u) -> float:
        uV = u[: self.nV]
        return math.atan2(float(self._s_vec @ uV), self._c0 + float(self._c_vec @ uV))

    def _rotate_V(self, a, c, s):
        n = self.ns
        out = np.empty_like(a)
        out[:n] = c * a[:n] - s * a[n:2 * n]
        out[n:2 * n] = s * a[:n] + c * a[n:2 * n]
        return out

    def _rotate_X(self, a, angle_V, angle_lam):
        """Rotate the vector dofs by angle_V and the hinge multiplier pair by angle_lam."""
        nV = self.nV
        out = np.empty_like(a)
        out[:nV] = self._rotate_V(a[:nV], math.cos(angle_V), math.sin(angle_V))
        c, s = math.cos(angle_lam), math.sin(angle_lam)
        out[nV] = c * a[nV] - s * a[nV + 1]
        out[nV + 1] = s * a[nV] + c * a[nV + 1]
        return out

    def _perp(self, a):
        """J a: every vector dof rotated by +90°."""
        n = self.ns
        return np.concatenate([-a[n:2 * n], a[:n]])

    def _angular_momentum(self, xc, v) -> float:
        n = self.ns
        Mv = self._M @ v[: self.nV]
        return float(xc[:n] @ Mv[n:2 * n] - xc[n:2 * n] @ Mv[:n])


def _check_inputs(Mz, dt):
    try:
        Mz, dt = float(Mz), float(dt)
    except (TypeError, ValueError):
        raise ValueError(f"torque and step must be numbers, got {Mz!r}, {dt!r}") from None
    if not math.isfinite(Mz):
        raise ValueError(f"torque Mz must be finite, got {Mz!r}")
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"step must be finite and > 0, got {dt!r}")
    return Mz, dt


def _unwrap(prev: float, wrapped: float) -> float:
    return prev + math.remainder(wrapped - prev, 2 * math.pi)
