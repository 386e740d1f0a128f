"""Stress stiffening of the floating-frame body by its own preloads (SID geometric stiffness).

A slender body pre-stressed by the centrifugal field and by gravity is stiffer in bending where it
is in tension (the string effect of a swinging pendulum) and softer where it is compressed. The
linear floating-frame model misses this second-order effect; the "standard input data" of
multibody flexible bodies (Wallrapp's SID, DLR FlexibleBodies, Simpack) carry it as geometric
stiffness matrices of unit preloads projected on the modal basis:

    K_G,i = Φᵀ K_geo(σ_i) Φ,   (K_G,i)_ab = ∫ h σ_i : (∇φ_aᵀ ∇φ_b) dx,

σ_i = λ* tr ε(u_i) I + 2μ ε(u_i) the stress of the linear static response u_i (with inertia relief,
`body.modes.ConstrainedSolver`) to the unit load i: the centrifugal field M X (per ω²) and the two
body-frame gravity components (per sin θ and cos θ). With the body-frame preload factors
z = (ω², sin θ, cos θ) the elastic equation gains −Σ z_i K_G,i q. The same second-order
displacement field that makes K_G (rotation-consistent kinematics: a bent rod shortens, a
rotated head moves on an arc) changes the load potentials, so the Lagrangian carries

    inertia   I(q) − qᵀ K_G,c q                  (centrifugal: ½ ω² qᵀK_G,c q is kinetic),
    gravity   + ½ qᵀ (sin θ K_G,x + cos θ K_G,y) q,

which gives the stiffening in the elastic equation and the matching terms in the rotation, so the
energy stays the conserved one (`model`). The integrals use the full model's quadrature rule
(`body.quadrature.QuadratureGradient`).
"""
from __future__ import annotations

import numpy as np

from ..body.quadrature import QuadratureGradient


# finite-difference size of the preload strain and of the shape gradients: strain ~1e-6, so the
# O(strain²) truncation and the ~1e-16/strain round-off are both ≲ 1e-9 relative
FD_STRAIN = 1e-6


def _first_piola(material, H):
    """P = F S(FᵀF) at the points for displacement gradients H (4, nq) [Pa], same layout."""
    f00, f01, f10, f11 = 1.0 + H[0], H[1], H[2], 1.0 + H[3]
    s11, s12, s22 = material.pk2_components(f00 * f00 + f10 * f10, f00 * f01 + f10 * f11,
                                            f01 * f01 + f11 * f11)
    return np.stack([f00 * s11 + f01 * s12, f00 * s12 + f01 * s22,
                     f10 * s11 + f11 * s12, f10 * s12 + f11 * s22])


def stretch_stiffness(mesh, V, material, p, Phi: np.ndarray, responses: np.ndarray) -> np.ndarray:
    """D (k, m, m): Φᵀ [d K_T(I + t ε_i)/dt at 0] Φ, the derivative of the full model's own
    tangent (Neo-Hookean, its quadrature rule) along the *strain* ε_i = sym ∇u_i of each static
    response: the geometric stiffness K_geo(σ_i) of the SID matrices above plus the
    initial-stretch and material terms of the same order (which for a stretched rod's axial
    modes cancel most of K_geo: Neo-Hookean softens in tension). The local rotation of u_i is
    left out: in the linear floating frame it would only rotate the tangent (a commutator that
    the linear shapes cannot follow), which the exact kinematics does not see. Central mixed
    differences at the quadrature points."""
    quad = QuadratureGradient(mesh, V, int(p.order))
    m, k = Phi.shape[1], responses.shape[1]
    H = (quad.G @ Phi).reshape(4, quad.nq, m)
    R = (quad.G @ responses).reshape(4, quad.nq, k)
    w = p.thickness * quad.weights
    D = np.zeros((k, m, m))
    for i in range(k):
        e12 = 0.5 * (R[1, :, i] + R[2, :, i])
        Ei = np.stack([R[0, :, i], e12, e12, R[3, :, i]])          # rotation-free gradient
        if not np.abs(Ei).max() > 0.0:   # no such load (gravity off)
            continue
        ti = FD_STRAIN / np.abs(Ei).max()
        for b in range(m):
            db = FD_STRAIN / np.abs(H[:, :, b]).max()
            A, B = ti * Ei, db * H[:, :, b]
            d2 = (_first_piola(material, A + B) - _first_piola(material, A - B)
                  - _first_piola(material, B - A) + _first_piola(material, -A - B))
            D[i, :, b] = np.einsum("cq,cqa->a", d2 * w, H) / (4.0 * ti * db)
    return 0.5 * (D + D.transpose(0, 2, 1))


class Shortening:
    """The second-order displacement field w₂(q) behind the preload terms above, as a field.

    The reduced Lagrangian's terms −qᵀK_G,c q (inertia) and ½ qᵀK_G,x/y q (gravity) are the
    work of the preloads f_i on w₂: by reciprocity (f_i = K u_i) and the inextensibility of the
    bent body, f_iᵀ w₂ = −½ qᵀ K_G,i q. The field here is the one in the span of the static
    responses u_i that meets these relations exactly: w₂ = U A⁻¹ b(q), A_ij = f_iᵀ u_j,
    b_i = −½ qᵀK_G,i q. Adding it to X + Φq makes a full-model field whose inertia, angular
    momentum and gravity potential are the reduced model's (the hand-over of fidelity auto);
    without it the mapped body is longer by the shortening, and the angular momentum it
    carries at the same rate is off by qᵀK_G,c q / I (2e-4 on a rubber-like body at
    hand-over, which the full model then turned into a θ drift).

    Parameters
    ----------
    loads : ndarray, shape (n, k)
        The unit preloads f_i (body frame) [N].
    responses : ndarray, shape (n, k)
        Their static responses u_i [m].
    stiffness : sequence of ndarray, shape (m, m)
        The K_G,i of `stretch_stiffness` [N/m per unit preload].
    """

    def __init__(self, loads: np.ndarray, responses: np.ndarray, stiffness):
        keep = [i for i in range(responses.shape[1]) if np.abs(responses[:, i]).max() > 0.0]
        gram = loads[:, keep].T @ responses[:, keep]
        self._coef = responses[:, keep] @ np.linalg.inv(0.5 * (gram + gram.T))
        self._K = [stiffness[i] for i in keep]

    def field(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(w₂, ẇ₂), shape (n,): the field [m] and its rate [m/s] at the modal coordinates q
        and rates v, shape (m,)."""
        b = np.array([-0.5 * float(q @ (K @ q)) for K in self._K])
        bd = np.array([-float(q @ (K @ v)) for K in self._K])
        return self._coef @ b, self._coef @ bd
