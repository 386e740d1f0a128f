"""The full model's Newton iteration of one stage: quasi-Newton with the co-rotated tangent,
Anderson acceleration, and the safeguards of an iteration that goes wrong.

Each iteration is one vectorized residual (`elastic`), one back-substitution with the tangent
of `tangent.CorotatedTangent` rotated to the current angle (Q_mid A Q_n+1ᵀ) and two vector
rotations, accelerated by Anderson mixing of the last updates (`AndersonHistory`). An iteration
not converged after `refresh_after` iterations refreshes the tangent at the iterate, after
`full_after` it switches to full Newton (the exact tangent, `tangent.ExactTangent`); one that
runs away (DIVERGED) goes back to its best iterate and on in full Newton, whose updates are cut
back until the residual decreases (LINE_SEARCH_HALVINGS). `NewtonIteration` is the part of
`model.FullPendulum` that runs it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..body.corotation import rotate_by, rotate_exactly, rotate_with_pair, unwrap
from ..errors import StepFailure

# Newton tolerance: the displacement error left is a fixed fraction of the body's elastic
# deflection scale (it sets the energy balance and the stress accuracy), never below the floor
# (which holds for the steel default: 1e-10 m); TOL_REL from the flexible scenes' energy balance
# in the stress suite (benchmarks/results/stability.md).
TOL_REL = 5e-7
TOL_FLOOR = 1e-10
# ... and the energy error the iterate leaves, estimated as the update's squared tangent norm
# |rᵀA⁻¹r| [J], must be below TOL_ENERGY × m g₀ ℓ (g₀ = params.G_EARTH, so the scale exists
# without gravity too): the displacement rule alone lets the slender steel rods' energy balance
# drift by 2e-5 of m g ℓ (benchmarks/results/stability_subset.md).
TOL_ENERGY = 1e-10
# ... and on a damped body 1000 times less: the balance E + D − W of the stress suite's damped
# cases (benchmarks/results/stability.md) takes the energy the iterates leave once per stage,
# 1e-6 to 6e-6 of m g ℓ over 1 s at TOL_ENERGY, 3e-8 to 4.2e-7 at this, for about 30 % more
# Newton iterations (the soft and the 2 mm rod released: 2.4 to 3.2 and 2.1 to 2.8 per stage).
TOL_ENERGY_DAMPED = 1e-13
# Safeguards of an iteration that goes wrong (a converging one never meets them). A quasi-Newton
# update whose error estimate rᵀA⁻¹r exceeds DIVERGED times the least one of the stage (or is not
# finite) sends the iteration back to that best iterate and on in full Newton: on the slender
# rods the reference tangent can run away from a predictor millimetres off (an unresolved
# vibration). The stage then hands the next ones a tangent refreshed at its solution. A
# full-Newton update is halved up to LINE_SEARCH_HALVINGS times until the residual norm
# decreases (else the least residual of those tried is taken): from far away a full step can
# invert the small elements at the hinge corners.
DIVERGED = 10.0
LINE_SEARCH_HALVINGS = 6
# Bounded work: a communication step of n internal steps may spend at most
# WORK_BASE + WORK_PER_STEP · n units of Newton work, counted deterministically (a quasi-Newton
# iteration or a line-search residual 1, a tangent factorization 10, a full-Newton iteration with
# its assembly and sparse LU FULL_NEWTON_COST; measured at ~5,000 dofs: 2-4 ms, ~30 ms and
# 40-100 ms). Converging steps use a few percent of it (the flexible scenes: 2-15 iterations per
# stage, at most 5 stages per internal step); a step that cannot converge is refused once it has
# spent it, instead of halving on for minutes (a body that folds under its load).
WORK_BASE = 300
WORK_PER_STEP = 100
FULL_NEWTON_COST = 20
FACTORIZATION_COST = 10


class NewtonFailure(StepFailure):
    """The nonlinear solve of a step did not converge, even after step halving."""
    kind = "Newton failure"


class WorkBudgetExceeded(NewtonFailure):
    """The communication step spent its Newton work budget (WORK_BASE, WORK_PER_STEP) without
    converging; it is not retried in smaller steps."""
    kind = "Newton failure (work budget)"


class WorkBudget:
    """The Newton work a communication step may still spend (module constants).

    Parameters
    ----------
    steps : int
        The internal steps of the communication step.
    """

    def __init__(self, steps: int):
        self.limit = WORK_BASE + WORK_PER_STEP * int(steps)
        self.spent = 0

    def charge(self, units: int):
        """Spend `units`; WorkBudgetExceeded once the limit is passed."""
        self.spent += units
        if self.spent > self.limit:
            raise WorkBudgetExceeded(
                f"Newton did not converge within the work budget of the communication step "
                f"({self.limit} units: {WORK_BASE} + {WORK_PER_STEP} per internal step; a "
                f"quasi-Newton iteration is 1, a full-Newton one {FULL_NEWTON_COST}): the body "
                f"cannot follow the load at this step")


class AndersonHistory:
    """Anderson acceleration (type II, Walker & Ni 2011) of the quasi-Newton fixed-point map.

    For g(u) = u − A⁻¹ r(u): after each update u_k → g(u_k) the iterate is replaced by the
    combination of the last `memory` + 1 updates whose residual f = g(u) − u is least in the
    2-norm. For a linear problem this is GMRES preconditioned by the factorized tangent A, so
    the few directions where the reference tangent is wrong on a deforming body (the bending
    rod, the hinge) are eliminated in a few iterations instead of contracting at the chord
    method's rate.

    Parameters
    ----------
    memory : int
        Number of past updates combined (0: no acceleration).
    """

    def __init__(self, memory: int):
        self.memory = memory
        self.clear()

    def clear(self):
        """Forget the past updates."""
        self.u, self.f = [], []

    def accelerate(self, u_k: np.ndarray, g_k: np.ndarray):
        """Overwrite g_k = g(u_k) (in place) with the accelerated iterate."""
        if self.memory <= 0:
            return
        f_k = g_k - u_k
        self.u.append(u_k)
        self.f.append(f_k)
        if len(self.u) > self.memory + 1:
            self.u.pop(0)
            self.f.pop(0)
        if len(self.u) < 2:
            return
        dF = np.diff(np.array(self.f), axis=0).T   # (n, m)
        dU = np.diff(np.array(self.u), axis=0).T
        gamma = np.linalg.lstsq(dF, f_k, rcond=1e-12)[0]
        g_k[:] = u_k + f_k - (dU + dF) @ gamma


@dataclass
class StageIteration:
    """What one stage's Newton iteration carries from one iteration to the next."""
    c: float                  # inertia factor 2/dt² [1/s²]
    Mv: np.ndarray            # M (u_n + dt v_n) [kg m]
    f_const: np.ndarray       # loads that do not depend on u [N]
    torque_on: bool           # the follower traction is on
    history: AndersonHistory
    full: bool = False        # full Newton (exact tangent)
    last: float = math.inf    # the last update's max-norm [m]
    err: float = math.nan     # this update's max-norm [m]
    best_energy: float = math.inf  # the least quasi-Newton error estimate and its iterate
    best_u: np.ndarray | None = None
    residual: tuple | None = None  # (geo_rot, xMx) when the line search left it at the iterate
    restarted: bool = False   # the iteration ran away and went on in full Newton


class NewtonIteration:
    """The Newton iteration of a stage, as part of `model.FullPendulum` (which provides the
    residual, the tangents, the iterate `_u` and the state)."""

    def _newton(self, st, Mz: float, dt: float) -> float:
        """Solve the stage for self._u; returns the geometric stiffness along the rotation."""
        nV = self.nV
        s = StageIteration(2.0 / dt ** 2, self._M @ (self._u_old[:nV] + dt * st.v[:nV]),
                           self._constant_loads(Mz), self.p.follower and Mz != 0.0,
                           AndersonHistory(self.opt.anderson))
        for it in range(1, self.opt.max_iter + 1):
            geo_rot = self._newton_iteration(s, it, st, dt)
            if geo_rot is not None:
                return geo_rot
        raise NewtonFailure(f"Newton did not converge in {self.opt.max_iter} iterations "
                            f"(|du| = {s.err:.3e} m)")

    def _newton_iteration(self, s: StageIteration, it: int, st, dt: float):
        """One update of the iterate; the geometric rotation stiffness once converged, else
        None."""
        if s.residual is None:
            s.residual = self._residual(s.c, s.Mv, s.f_const, s.torque_on)
        geo_rot, xMx = s.residual
        s.residual = None
        if s.full:
            dun, sigma = self._full_newton_update(s.c), 1.0
            energy = abs(float(self._tmp.FV().NumPy() @ dun))
        else:
            dun, sigma, energy = self._quasi_newton_update(st, dt, s.c * xMx)
        self.stats["newton_iterations"] += 1
        self.budget.charge(FULL_NEWTON_COST if s.full else 1)
        if self._runs_away(s, dun, energy):
            return None
        if not np.all(np.isfinite(dun)):
            raise NewtonFailure("non-finite Newton update")
        if not s.full and energy < s.best_energy:
            s.best_energy, s.best_u = energy, self._u.copy()
        err = s.err = float(np.max(np.abs(dun[:self.nV])))
        before = None if s.full else self._u.copy()
        if s.full and err >= self.tol_u:
            s.residual = self._line_search(dun, s.c, s.Mv, s.f_const, s.torque_on)
        else:
            self._apply_update(self._u, dun, sigma)
        if self._act_on(self._convergence(it, err, s.last, s.full, energy), s, before):
            return geo_rot
        s.last = err
        return None

    def _runs_away(self, s: StageIteration, dun: np.ndarray, energy: float) -> bool:
        """A quasi-Newton update that runs away sends the iteration back to its best iterate
        and on in full Newton (module docstring); True when it did."""
        if s.full or s.best_u is None or (energy < DIVERGED * s.best_energy
                                          and np.all(np.isfinite(dun))):
            return False
        self._u[:] = s.best_u
        s.full, s.last, s.restarted = True, math.inf, True
        self.stats["full_newton_steps"] += 1
        self.stats["newton_restarts"] += 1
        return True

    def _act_on(self, verdict: str, s: StageIteration, before) -> bool:
        """Carry out the verdict of `_convergence`; True when the stage has converged."""
        if verdict == "converged":
            if s.restarted:  # the reference tangent ran away: the next stages get one here
                self._refresh_tangent()
            return True
        if verdict == "refresh":  # the deformation has moved away from the tangent's
            self._refresh_tangent()
            s.history.clear()
        elif verdict == "full":
            s.full = True
            self.stats["full_newton_steps"] += 1
        elif before is not None:
            s.history.accelerate(before, self._u)
        return False

    def _refresh_tangent(self):
        """The quasi-Newton tangent from now on is built at the iterate's co-rotated
        deformation."""
        self._u_tan = rotate_by(self._X + self._u[:self.nV], -self._proxy_angle(self._u)) \
            - self._X
        self.stats["tangent_refreshes"] += 1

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
            self.budget.charge(1)
            r = float(np.linalg.norm(self._tmp.FV().NumPy()))
            if math.isfinite(r) and r <= (1.0 - 1e-4 * lam) * r0:
                return out
            if r < best[0]:
                best = (r, lam)
            lam *= 0.5
            self.stats["line_search_cuts"] += 1
        self._u[:] = start
        if best[1] is None:
            raise NewtonFailure(f"every full-Newton trial step inverts an element (residual "
                                f"norm {r0:.3e} N)")
        self._apply_update(self._u, best[1] * dun)
        return self._residual(c, Mv, f_const, torque_on)

    def _full_newton_update(self, c: float) -> np.ndarray:
        """Newton update with the exact tangent at the iterate (assembled and factorized)."""
        self.stats["factorizations"] += 1
        return self.exact.solve(c, self.gf.vec, self._tmp, self.elastic.rate)

    def _quasi_newton_update(self, st, dt: float, inertia: float):
        """Update with the rotated tangent Q_mid A Q_n+1ᵀ (stress pushed forward with F_mid,
        strain at F_n+1, the hinge rows the other way round) and the rotation scale σ: the ratio
        of the rotated tangent's slope along the rotation to the true one."""
        n_fact = self.tangent.factorizations
        inv, geo_tan = self.tangent.inverse(dt, self._u_tan)
        self.stats["factorizations"] += self.tangent.factorizations - n_fact
        self.budget.charge(FACTORIZATION_COST * (self.tangent.factorizations - n_fact))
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

    def _apply_update(self, u, du, sigma=1.0):
        """u ← u − du with the rigid rotation of −du scaled by σ and applied exactly."""
        nV = self.nV
        u[:nV] = rotate_exactly(self._X + u[:nV], -du[:nV], self._M, sigma) - self._X
        u[nV:] -= du[nV:]
