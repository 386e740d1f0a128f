"""The pendulum's operators and loads on the reference configuration: one home for each of them.

On the vector space V of the mesh (dof layout [x-components | y-components]):
K (small-strain stiffness, thickness included), M (consistent mass ρh), the hinge constraint B
(mean displacement of the hinge edge, 2 rows), the reference positions X (exact coefficients in
the isoparametric space), the gravity load, the drive traction per unit torque and the head's
mean position (for the tip deflection). Every
fidelity builds on `assemble`; the drive traction's weight and normalisation D are defined here
and nowhere else.

Drive torque (the tutorial's zero-resultant traction): t = p0 · w(X) · n on the hinge edge with w =
x/r_rod (zero mean on the symmetric edge, so no net force). The tutorial sets p0 = Mz/D with D = ∫ w
(X × N)_z ds of the reference edge, which gives the moment Mz in the reference configuration only:
the follower traction p0 w cof(F) N acts on the edge of the configuration where the step evaluates
it (the midpoint), whose stretch changes its moment (up to 0.4 % on the soft body under ±2 N m, and
mesh-sensitively, through the hinge edge's corners; on a rigid rotation by Δθ per step, by
cos²(Δθ/2)). The follower drive therefore takes p0 = Mz / D(u), D(u) the moment about the pivot of
the unit-amplitude traction in that configuration (`follower_amplitude`), so the moment is Mz in
every configuration, as in the rigid and reduced models. The fixed-direction drive keeps the
reference D (its moment is Mz cos θ by design).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from ngsolve import (BilinearForm, CF, GridFunction, IfPos, InnerProduct, Integrate, LinearForm,
                     Sym, Grad, VectorH1, ds, dx, specialcf, sqrt, x, y)

from .corotation import perp
from .geometry import HINGE
from .material import NeoHookean
from ..params import PendulumParams
from .quadrature import elastic_rules
from .sparse import to_csr


def torque_weight(p: PendulumParams):
    """w(X) = x / r_rod, the drive traction's distribution over the hinge edge (a CF)."""
    return x / p.r_rod


def torque_normalisation(mesh, p: PendulumParams) -> float:
    """D = ∫ w (X × N)_z ds over the hinge edge [m²], so that p0 = Mz / D."""
    N = specialcf.normal(2)
    return Integrate(torque_weight(p) * (x * N[1] - y * N[0]), mesh,
                     definedon=mesh.Boundaries(HINGE))


def follower_amplitude(Mz: float, force: np.ndarray, x: np.ndarray) -> float:
    """p0 [N/m] that makes the traction whose nodal forces per unit amplitude are `force` (n,)
    [m] apply the moment Mz [N m] about the pivot on the configuration of coefficient positions x
    (n,) [m]: its moment is force · J x, exact because the isoparametric space holds the virtual
    rotation J x. NaN where that moment is not positive (an edge turned inside out), which the
    Newton iteration treats as an inverted element."""
    D = float(force @ perp(x))
    return Mz / D if D > 0.0 else math.nan


@dataclass
class LinearOperators:
    """The operators and loads of the body on its reference configuration (module docstring), on the
    vector space V with dof layout [x-components | y-components]."""
    V: object              # NGSolve VectorH1 space; dof layout [x-components | y-components]
    K: sp.csr_matrix       # small-strain stiffness [N/m]
    M: sp.csr_matrix       # consistent mass [kg]
    B: np.ndarray          # (2, n) hinge constraint: B u = ∫_hinge u ds
    X: np.ndarray          # reference positions as coefficients [m]
    f_grav: np.ndarray     # gravity load for g = p.g along −y [N] (also when gravity is off)
    f_torque: np.ndarray   # fixed-direction drive traction per unit torque, ∫ (w/D) N·δu ds [1/m]
    D: float               # torque normalisation [m²]
    T_head: np.ndarray     # (2, n) area-mean position of the head: T_head x = (x̄, ȳ) [m]

    def tip_deflection(self, u_body: np.ndarray) -> float:
        """The head centre's elastic displacement normal to the body axis [m] for a body-frame
        displacement u_body (n,): the x-component of the head's mean displacement (the body
        axis is −y; positive = leading the rotation)."""
        return float(self.T_head[0] @ u_body)

    @property
    def s_vec(self) -> np.ndarray:
        """Best-fit rotation proxy (tutorial): s·u = ρh ∫ X × u dx = (M J X)·u (uniform ρh)."""
        return self.M @ perp(self.X)

    @property
    def c_vec(self) -> np.ndarray:
        """c·u = ρh ∫ X · u dx = (M X)·u, the proxy's cosine part."""
        return self.M @ self.X


def assemble(mesh, p: PendulumParams) -> LinearOperators:
    """Assemble the operators of the body meshed by `mesh` (`geometry.make_mesh`) with the
    parameters p; the strain energy carries the thickness h as inertia and gravity do."""
    mat = NeoHookean(p)
    V = VectorH1(mesh, order=int(p.order))
    n = V.ndof
    u, w = V.TnT()
    k = BilinearForm(V, symmetric=False)
    k += p.thickness * InnerProduct(mat.hooke(Sym(Grad(u))), Sym(Grad(w))) \
        * dx(intrules=elastic_rules(mesh, p.order))
    k.Assemble()
    m = BilinearForm(V)
    m += p.rho_area * InnerProduct(u, w) * dx
    m.Assemble()

    def load(expr):
        lf = LinearForm(V)
        lf += expr
        lf.Assemble()
        return lf.vec.FV().NumPy().copy()

    B = np.vstack([load(w[0] * ds(HINGE)), load(w[1] * ds(HINGE))])
    D = torque_normalisation(mesh, p)
    f_torque = load(torque_weight(p) * InnerProduct(specialcf.normal(2), w) * ds(HINGE)) / D
    gX = GridFunction(V)
    gX.Set(CF((x, y)))
    head = IfPos(p.r_head - sqrt(x * x + (y + p.l_center) ** 2), 1.0, 0.0)  # hanging: centre below
    T_head = np.vstack([load(head * w[0] * dx), load(head * w[1] * dx)]) / Integrate(head, mesh)
    return LinearOperators(V, to_csr(k.mat, (n, n)), to_csr(m.mat, (n, n)), B,
                           gX.vec.FV().NumPy().copy(), load(-p.rho_area * p.g * w[1] * dx),
                           f_torque, D, T_head)
