"""Rigid rotations of coefficient vectors of the vector space (dof layout [x-components | y-components]).

The vector space is isoparametric, so rotating every vector dof rotates the field exactly; these
are the operations the co-rotated Newton of the full model and the floating frame of the reduced
model are built from.
"""
from __future__ import annotations

import math

import numpy as np


def perp(a: np.ndarray) -> np.ndarray:
    """J a: every vector dof of a coefficient vector rotated by +90°."""
    n = a.shape[0] // 2
    return np.concatenate([-a[n:], a[:n]])


def rotate(a: np.ndarray, c: float, s: float) -> np.ndarray:
    """R a: every vector dof rotated by the angle with cosine c and sine s."""
    n = a.shape[0] // 2
    out = np.empty_like(a)
    out[:n] = c * a[:n] - s * a[n:]
    out[n:] = s * a[:n] + c * a[n:]
    return out


def rotate_by(a: np.ndarray, angle: float) -> np.ndarray:
    """R(angle) a [rad]."""
    return rotate(a, math.cos(angle), math.sin(angle))


def rotate_with_pair(a: np.ndarray, n: int, angle: float, angle_pair: float) -> np.ndarray:
    """The first n entries (vector dofs) rotated by `angle`, the pair after them (the hinge
    multipliers λx, λy) by `angle_pair` [rad]; the full model's Newton vectors."""
    out = np.empty_like(a)
    out[:n] = rotate_by(a[:n], angle)
    c, s = math.cos(angle_pair), math.sin(angle_pair)
    out[n] = c * a[n] - s * a[n + 1]
    out[n + 1] = s * a[n] + c * a[n + 1]
    return out


def rotate_exactly(x: np.ndarray, d: np.ndarray, M, sigma: float = 1.0) -> np.ndarray:
    """x + d with the rigid rotation part of d (its M-projection δθ on J x) scaled by σ and
    applied as an exact rotation [m].

    A linearized rotation δθ·J x stretches the body by δθ²/2, a spurious strain far larger
    than a stiff body's real one that the next Newton iteration would have to undo; rotating
    exactly removes it, so the iteration only has to resolve the elastic part.
    """
    Mx = M @ x
    dth = float(perp(Mx) @ d) / float(x @ Mx)
    return rotate_by(x, sigma * dth) + (d - dth * perp(x))


def unwrap(prev: float, wrapped: float) -> float:
    """The angle equal to `wrapped` modulo 2π that is nearest to `prev` [rad]."""
    return prev + math.remainder(wrapped - prev, 2 * math.pi)
