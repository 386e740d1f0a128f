"""Displacement gradients at quadrature points as one sparse matrix.

The elastic force ∫ h P(∇u) : ∇w dx is evaluated as Gᵀ·(weights · P(G u)): G maps the nodal
coefficients to the four components of ∇u at every quadrature point (NGSolve's
IntegrationRuleSpace supplies the points of the element rule and the weights·|J| of the curved
mapping). Two sparse products and a few vectorized array operations replace NGSolve's
element-by-element nonlinear Apply for the same quadrature (faster: the README's benchmarks),
which is where the full model spends its time.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from ngsolve import BilinearForm, Grad, dx
from ngsolve.comp import IntegrationRuleSpace

from .sparse import to_csr


def elastic_rules(mesh, order: int):
    """Integration rules of the elastic energy for displacement order p: the order-2p rule
    (6 points for p = 2). It integrates the small-strain stiffness exactly on straight
    elements; NGSolve's default for ∇u:∇w, order 2(p−1), under-integrates the curved ones
    (3e-3 in K·u of the hanging sag at p = 2). The model, its tangent and `linear.assemble`
    all use these rules."""
    return IntegrationRuleSpace(mesh, order=int(order)).GetIntegrationRules()


class QuadratureGradient:
    """G (4·nq × n) with G u = (∂x u_x, ∂y u_x, ∂x u_y, ∂y u_y) stacked over the nq points,
    weights (nq,) = rule weight · |det J|, and GtW = Gᵀ·diag(weights) (n × 4·nq)."""

    def __init__(self, mesh, V, order: int):
        irs = IntegrationRuleSpace(mesh, order=int(order))
        self.rules = rules = irs.GetIntegrationRules()  # = elastic_rules(mesh, order)
        u = V.TrialFunction()
        q, pq = irs.TestFunction(), irs.TrialFunction()
        n, nq = V.ndof, irs.ndof
        blocks = []
        for i in range(2):
            for j in range(2):
                b = BilinearForm(trialspace=V, testspace=irs)
                b += Grad(u)[i, j] * q * dx(intrules=rules)
                b.Assemble()
                blocks.append(to_csr(b.mat, (nq, n)))
        weighted = sp.vstack(blocks).tocsr()         # rows carry weight·|J|
        mw = BilinearForm(irs)
        mw += pq * q * dx(intrules=rules)
        mw.Assemble()
        self.weights = to_csr(mw.mat, (nq, nq)).diagonal().copy()
        self.nq = nq
        self.G = (sp.diags(np.tile(1.0 / self.weights, 4)) @ weighted).tocsr()
        self.GtW = weighted.T.tocsr()
        self.GtW.eliminate_zeros()  # NGSolve's pattern stores both components per block (half
        # of it zeros; G lost them in the product above): the same sums, bit for bit

    def gradient(self, u) -> np.ndarray:
        """∇u at the points, shape (4, nq): rows ∂x u_x, ∂y u_x, ∂x u_y, ∂y u_y."""
        return (self.G @ u).reshape(4, self.nq)

    def integrate_against_gradient(self, P) -> np.ndarray:
        """∫ P : ∇w dx for every basis function w, P of shape (4, nq) in the same layout."""
        return self.GtW @ P.reshape(-1)
