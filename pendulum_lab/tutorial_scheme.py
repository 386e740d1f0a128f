"""The tutorial's own time integration, kept as the baseline the benchmarks measure against.

This reproduces the scheme of ``fem_pendulum_torque_tutorial.txt`` (section 2.6–2.7) step for
step, with the SAME physics as `fmu_pendulum.full.model.FullPendulum` so that only the scheme differs:

* same mesh (`make_mesh`), same material (`NeoHookean`, strain energy multiplied by the thickness
  h — the tutorial itself forgot that factor), same follower / fixed traction with the D_eff
  conversion, same hinge (mean-zero displacement, two Lagrange multipliers), gravity only
  assembled when switched on;
* the tutorial's scheme: Newmark average acceleration (β = 1/4, γ = 1/2) written on the
  total-Lagrangian displacement, started from **zero acceleration** (the source of the lag
  ≈ α·dt/2·t under a constant torque), solved with ``ngsolve.solvers.NewtonMinimization``
  (full Newton, the tangent assembled and refactorized with ``sparsecholesky`` in every
  iteration, ``maxerr=1e-6``, ``maxit=20``), non-convergence only counted, never acted on —
  the tutorial carries on with whatever iterate Newton left;
* outputs through ``Integrate`` every step: θ is the tutorial's best-fit rotation proxy (three
  integrals), ω — which the tutorial does not have — is angular momentum over the current polar
  inertia about the pivot, both integrated from the fields the way the tutorial computes θ.

The tutorial also interpolates the Cauchy stress and the von Mises stress and stores the
displacement and stress histories after every step. That is post-processing, not time
integration; the benchmarks' baseline runs WITHOUT it (``tutorial_postprocessing=False``, the
default), which makes the baseline faster and the speed-up we report conservative. Pass
``tutorial_postprocessing=True`` to reproduce the tutorial loop exactly.

Protocol (same as the FEM model, so `scenes.run_scene` drives it): ``step(Mz, dt)``, ``t``,
``theta`` (unwrapped over full turns), ``omega``, ``energy()``, ``stats``.
"""
from __future__ import annotations

import contextlib
import io
import math

import numpy as np
from ngsolve import (CF, BilinearForm, Cof, GridFunction, Grad, H1, Id, InnerProduct, Integrate,
                     MatrixValued, Norm, NumberSpace, Parameter, Variation, VectorH1, IfPos, ds,
                     dx, specialcf, x, y)
from ngsolve.solvers import NewtonMinimization

from fmu_pendulum.body.geometry import HINGE, MATERIAL, make_mesh
from fmu_pendulum.body.operators import torque_normalisation, torque_weight
from fmu_pendulum.body.material import NeoHookean
from fmu_pendulum.params import PendulumParams
from fmu_pendulum.rigid import RigidProperties
from fmu_pendulum.stepping import check_inputs


class TutorialPendulum:
    """Newmark-from-zero-acceleration FEM pendulum of the tutorial (the benchmarks' baseline).

    params: `PendulumParams`; theta0 [rad], omega0 [rad/s]: rigid initial rotation and velocity
    field. ``inverse``, ``maxerr``, ``maxit`` are passed to ``NewtonMinimization`` (tutorial
    values by default).
    """

    def __init__(self, params: PendulumParams | None = None, theta0: float = 0.0,
                 omega0: float = 0.0, mesh=None, tutorial_postprocessing: bool = False,
                 inverse: str = "sparsecholesky", maxerr: float = 1e-6, maxit: int = 20):
        self.p = (params or PendulumParams()).validate()
        self.mesh = mesh if mesh is not None else make_mesh(self.p)
        self.rigid = RigidProperties.from_mesh(self.mesh, self.p)
        self.tutorial_postprocessing = bool(tutorial_postprocessing)
        self.newton_args = dict(inverse=inverse, maxerr=maxerr, maxit=maxit)
        self.theta0, self.omega0 = float(theta0), float(omega0)
        self.material = NeoHookean(self.p)
        self._build()
        self.reset()

    # ------------------------------------------------------------------ setup (tutorial 2.6.3-2.7)
    def _build(self):
        p, mesh, mat = self.p, self.mesh, self.material
        self.V = VectorH1(mesh, order=int(p.order))
        Q = NumberSpace(mesh, definedon=mesh.Boundaries(HINGE))
        self.FES = self.V * Q ** 2
        (u, q), (v, pp) = self.FES.TnT()
        self.gf_u, self.gf_v, self.gf_a = (GridFunction(self.FES) for _ in range(3))
        self.gf_u_old, self.gf_v_old, self.gf_a_old = (GridFunction(self.FES) for _ in range(3))
        self.tau = Parameter(0.01)
        self.p0 = Parameter(0.0)
        rho_a = p.rho_area

        bfa = BilinearForm(self.FES)
        F = Id(2) + Grad(u)
        # strain energy times thickness: the one physics change against the tutorial text
        bfa += Variation((p.thickness * mat.energy(F.trans * F)) * dx(MATERIAL)).Compile()
        bfa += (InnerProduct(u, pp) + InnerProduct(v, q)) * ds(HINGE)
        uo, vo, ao = (g.components[0] for g in (self.gf_u_old, self.gf_v_old, self.gf_a_old))
        vel_new = 2 / self.tau * (u - uo) - vo
        acc_new = 2 / self.tau * (vel_new - vo) - ao
        bfa += rho_a * InnerProduct(acc_new, v) * dx(MATERIAL)
        if p.gravity:
            bfa += -rho_a * InnerProduct(CF((0, -p.g)), v) * dx(MATERIAL)

        r = CF((x, y))
        N_ref = specialcf.normal(2)
        traction_amplitude = self.p0 * torque_weight(p)
        # the tutorial's D_eff uses the moment arm −(X × N)_z: the same normalisation, sign flipped
        self.D_eff = -torque_normalisation(mesh, p)
        if p.follower:
            Fb = Id(2) + Grad(u).Trace()
            nJ_s = Cof(Fb) * N_ref
            J_s = Norm(nJ_s)
            n_cur = nJ_s / IfPos(J_s, J_s, 1)
            applied = traction_amplitude * n_cur * J_s
        else:
            applied = traction_amplitude * N_ref
        bfa += InnerProduct(applied, v) * ds(HINGE)
        self.bfa = bfa
        self._r = r

        if self.tutorial_postprocessing:
            self.gf_sigma = GridFunction(MatrixValued(H1(mesh, order=2, definedon=mesh.Materials(MATERIAL))))
            self.gf_vm = GridFunction(H1(mesh, order=2, definedon=mesh.Materials(MATERIAL)))

    # ------------------------------------------------------------------ state
    def reset(self):
        """Rigid rotation θ0 with rigid velocity ω0, and — as in the tutorial — zero acceleration."""
        c, s = math.cos(self.theta0), math.sin(self.theta0)
        r = self._r
        r0 = CF((c * r[0] - s * r[1], s * r[0] + c * r[1]))
        for g in (self.gf_u, self.gf_v, self.gf_a, self.gf_u_old, self.gf_v_old, self.gf_a_old):
            g.vec[:] = 0.0
        self.gf_u.components[0].Set(r0 - r, definedon=self.mesh.Materials(MATERIAL))
        self.gf_v.components[0].Set(CF((-self.omega0 * r0[1], self.omega0 * r0[0])),
                                    definedon=self.mesh.Materials(MATERIAL))
        self.t = 0.0
        self._theta = self.theta0
        self.stats = {"steps": 0, "newton_iterations": 0, "factorizations": 0,
                      "newton_failures": 0, "first_failure_t": None}
        if self.tutorial_postprocessing:
            self.u_history = GridFunction(self.V, multidim=0)
            self.vm_history = GridFunction(self.gf_vm.space, multidim=0)

    # ------------------------------------------------------------------ stepping (tutorial run_simulation)
    def step(self, Mz: float, dt: float):
        """One Newmark step of dt [s] with drive torque Mz [N m]. Newton failure is only counted."""
        Mz, dt = check_inputs(Mz, dt)
        self.tau.Set(dt)
        self.p0.Set(Mz / self.D_eff)
        self.gf_u_old.vec.data = self.gf_u.vec
        self.gf_v_old.vec.data = self.gf_v.vec
        self.gf_a_old.vec.data = self.gf_a.vec
        with contextlib.redirect_stdout(io.StringIO()):  # the "might not converge" warning
            status, nit = NewtonMinimization(a=self.bfa, u=self.gf_u, printing=False,
                                             **self.newton_args)
        self.t += dt
        st = self.stats
        st["steps"] += 1
        st["newton_iterations"] += nit
        st["factorizations"] += nit  # one assembly + factorization per iteration
        if status != 0 or not np.all(np.isfinite(self.gf_u.vec.FV().NumPy())):
            st["newton_failures"] += 1
            if st["first_failure_t"] is None:
                st["first_failure_t"] = self.t
        self.gf_v.vec.data = 2 / dt * (self.gf_u.vec - self.gf_u_old.vec) - self.gf_v_old.vec
        self.gf_a.vec.data = 2 / dt * (self.gf_v.vec - self.gf_v_old.vec) - self.gf_a_old.vec
        th = self._proxy_angle()
        self._theta = self._theta + math.remainder(th - self._theta, 2 * math.pi) \
            if math.isfinite(th) else th
        if self.tutorial_postprocessing:
            u_cur = self.gf_u.components[0]
            Fc = Id(2) + Grad(u_cur)
            self.gf_sigma.Interpolate(self.material.cauchy(Fc))
            self.gf_vm.Set(self.material.von_mises(Fc))
            self.u_history.AddMultiDimComponent(u_cur.vec)
            self.vm_history.AddMultiDimComponent(self.gf_vm.vec)

    def _proxy_angle(self) -> float:
        """Tutorial's rigid_body_proxy_angle: best-fit rotation by three Integrate calls."""
        r, u_sol, mesh = self._r, self.gf_u.components[0], self.mesh
        on = mesh.Materials(MATERIAL)
        denom = Integrate(InnerProduct(r, r), mesh, definedon=on)
        s_num = Integrate(r[0] * u_sol[1] - r[1] * u_sol[0], mesh, definedon=on)
        c_num = Integrate(InnerProduct(r, r + u_sol), mesh, definedon=on)
        return float(np.arctan2(s_num / denom, c_num / denom))

    # ------------------------------------------------------------------ outputs
    @property
    def ndof(self) -> int:
        """Unknowns of the nonlinear system (displacement and hinge multipliers)."""
        return self.FES.ndof

    @property
    def theta(self) -> float:
        """Best-fit rotation angle [rad], unwrapped over full turns."""
        return self._theta

    @property
    def omega(self) -> float:
        """Angular momentum over polar inertia of the current configuration [rad/s] (Integrate)."""
        u, v = self.gf_u.components[0], self.gf_v.components[0]
        xc = self._r + u
        rho_a, mesh, on = self.p.rho_area, self.mesh, self.mesh.Materials(MATERIAL)
        L = Integrate(rho_a * (xc[0] * v[1] - xc[1] * v[0]), mesh, definedon=on)
        Ic = Integrate(rho_a * InnerProduct(xc, xc), mesh, definedon=on)
        return float(L / Ic)

    def angular_momentum(self) -> float:
        """Angular momentum about the pivot [kg m²/s]."""
        u, v = self.gf_u.components[0], self.gf_v.components[0]
        xc = self._r + u
        return float(Integrate(self.p.rho_area * (xc[0] * v[1] - xc[1] * v[0]), self.mesh,
                               definedon=self.mesh.Materials(MATERIAL)))

    def energy(self) -> dict:
        """Kinetic, strain (times h) and gravity energy [J], zero of potential at the pivot."""
        p, mesh, on = self.p, self.mesh, self.mesh.Materials(MATERIAL)
        u, v = self.gf_u.components[0], self.gf_v.components[0]
        kin = Integrate(0.5 * p.rho_area * InnerProduct(v, v), mesh, definedon=on)
        F = Id(2) + Grad(u)
        strain = Integrate(p.thickness * self.material.energy(F.trans * F), mesh, definedon=on)
        grav = Integrate(p.rho_area * p.g_eff * (y + u[1]), mesh, definedon=on) if p.gravity else 0.0
        return {"kinetic": kin, "strain": strain, "gravity": grav, "total": kin + strain + grav}
