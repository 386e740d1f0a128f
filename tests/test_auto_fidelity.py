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
    # measured 1.6e-5 rad over the 1.2 s (5.2e-6 while full, the rest the reduced model's own
    # error after the hand-back), within the default theta_tol 1e-4 rad
    assert np.max(np.abs(th - th_ref)) <= 2.4e-5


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


def test_no_hand_back_that_the_next_step_undoes():
    """The soft scene (E = 1e8, gravity, released from its swing) at theta_tol 1e-5: the reduced
    model's expected error is close to the hand-over limit, so once the full model's steps are
    calm a hand-back the next step would undo must not happen (the round trip loses the field
    outside the modal basis: without the check, auto handed back and over again at 0.21 s and
    0.42 s, and ended 2.35e-5 rad from the converged θ, 4.1e-6 with it). First 0.3 s."""
    from fmu_pendulum.accuracy import Accuracy
    from pendulum_lab.scenes import FLEXIBLE
    sc = FLEXIBLE["soft"]
    auto = make_model("auto", PendulumParams(**sc.params), sc.theta0, sc.omega0,
                      accuracy=Accuracy(1e-5, sc.t_end))
    law = sc.law(auto.rigid)
    for k in range(30):
        auto.advance(law(auto.theta, auto.omega, k * H), H, 0.04)
    times = [t for t, old, new, _ in auto.events if (old, new) == ("full", "reduced")]
    undone = [t for t, old, new, _ in auto.events if (old, new) == ("reduced", "full")
              and any(abs(t - tb) < 0.5 * H for tb in times)]
    assert undone == []


RUBBER = PendulumParams(E=5e6, rho=1100.0, nu=0.45, maxh=0.06)   # released from π/2


@pytest.fixture(scope="module")
def rubber_hand_over():
    """The rubber-like body on the reduced model for 0.12 s, its state mapped on the full model
    (`handover.reduced_fields`), and the full model's run from the start."""
    from fmu_pendulum.auto.handover import reduced_fields
    red = make_model("reduced", RUBBER, math.pi / 2)
    for _ in range(12):
        red.advance(0.0, H, 0.04)
    full = make_model("full", RUBBER, math.pi / 2)
    st = red.get_state()
    u, v = reduced_fields(red)
    full.set_state(full.state_from_fields(st.t, st.theta, u, v, st.Mz_last, st.work))
    ref = make_model("full", RUBBER, math.pi / 2)
    for _ in range(12):
        ref.advance(0.0, H, 0.04)
    return red, full, ref


def test_hand_over_to_full_keeps_momentum_rate_and_modal_state(rubber_hand_over):
    from fmu_pendulum.auto.handover import reduced_state
    red, full, _ = rubber_hand_over
    assert full.angular_momentum() == pytest.approx(red.angular_momentum(), rel=1e-12)
    # the shortening field gives the mapped body the reduced inertia: the rate follows
    # (measured 8e-8 relative; 2.1e-4 on the body without it)
    assert abs(full.omega / red.omega - 1.0) < 1e-6
    fs, st = full.get_state(), red.get_state()
    back = reduced_state(red, fs.t, fs.theta, fs.u[: full.nV], fs.v[: full.nV],
                         full.angular_momentum(), fs.Mz_last, fs.work)
    # the inverse map gives the modal state back (measured 8e-8 and 3e-7 relative)
    assert np.linalg.norm(back.q - st.q) < 1e-6 * np.linalg.norm(st.q)
    assert np.linalg.norm(back.v - st.v) < 3e-6 * np.linalg.norm(st.v)


def test_hand_over_to_full_injects_no_theta_drift(rubber_hand_over):
    """The full model from the mapped state against the full model from the start, 0.12 s to
    0.3 s: the difference stays near that of the reduced run before the hand-over (measured
    1.4e-6 at it, 2.9e-6 at most after it; 1.7e-4 when the map kept the rate and not the
    inertia: the angular momentum was 2e-4 too large). Issue 23 asks theta_tol / 10 = 1e-5."""
    red, full, ref = rubber_hand_over
    start = abs(full.theta - ref.theta)
    worst = start
    for _ in range(18):
        full.advance(0.0, H, 0.04)
        ref.advance(0.0, H, 0.04)
        worst = max(worst, abs(full.theta - ref.theta))
    assert start < 3e-6 and worst < 6e-6
