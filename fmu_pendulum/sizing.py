"""Local mesh sizes of the pendulum and an estimate of the problem size before meshing.

Sizes [m] follow the physics rather than the tutorial's ratios: the rod is resolved by its width w =
2·r_rod (ROD_ACROSS isotropic elements across, at most maxh along, so the aspect ratio stays
bounded), the hinge edge and the rod-head junction arc by HINGE_ACROSS segments, the two re-entrant
rod-head corners by w/CORNER_ACROSS, the head by r_head/5 inside and r_head/20 on its circles (the
tutorial's head). Every size scales with s = maxh / REF_MAXH, so one number refines or coarsens the
whole mesh. The counts were chosen with the study `python -m benchmarks mesh_convergence`, which
then found: on the slender rod the tip deflection against a twice-finer mesh is 10 % off without any
junction refinement, 1.6 % with the corners at w/16, 0.65 % at w/32 (0.39 % at w/64), for 4,746 /
5,172 / 5,512 / 5,814 dofs. The hinge edge's ends carry the largest drive traction (x/r_rod · n): on
the soft body under ±2 N m (`soft_torque`, 1 s, suzuki4 at 0.00125 s) θ against the twice-finer mesh
is 3.3e-4 rad off without their grading and 3.7e-5 with it at w/32, for 4,778 dofs instead of 4,512.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

REF_MAXH = 0.03     # [m] the maxh at which the counts below hold
ROD_ACROSS = 2      # elements across the rod width at maxh = REF_MAXH (order >= 2)
ROD_ACROSS_P1 = 4   # the same for order 1 (linear triangles need more to bend)
HINGE_ACROSS = 4    # segments along the hinge edge at maxh = REF_MAXH
CORNER_ACROSS = 32  # rod width / element size at the rod-head corners, at maxh = REF_MAXH
HINGE_CORNER_ACROSS = 32  # rod width / element size at the hinge edge's two ends, at REF_MAXH
HEAD_FRACTION = 1 / 5      # head face size / r_head
CIRCLE_FRACTION = 1 / 20   # head circle edge size / r_head


@dataclass(frozen=True)
class MeshSizes:
    """Local mesh sizes [m]: rod face, hinge edge, head face, head circle edges, and the two
    re-entrant corners where the rod joins the head (their stress singularity sets how fast the
    bending compliance converges)."""
    rod: float
    hinge: float
    head: float
    circles: float
    corner: float
    hinge_corner: float | None = None   # size at the hinge edge's two ends (None: the hinge's)


def local_sizes(p, rod_across: float | None = None, hinge_across: float | None = None,
                corner_across: float | None = None) -> MeshSizes:
    """The local sizes [m] of `geometry.make_mesh` for the parameters p (a PendulumParams)."""
    if rod_across is None:
        rod_across = ROD_ACROSS if int(p.order) >= 2 else ROD_ACROSS_P1
    if hinge_across is None:
        hinge_across = HINGE_ACROSS
    if corner_across is None:
        corner_across = CORNER_ACROSS
    s = p.maxh / REF_MAXH
    w = 2.0 * p.r_rod
    rod = min(p.maxh, s * w / rod_across)
    hinge = min(rod, s * w / hinge_across)
    head = min(p.maxh, s * p.r_head * HEAD_FRACTION)
    circles = min(head, s * p.r_head * CIRCLE_FRACTION)
    corner = min(hinge, s * w / corner_across)
    hinge_corner = min(hinge, s * w / HINGE_CORNER_ACROSS)
    return MeshSizes(rod, hinge, head, circles, corner, hinge_corner)


# ---------------------------------------------------------------------- size estimate
GRADING = 0.3       # netgen's default mesh-size grading: h may grow by ~0.3 per unit distance
AREA_FACTOR = 0.46  # mean triangle area / h² of netgen's meshes (calibrated: tests/test_sizing.py)
MAX_ORDER = 4       # highest polynomial order the tests cover


@dataclass(frozen=True)
class SizeEstimate:
    """Predicted mesh and problem size before meshing."""
    elements: float     # triangles
    boundary: float     # boundary segments
    dofs: float         # unknowns of the full model (VectorH1 of the order, plus 2 multipliers)


def _rod_samples(p, n_across=24, n_along=600):
    """Midpoints and areas [m²] of a raster of the rod outside the head (body-up frame)."""
    import numpy as np
    y_end = p.l_center - math.sqrt(p.r_head ** 2 - p.r_rod ** 2)
    xs = (np.arange(n_across) + 0.5) / n_across * 2 * p.r_rod - p.r_rod
    ys = (np.arange(n_along) + 0.5) / n_along * y_end
    X, Y = np.meshgrid(xs, ys)
    return X.ravel(), Y.ravel(), 2 * p.r_rod * y_end / X.size


def _head_samples(p, n_radial=40, n_angle=720):
    import numpy as np
    dr = (p.r_head - p.r_hole) / n_radial
    r = p.r_hole + (np.arange(n_radial) + 0.5) * dr
    phi = (np.arange(n_angle) + 0.5) / n_angle * 2 * math.pi
    R, PHI = np.meshgrid(r, phi)
    x, y = R * np.cos(PHI), p.l_center + R * np.sin(PHI)
    return x.ravel(), y.ravel(), (R * dr * 2 * math.pi / n_angle).ravel()


def size_field(p, x, y, h: MeshSizes | None = None):
    """Predicted local element size [m] at points (x, y) of the body (body-up frame): the
    smallest of the local sizes, each grown by GRADING with the distance from where it is set."""
    import numpy as np
    h = h or local_sizes(p)
    y_end = p.l_center - math.sqrt(p.r_head ** 2 - p.r_rod ** 2)
    rho = np.hypot(x, y - p.l_center)
    in_head = rho <= p.r_head
    d_rod = np.hypot(np.maximum(np.abs(x) - p.r_rod, 0), np.maximum(y - y_end, 0))
    d_hinge = np.hypot(np.maximum(np.abs(x) - p.r_rod, 0), np.maximum(y, 0))
    d_head = np.maximum(rho - p.r_head, 0)
    g = GRADING
    out = np.minimum.reduce([
        np.full_like(x, p.maxh),
        np.where(in_head, h.head, h.rod),
        np.where(in_head, h.rod + g * d_rod, h.head + g * d_head),
        h.hinge + g * d_hinge,
        h.hinge + g * np.hypot(np.maximum(np.abs(x) - p.r_rod, 0), np.abs(y - y_end)),
        h.corner + g * np.hypot(np.abs(x) - p.r_rod, y - y_end),
        (h.hinge_corner or h.hinge) + g * np.hypot(np.abs(x) - p.r_rod, y),
        h.circles + g * np.abs(rho - p.r_hole),
        h.circles + g * np.abs(rho - p.r_head)])
    return out


@functools.lru_cache(maxsize=64)
def estimate(p, sizes: MeshSizes | None = None) -> SizeEstimate:
    """Element, boundary-segment and dof counts predicted for `make_mesh(p)` without meshing.

    Elements = ∫ dA / (AREA_FACTOR · h(x)²) over the body with the size field above; boundary
    segments = ∮ ds / h; dofs from Euler's formula for a triangulation with one hole
    (V = (T + B)/2, E = (3T + B)/2): 2·(V + (p−1)·E + (p−1)(p−2)/2·T) + 2.
    Calibrated in tests/test_sizing.py against real meshes.
    """
    import numpy as np
    h = sizes or local_sizes(p)
    T = 0.0
    for xs, ys, dA in (_rod_samples(p), _head_samples(p)):
        T += float(np.sum(dA / (AREA_FACTOR * size_field(p, xs, ys, h) ** 2)))
    B = 0.0
    y_end = p.l_center - math.sqrt(p.r_head ** 2 - p.r_rod ** 2)
    n = 400
    s = (np.arange(n) + 0.5) / n
    curves = [  # (x, y, length) of the boundary curves
        ((2 * s - 1) * p.r_rod, 0 * s, 2 * p.r_rod),
        (0 * s + p.r_rod, s * y_end, 2 * y_end)]  # both sides, symmetric
    for r in (p.r_hole, p.r_head):
        phi = 2 * math.pi * s
        curves.append((r * np.cos(phi), p.l_center + r * np.sin(phi), 2 * math.pi * r))
    for xs, ys, length in curves:
        B += float(np.mean(1.0 / size_field(p, xs, ys, h))) * length
    k = int(p.order)
    V, E = (T + B) / 2, (3 * T + B) / 2
    return SizeEstimate(T, B, 2 * (V + (k - 1) * E + (k - 1) * (k - 2) / 2 * T) + 2)
