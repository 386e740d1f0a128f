"""Fidelity auto in process: the initial choice, hand-overs both ways, replay across them.

Body: E = 1e8 Pa (first mode ≈ 20 Hz), gravity off, coarse mesh maxh 0.06. The run is driven by
0.1 N m for 0.3 s (19 % of the reduced model's validated range), then 0.6 N m for 0.2 s (110 %:
auto hands over to the full model before the step) and then left (calm: auto hands back once the
modal basis carries the elastic motion, 0.2 s later).
"""
import math

import numpy as np
import pytest

from fmu_pendulum import PendulumParams
from fmu_pendulum.auto.model import HAND_BACK
from fmu_pendulum.fidelity import make_model
from fmu_pendulum.state_codec import decode_state, encode_state

P = PendulumParams(E=1e8, maxh=0.06, gravity=False)
H = 0.01


N = 120


def torque(m, t):
    """0.1 N m for 0.3 s, 0.6 N m for 0.2 s, then nothing."""
    return 0.1 if t < 0.3 - 1e-9 else 0.6 if t < 0.5 - 1e-9 else 0.0


def run(m, n, record=None):
    out = []
    for k in range(n):
        if record is not None and k in record:
            record[k] = encode_state(m.get_state())
        m.advance(torque(m, k * H), H, 0.04)
        out.append((m.theta, m.omega, getattr(m, "active", "full")))
    return out


@pytest.fixture(scope="module")
def runs():
    auto = make_model("auto", P)
    record = {29: None, 100: None}
    traj = run(auto, N, record)
    full = make_model("full", P)
    ref = run(full, N)
    return auto, traj, ref, record


def test_hands_over_to_full_above_the_spin_limit_and_back_when_calm(runs):
    auto, traj, _, _ = runs
    kinds = [(old, new) for _, old, new, _ in auto.events]
    assert kinds[0] == ("", "reduced")
    assert ("reduced", "full") in kinds and ("full", "reduced") in kinds
    t_up = next(t for t, old, new, _ in auto.events if new == "full")
    t_back = next(t for t, old, new, _ in auto.events if new == "reduced" and old == "full")
    assert t_up == pytest.approx(0.3)             # the 0.6 N m step is beyond the range
    # back only after CALM_TIME within HAND_BACK of the range (and the energy check)
    assert 0.7 <= t_back < 0.9
    assert traj[-1][2] == "reduced"
    assert auto.models["reduced"].validity_margin() > 1 - HAND_BACK


def test_auto_follows_the_full_model(runs):
    _, traj, ref, _ = runs
    th = np.array([r[0] for r in traj])
    th_ref = np.array([r[0] for r in ref])
    # measured 3.95e-5 rad over the 1.2 s, within the default theta_tol 1e-4 rad (1.36e-5
    # before the full model's energy stopping rule: that full run was itself 3.7e-5 rad off a
    # Newton converged to 1e-12 m, the present one is 6e-7 rad off it)
    assert np.max(np.abs(th - th_ref)) <= 6e-5


@pytest.mark.parametrize("k", [29, 100])
def test_state_replays_bit_for_bit_across_hand_overs(runs, k):
    """From a serialized state just before the first hand-over (k = 29: the continuation
    crosses both hand-overs) and after the hand-back (100), in a NEW instance: the continuation
    is identical to the bit."""
    _, traj, _, record = runs
    fresh = make_model("auto", P)
    fresh.set_state(decode_state(record[k]))
    cont = []
    for j in range(k, N):
        fresh.advance(torque(fresh, j * H), H, 0.04)
        cont.append((fresh.theta, fresh.omega, fresh.active))
    assert cont == traj[k:]


def test_a_failed_step_keeps_state_and_events():
    auto = make_model("auto", P)
    before, n = encode_state(auto.get_state()), len(auto.events)
    with pytest.raises(Exception):
        auto.advance(1e300, H, 0.04)
    assert encode_state(auto.get_state()) == before and len(auto.events) == n


def test_rigid_is_chosen_without_gravity_under_a_small_torque_bound():
    stiff = PendulumParams(maxh=0.06, gravity=False)
    assert make_model("auto", stiff, Mz_max=1.0).active == "rigid"
    assert make_model("auto", stiff).active == "reduced"                     # no bound given
    assert make_model("auto", stiff.with_(gravity=True), Mz_max=1.0).active == "reduced"
    assert make_model("auto", P, Mz_max=1e3).active == "reduced"             # soft: elastic rotation
    very_soft = PendulumParams(E=1e7, maxh=0.06)
    assert make_model("auto", very_soft).active == "full"    # hanging at rest beyond the valid range
    with pytest.raises(ValueError, match="refuses the body"):
        make_model("auto", PendulumParams(E=1e3, maxh=0.06))   # sags by 95 times its length


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="theta_tol"):
        make_model("auto", P, theta_tol=0.0)
    with pytest.raises(ValueError, match="Mz_max"):
        make_model("auto", P, Mz_max=-1.0)
    assert math.isfinite(make_model("auto", P).modal.f1)
