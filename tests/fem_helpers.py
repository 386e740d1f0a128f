"""Shared helpers for the core-model tests.

COARSE is the mesh most core tests use: maxh 0.06 (1884 dofs instead of 4900). Measured: m, I and
ℓ differ from the default mesh by < 3e-6 relative, and the θ errors against the rigid ODE of the
swing and torque scenes agree with the default mesh's to three digits at every dt tried
(0.005…0.04), because they are time-discretization errors; the rigid reference is always built
from the same mesh's m, I, ℓ.
"""
import numpy as np

from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions
from pendulum_lab.scenes import BASIC, rigid_reference, run_scene

COARSE = 0.06


def scene_error(scene_name, dt, scheme="yoshida4", maxh=COARSE, t_end=None):
    """max |θ − θ_rigid| and max |ω − ω_rigid| over the scene, plus the model."""
    sc = BASIC[scene_name]
    m = FullPendulum(PendulumParams(**sc.params, maxh=maxh),
                    theta0=sc.theta0, omega0=sc.omega0, options=SolverOptions(scheme=scheme))
    t, th, om = run_scene(m, sc, dt, t_end)
    thr, omr = rigid_reference(m.rigid, sc, t)
    return float(np.max(np.abs(th - thr))), float(np.max(np.abs(om - omr))), m
