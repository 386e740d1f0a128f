"""Error estimates and the step rule that keeps θ within theta_tol (`fmu_pendulum.accuracy`,
`fmu_pendulum.full.accuracy`).

The steel swing on the coarse mesh (maxh 0.06), released from 1 rad, 0.5 s at H = 0.01, against
the same mesh at 0.00125 s steps (suzuki4, converged in time to ~1e-9 rad). Measured at the
bounds' writing: the full model's error_estimate is 1.2–2.3 times its true time error on the
steel scenes (benchmarks/results/error_control.md has the table), the step rule keeps the true
error within the requested theta_tol, and a tolerance the model cannot keep is refused.
"""
import math

import numpy as np
import pytest

from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions, StepFailure
from fmu_pendulum.accuracy import (DEFAULT_HORIZON, Accuracy, EstimateExceeded,
                                   from_experiment)
from fmu_pendulum.fidelity import make_model
from fmu_pendulum.state_codec import encode_state

STEEL = PendulumParams(maxh=0.06)
H, T_END = 0.01, 0.5


def test_the_fmi_tolerance_maps_to_theta_tol_and_the_parameter_wins():
    assert from_experiment(1e-4, False, 1e-6, 0.0, 2.0) == Accuracy(1e-6, 2.0)
    assert from_experiment(1e-4, True, 1e-6, 0.0, 2.0) == Accuracy(1e-4, 2.0)
    assert from_experiment(3e-5, False, None, 1.0, None) == Accuracy(3e-5, DEFAULT_HORIZON)
    with pytest.raises(ValueError, match="theta_tol must be finite and > 0"):
        Accuracy(0.0, 1.0)


def swing(tol=None, scheme="auto", dt_max=0.04):
    acc = Accuracy(tol, T_END) if tol else Accuracy(1.0, T_END)
    m = FullPendulum(STEEL, 1.0, options=SolverOptions(scheme=scheme), accuracy=acc)
    th = [m.theta]
    for _ in range(int(round(T_END / H))):
        m.advance(0.0, H, dt_max)
        th.append(m.theta)
    return m, np.array(th)


@pytest.fixture(scope="module")
def reference():
    return swing(scheme="suzuki4", dt_max=0.00125)[1]


@pytest.mark.parametrize("tol", [1e-4, 1e-5, 1e-6])
def test_the_full_model_keeps_theta_tol_and_its_estimate_bounds_its_error(reference, tol):
    m, th = swing(tol)
    true = np.max(np.abs(th - reference))
    print(f"theta_tol {tol:g}: true {true:.2e}, estimate {m.error_estimate:.2e}, stages "
          f"{m.stats['stages']}, refinements {m.stats['accuracy_refinements']}")
    assert true <= tol
    assert true <= m.error_estimate <= 10 * max(true, 1e-9)


def test_a_tighter_theta_tol_takes_more_steps(reference):
    loose, _ = swing(1e-4)
    tight, _ = swing(1e-6)
    assert tight.stats["stages"] > loose.stats["stages"]
    assert tight.stats["accuracy_refinements"] > 0


def test_a_tolerance_the_model_cannot_keep_is_refused_with_the_reason():
    """At initialization: 1e-12 rad needs a mesh whose mass properties are that exact, beyond
    max_dofs: refused, naming both. During the run: on a mesh given (no choice), 1e-7 rad is
    left by the space term once the body has turned: the step is refused with the reason, the
    state as before."""
    with pytest.raises(ValueError, match="needs a mesh finer than .* more than max_dofs"):
        FullPendulum(STEEL, 1.0, accuracy=Accuracy(1e-12, T_END))
    m = FullPendulum(STEEL, 1.0, accuracy=Accuracy(1e-7, T_END),
                     mesh=FullPendulum(STEEL).mesh)
    with pytest.raises(EstimateExceeded, match="beyond theta_tol = 1e-07 rad") as err:
        for _ in range(20):
            before = encode_state(m.get_state())
            m.advance(0.0, H, 0.04)
    assert encode_state(m.get_state()) == before, err.value


def test_every_fidelity_reports_an_estimate_that_grows_with_the_run():
    for fid in ("rigid", "reduced", "full", "auto"):
        m = make_model(fid, STEEL, 0.0, 0.0, theta_tol=1e-3)
        values = [m.error_estimate]
        for _ in range(5):
            m.advance(0.5, H, 0.04)
            values.append(m.error_estimate)
        assert all(math.isfinite(v) and v >= 0 for v in values), (fid, values)
        assert values[-1] >= values[0], (fid, values)
        assert values[-1] > 0.0, (fid, values)


def test_auto_leaves_the_reduced_model_sooner_at_a_tighter_theta_tol():
    """The soft body (gravity off) under a steady 0.2 N m: the reduced model's estimate grows
    with its deflection ratio (measured 1.8e-5 rad over 1 s), so at 1e-4 auto keeps it for the
    second, and at 1e-5 hands over to the full model from the first step."""
    p = PendulumParams(E=1e8, maxh=0.06, gravity=False)

    def hand_over_time(tol):
        m = make_model("auto", p, accuracy=Accuracy(tol, 1.0))
        for _ in range(100):
            m.advance(0.2, H, 0.04)
            if m.active == "full":
                return m.t
        return math.inf
    assert hand_over_time(1e-4) == math.inf
    assert hand_over_time(1e-5) < 0.05
