"""The full model's nonlinear-solve settings: step compositions, Newton tolerances, options, and
the Anderson acceleration of its quasi-Newton iteration (fem.py uses them, README "Newton")."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .stepping import COMPOSITIONS, DTHETA_MAX
from .vibration import EXCITED_DT

# "auto": the cheaper composition that keeps θ within 1e-4 rad on the benchmark scenes for the
# step at hand (benchmarks/work_precision.py): Yoshida's 3 stages up to 0.015 s, Suzuki's 5
# above. A communication step below dt_max forces a small internal step, where Suzuki's
# accuracy is wasted.
AUTO_YOSHIDA_UP_TO = 0.015
# ... and only while the body turns by at most this much per internal step [rad]: Yoshida's
# error constant is ~25× Suzuki's, and on a spinning body it dominates. Steel under ±2 N m (ω
# up to 10.4 rad/s at dt 0.01) against the converged reference: Yoshida alone 1.9e-4 rad,
# this rule at 0.08 / 0.07 / 0.06 rad: 1.8e-4 / 1.0e-4 / 5.5e-5, Suzuki alone 7.8e-6. The
# steel swing from π/2 (ω up to 6.5 rad/s) goes from 3.3e-5 to 1.5e-6 at ~1.4× the cost.
AUTO_YOSHIDA_TURN = 0.06
# ... and the midpoint rule alone (one stage instead of three) where it is accurate enough: its
# error against Yoshida's over the step on the rigid proxy (rigid.midpoint_step), |δθ| + T |δω|
# with T = EM2_HORIZON, times the steps in T, within EM2_BUDGET [rad]. A held or slowly moving
# body meets it (the closed-loop holds at π/2: em2 on every step, θ 1.6e-8 rad off the
# converged solution as with Yoshida, at a third of the stages); a swing does not.
EM2_BUDGET = 1e-5
EM2_HORIZON = 1.0


def midpoint_suffices(rigid, theta: float, omega: float, Mz: float, dt: float) -> bool:
    """Whether the midpoint rule's error over the step dt [s] from (θ [rad], ω [rad/s]) under
    Mz [N m], estimated on the rigid proxy `rigid` (RigidProperties), is within EM2_BUDGET."""
    th2, w2 = rigid.midpoint_step(theta, omega, Mz, dt)
    th4, w4 = rigid.midpoint_step(theta, omega, Mz, dt, COMPOSITIONS["yoshida4"])
    local = abs(th2 - th4) + EM2_HORIZON * abs(w2 - w4)
    return local * EM2_HORIZON <= EM2_BUDGET * abs(dt)


# The predictor's elastic part (fem._predict): reflected about the last stage's mid-point where
# the cantilever estimate of the first elastic frequency times |dt| is at least this, the last
# stage's rate carried on below. For the midpoint rule a mode of frequency Ω turns by
# φ = 2 atan(Ω|dt|/2) per stage; reflection is the better guess for φ > π/2 (Ω|dt| > 2), and
# the estimate is 4-6x below the pinned body's Ω₁, so the reflection is taken only where
# Ω₁|dt| ≳ 8 (its error there ~16/(Ω₁ dt)² of the vibration). The steel default at 0.01 s
# (estimate 1,400 rad/s): the main job's PID loop 3.29 -> 2.03 Newton iterations per stage.
PREDICT_REFLECT = 2.0


# Newton tolerance: the displacement error left is a fixed fraction of the body's elastic
# deflection scale (it sets the energy balance and the stress accuracy), never below the floor
# (which holds for the steel default: 1e-10 m); TOL_REL from the flexible scenes' energy balance
# in the stress suite (benchmarks/results/stability.md)
TOL_REL = 5e-7
TOL_FLOOR = 1e-10
# ... and the energy error the iterate leaves, estimated as the update's squared tangent norm
# |rᵀA⁻¹r| [J], must be below TOL_ENERGY × m g₀ ℓ (g₀ = 9.81 m/s², so the scale exists without
# gravity too): the displacement rule alone lets the slender steel rods' balance reach 2e-5 of
# m g ℓ (stiff material, large beam deflection), the energy rule keeps it ≤ 1e-5 at +10–30 %
# iterations there and none on the steel default (benchmarks/results/stability_subset.md)
TOL_ENERGY = 1e-10
G_SCALE = 9.81
# Safeguards of a Newton iteration that goes wrong (a converging one never meets them, so the
# steel body's bits do not depend on them). A quasi-Newton update whose error estimate rᵀA⁻¹r
# exceeds DIVERGED times the least one of the stage (or is not finite) sends the iteration back
# to that best iterate and on in full Newton: on the slender rods the reference tangent can
# run away from a predictor millimetres off (an unresolved vibration), and full Newton from
# the wandered iterate then diverged too (slender_2mm_hold: 118 rejected steps per simulated
# second; slender_torque: one, at t = 0.77 s). 10 against 100: slender_torque's step at 0.77 s
# is rescued only by 10 (its estimate rose 83x), and the holds take 10-15 % fewer iterations.
# The stage then hands the next ones a tangent refreshed at its solution: without that the
# very soft body held at π/2 (sag ~0.1 m) went to full Newton on every stage (84 s per simulated
# second against 32 with it, 0.3 s measured; 46 before the safeguard, with 4 rejected steps).
# A full-Newton update is halved up to LINE_SEARCH_HALVINGS times until the residual norm
# decreases (else the least residual of those tried is taken): from far away a full step can
# invert the small elements at the hinge corners. Failing the stage when no cut decreases it
# instead stopped very_soft_torque at 0.78 s (without the line search: at 1.12 s).
DIVERGED = 10.0
LINE_SEARCH_HALVINGS = 6
SCHEMES = ("em2", "yoshida4", "suzuki4", "auto")


@dataclass
class SolverOptions:
    scheme: str = "auto"        # one of SCHEMES
    tol_u: float | None = None  # Newton stops when max |Δu| < tol_u [m]; None: TOL_REL times
                                # the body's static deflection (beam.py), at least TOL_FLOOR
    max_iter: int = 30          # iterations per attempt
    anderson: int = 5           # Anderson acceleration memory (0: plain quasi-Newton)
    refresh_after: int = 12     # not converged after this many iterations: refresh the tangent
                                # at the iterate (assembly + factorization ≈ 10 iterations)
    full_after: int = 20        # still not converged: full Newton with the exact tangent
    max_halvings: int = 6       # a failing step is split into at most 2**max_halvings sub-steps
    dtheta_max: float = DTHETA_MAX  # largest rotation per internal step of advance() [rad]
    excited_dt: float | None = EXCITED_DT  # internal step [s] of advance() while the first mode
                                # vibrates on a spinning body (vibration.py); None: rule off
    compile: bool = True        # compile the coefficient-function trees (Compile())
    realcompile: bool = False   # compile them to machine code (needs ngscxx, costs seconds once)


class AndersonHistory:
    """Anderson acceleration (type II, Walker & Ni 2011) of the quasi-Newton fixed-point map
    g(u) = u − A⁻¹ r(u): after each update u_k → g(u_k) the iterate is replaced by the
    combination of the last `memory` + 1 updates whose residual f = g(u) − u is least in the
    2-norm. For a linear problem this is GMRES preconditioned by the factorized tangent A, so
    the few directions where the reference tangent is wrong on a deforming body (the bending
    rod, the hinge) are eliminated in a few iterations instead of contracting at the chord
    method's rate (0.3–0.6 measured on the soft body under torque)."""

    def __init__(self, memory: int):
        self.memory = memory
        self.clear()

    def clear(self):
        self.u, self.f = [], []

    def accelerate(self, u_k: np.ndarray, g_k: np.ndarray):
        """g_k = g(u_k) is in place; overwrite it with the accelerated iterate."""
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
