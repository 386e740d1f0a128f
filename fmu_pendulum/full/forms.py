"""The full model's spaces, forms and precomputed vectors: the finite-element setup of
`model.FullPendulum` (`FullForms`), built once when the model is made."""
from __future__ import annotations

import numpy as np
from ngsolve import (BilinearForm, Cof, FESpace, GridFunction, Grad, Id, InnerProduct,
                     NumberSpace, Parameter, ds, specialcf)

from ..body.geometry import HINGE
from ..body.operators import follower_amplitude, torque_weight
from .elastic import ElasticForce
from .tangent import ExactTangent


class FullForms:
    """The setup of `model.FullPendulum`, which provides `p`, `mesh`, `material`, `ops`, `beta`
    and the options."""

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

    @staticmethod
    def _cf(expr):
        """The coefficient-function tree compiled (NGSolve's Compile, no C++ compiler needed)."""
        return expr.Compile(realcompile=False, wait=True)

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
        self.elastic = ElasticForce(self.mesh, self.V, mat, p.order, p.thickness,
                                    beta=self.beta)
        rules = self.elastic.rules
        # follower traction at the midpoint configuration, t0 = p0 w(X) cof(F_mid) N
        self._p0 = Parameter(0.0)
        Fb = Id(2) + 0.5 * (Grad(u).Trace() + Grad(un).Trace())
        t_follow = self._p0 * torque_weight(p) * (Cof(Fb) * specialcf.normal(2))
        self._a_follow = BilinearForm(self.fes, nonassemble=True)
        self._a_follow += self._cf(-InnerProduct(t_follow, w)) * ds(HINGE)
        self.exact = ExactTangent(self.fes, p, mat, rules, self._hinge_form(), un, self._cf,
                                  t_follow if p.follower else None, self.beta)

    def _follower_forces(self, Mz: float) -> np.ndarray:
        """The follower traction's term of the residual at the iterate (minus its nodal forces
        [N], in self._tmp2), its amplitude p0 set so that its moment about the pivot at the
        midpoint configuration is exactly Mz [N m] (`body.operators.follower_amplitude`). The
        tangents take the amplitude as given: its derivative, a rank-one term (5e-4 of the
        residual's change on a very soft body, `tests/test_fem_newton_safeguards.py`), is what
        full Newton then contracts by per iteration."""
        self._p0.Set(1.0)
        self._a_follow.Apply(self.gf.vec, self._tmp2)
        r = self._tmp2.FV().NumPy()
        nV = self.nV
        p0 = follower_amplitude(Mz, -r[:nV], self._X + 0.5 * (self._u[:nV] + self._u_old[:nV]))
        self._p0.Set(p0)
        r *= p0
        return r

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

    def _constant_loads(self, Mz: float) -> np.ndarray:
        """External loads that do not depend on u: gravity and a fixed-direction drive [N]."""
        f = np.zeros(self.fes.ndof)
        if self._f_grav is not None:
            f[: self.nV] += self._f_grav
        if self._f_fixed is not None and Mz != 0.0:
            f[: self.nV] += Mz * self._f_fixed
        return f
