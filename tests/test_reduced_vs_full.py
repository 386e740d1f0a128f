"""Reduced model against the full nonlinear FEM and the rigid ODE on the benchmark scenes.

Both models share one maxh=0.06 mesh: the comparison is model against model on identical
operators, which the mesh size does not change. Horizons are 0.5 s to keep the full runs short.
Measured (maxh 0.06, full with suzuki4, dt 0.01): max |θ_red − θ_full| 4.1e-8 (sine_gravity),
1.9e-7 (swing), 1.3e-9 (torque), 3.6e-8 rad (torque_gravity); max |ω_red − ω_full| 4.3e-7,
1.8e-6, 1.2e-8, 4.0e-7 rad/s; the reduced model's departure from the rigid ODE is 0.74 … 0.98 of
the full model's. Deterministic, so the bounds are 2x the measured value per scene, and the
lower ratio 0.5.
"""

THETA_BOUND = {"sine_gravity": 8e-8, "swing": 3.8e-7, "torque": 2.6e-9, "torque_gravity": 7.2e-8}
OMEGA_BOUND = {"sine_gravity": 8.6e-7, "swing": 3.7e-6, "torque": 2.4e-8, "torque_gravity": 8e-7}
import numpy as np
import pytest

from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions
from fmu_pendulum.reduced.model import ReducedPendulum
from pendulum_lab.scenes import BASIC, rigid_reference, run_scene

T_END = 0.5
DT = 0.01


@pytest.mark.parametrize("name", sorted(BASIC))
def test_reduced_agrees_with_full_and_rigid(name):
    sc = BASIC[name]
    p = PendulumParams(maxh=0.06, **sc.params)
    full = FullPendulum(p, sc.theta0, sc.omega0, SolverOptions(scheme="suzuki4"))
    red = ReducedPendulum(p, sc.theta0, sc.omega0, mesh=full.mesh)
    t, th_full, om_full = run_scene(full, sc, DT, T_END)
    _, th_red, om_red = run_scene(red, sc, DT, T_END)
    th_rig, _ = rigid_reference(full.rigid, sc, t)
    err = np.max(np.abs(th_red - th_full))
    corr_full = np.max(np.abs(th_full - th_rig))
    corr_red = np.max(np.abs(th_red - th_rig))
    print(f"{name}: |Δθ| {err:.3e}, |Δω| {np.max(np.abs(om_red - om_full)):.3e}, "
          f"corr_red / corr_full {corr_red / corr_full:.3f}")
    assert err <= 1e-5                       # issue: ≤ 1e-5 rad
    assert err <= THETA_BOUND[name]
    assert np.max(np.abs(om_red - om_full)) <= OMEGA_BOUND[name]
    # the reduced model departs from the rigid ODE by the elastic correction, not more
    assert corr_red <= corr_full + err
    assert corr_red >= 0.5 * corr_full
