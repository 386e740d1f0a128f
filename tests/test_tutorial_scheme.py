"""The tutorial baseline reproduces the tutorial's documented half-step lag; our scheme does not.

Scene: constant torque 0.2 N m, gravity off, from rest, 1 s. Newmark started from zero
acceleration has a velocity error of α·dt/2 from the first step on, so θ lags the rigid ODE by
α·dt/2·t (issue 2: 2.3e-2 rad after 1 s at dt 0.01). The lag is a time-discretization artefact,
independent of the mesh, and the rigid reference is integrated from the same mesh, so the coarse
mesh maxh=0.06 (1884 dofs, ~30 ms per tutorial step) is enough; on it the measured lag is
2.33e-2 rad against the predicted 2.26e-2 (3 %), the dt=0.02 lag is 2.0× the dt=0.01 one, and
FullPendulum (em2, dt=0.01) stays at 1.9e-4 rad. Measured: lag −2.325e-2 against
−2.261e-2 predicted (2.8 %; bound 5 %, was 10 %), ratio 2.052 (bound 1.9 … 2.1, was 1.8 … 2.2),
em2 1.93e-4 rad (bound 3.5e-4, 1.8x).
"""
import numpy as np
import pytest

from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions
from pendulum_lab.scenes import BASIC, rigid_reference, run_scene
from pendulum_lab.tutorial_scheme import TutorialPendulum

SCENE = BASIC["torque"]
P = PendulumParams(maxh=0.06, **SCENE.params)


@pytest.fixture(scope="module")
def tutorial():
    return TutorialPendulum(P)


def _final_error(model, dt):
    model.reset()
    t, th, om = run_scene(model, SCENE, dt)
    thr, _ = rigid_reference(model.rigid, SCENE, t)
    return th[-1] - thr[-1], np.max(np.abs(th - thr))


def test_tutorial_lags_by_half_step_acceleration(tutorial):
    dt = 0.01
    alpha = 0.2 / tutorial.rigid.inertia
    predicted = -alpha * dt / 2 * SCENE.t_end   # ≈ -2.3e-2 rad
    err_end, _ = _final_error(tutorial, dt)
    print(f"lag {err_end:.4e}, predicted {predicted:.4e}")
    assert err_end == pytest.approx(predicted, rel=0.05)
    assert tutorial.stats["newton_failures"] == 0
    # first order in dt: doubling the step doubles the lag
    err_coarse, _ = _final_error(tutorial, 2 * dt)
    assert 1.9 < err_coarse / err_end < 2.1


def test_our_scheme_has_no_lag():
    model = FullPendulum(P, options=SolverOptions(scheme="em2"))
    _, err_max = _final_error(model, 0.01)
    assert err_max < 1e-3  # 20x below the tutorial's lag
    assert err_max < 3.5e-4  # measured 1.93e-4


def test_tutorial_postprocessing_flag_reproduces_stress_history():
    m = TutorialPendulum(P, tutorial_postprocessing=True)
    m.step(0.2, 0.01)
    m.step(0.2, 0.01)
    assert len(m.u_history.vecs) == 2 and len(m.vm_history.vecs) == 2
    assert np.max(m.gf_vm.vec.FV().NumPy()) > 0.0  # the torque stresses the rod


def test_bad_input_raises(tutorial):
    with pytest.raises(ValueError):
        tutorial.step(float("nan"), 0.01)
    with pytest.raises(ValueError):
        tutorial.step(0.1, 0.0)
