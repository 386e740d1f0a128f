"""Reduced model against the full nonlinear FEM and the rigid ODE on the benchmark scenes.

Both models share one maxh=0.06 mesh: the comparison is model against model on identical
operators, which the mesh size does not change (benchmarks/reduced_vs_full.py repeats it on the
default mesh). Horizons are 0.5 s to keep the full runs short. Measured (maxh 0.06, full with
suzuki4): |θ_red − θ_full| ≤ 3.3e-7 rad at dt 0.01, of which 3.3e-7 is the full model's own
time error (its dt 0.01 vs 0.005 difference); the elastic correction θ_full − θ_rigid is
1.5e-7 … 1.3e-6 rad and the reduced model reproduces it.
"""
import numpy as np
import pytest

from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions
from fmu_pendulum.reduced import ReducedPendulum
from pendulum_lab.scenes import SCENES, rigid_reference, run_scene

T_END = 0.5
DT = 0.01


@pytest.mark.parametrize("name", sorted(SCENES))
def test_reduced_agrees_with_full_and_rigid(name):
    sc = SCENES[name]
    p = PendulumParams(maxh=0.06, gravity=sc.gravity, follower=sc.follower)
    full = FullPendulum(p, sc.theta0, sc.omega0, SolverOptions(scheme="suzuki4"))
    red = ReducedPendulum(p, sc.theta0, sc.omega0, mesh=full.mesh)
    t, th_full, om_full = run_scene(full, sc, DT, T_END)
    _, th_red, om_red = run_scene(red, sc, DT, T_END)
    th_rig, _ = rigid_reference(full.rigid, sc, t)
    err = np.max(np.abs(th_red - th_full))
    corr_full = np.max(np.abs(th_full - th_rig))
    corr_red = np.max(np.abs(th_red - th_rig))
    assert err <= 1e-6                       # issue: ≤ 1e-5 rad
    assert np.max(np.abs(om_red - om_full)) <= 1e-5
    # the reduced model departs from the rigid ODE by the elastic correction, not more
    assert corr_red <= corr_full + err
    assert corr_red >= 0.3 * corr_full
