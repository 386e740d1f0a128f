"""Issue 2, acceptance 5 (second part) and determinism: bad input is refused without side effects;
the same inputs give the same outputs bit for bit."""
import math

import numpy as np
import pytest

from fmu_pendulum import FullPendulum, NewtonFailure, PendulumParams, SolverOptions
from fmu_pendulum.state_codec import encode_state

from fem_helpers import COARSE


@pytest.fixture(scope="module")
def model():
    m = FullPendulum(PendulumParams(maxh=COARSE), theta0=0.3)
    m.step(0.5, 0.01)
    return m


def _same(a, b):
    """The whole states are equal, every field bit for bit (their serialized form)."""
    return encode_state(a) == encode_state(b)


@pytest.mark.parametrize("Mz, dt", [(math.nan, 0.01), (math.inf, 0.01), (-math.inf, 0.01),
                                    (0.1, 0.0), (0.1, -0.01), (0.1, math.nan), (0.1, math.inf),
                                    ("abc", 0.01), (None, 0.01)])
def test_bad_step_input_raises_and_keeps_state(model, Mz, dt):
    before = model.get_state()
    with pytest.raises(ValueError, match="must be"):
        model.step(Mz, dt)
    with pytest.raises(ValueError):
        model.advance(Mz, dt, 0.01)
    assert _same(before, model.get_state())


@pytest.mark.parametrize("dt_max", [0.0, -1.0, math.nan, math.inf])
def test_bad_internal_step_raises(model, dt_max):
    before = model.get_state()
    with pytest.raises(ValueError, match="dt_max"):
        model.advance(0.1, 0.01, dt_max)
    assert _same(before, model.get_state())


def test_newton_failure_keeps_state_and_model_goes_on():
    m = FullPendulum(PendulumParams(maxh=COARSE), theta0=1.0,
                    options=SolverOptions(max_iter=1, max_halvings=0))
    before = m.get_state()
    with pytest.raises(NewtonFailure):
        m.step(0.0, 0.01)
    assert _same(before, m.get_state())
    m.opt.max_iter, m.opt.max_halvings = 25, 6
    m.step(0.0, 0.01)
    assert m.t == pytest.approx(0.01) and m.theta < 1.0


def test_rejected_steps_are_retried_smaller():
    # too few iterations for a big step: the halving mechanism must rescue it
    m = FullPendulum(PendulumParams(maxh=COARSE), theta0=1.0,
                    options=SolverOptions(scheme="yoshida4", max_iter=3))
    m.step(0.0, 0.05)
    assert m.stats["rejections"] >= 1
    ref = FullPendulum(PendulumParams(maxh=COARSE), theta0=1.0,
                      options=SolverOptions(scheme="yoshida4"))
    ref.step(0.0, 0.05)
    print(f"rejections {m.stats['rejections']}, |Δθ| {abs(m.theta - ref.theta):.3e}")
    # both accurate; sub-stepping is more so. Measured 1.1e-6 rad, bound 2x (was 1e-4)
    assert abs(m.theta - ref.theta) < 2.2e-6


@pytest.mark.parametrize("bad", [dict(maxh=0.0), dict(maxh=-0.1), dict(order=0), dict(order=1.5),
                                 dict(nu=0.5), dict(nu=-1.0), dict(E=0.0), dict(rho=math.nan),
                                 dict(thickness=-1e-3), dict(r_hole=0.07), dict(g=-9.81)])
def test_invalid_parameters_are_named(bad):
    name = next(iter(bad))
    with pytest.raises(ValueError, match=name if name != "r_hole" else "r_hole < r_head"):
        PendulumParams(**bad).validate()


def test_invalid_initial_state_and_scheme():
    with pytest.raises(ValueError, match="theta0"):
        FullPendulum(PendulumParams(maxh=COARSE), theta0=math.nan)
    with pytest.raises(ValueError, match="scheme"):
        FullPendulum(PendulumParams(maxh=COARSE), options=SolverOptions(scheme="rk4"))


def _run(m, torques):
    out = []
    for Mz in torques:
        m.advance(Mz, 0.02, 0.01)
        out.append((m.theta, m.omega))
    return out


def test_bitwise_determinism_and_replay():
    torques = [0.3, -0.2, 1.0, 0.0, 0.7]
    a = _run(FullPendulum(PendulumParams(maxh=COARSE), theta0=0.5), torques)
    m = FullPendulum(PendulumParams(maxh=COARSE), theta0=0.5)
    assert _run(m, torques) == a  # exact equality of floats
    m.reset()
    m.advance(torques[0], 0.02, 0.01)
    saved = m.get_state()
    first = _run(m, torques[1:])
    m.set_state(saved)
    assert _run(m, torques[1:]) == first == a[1:]
