"""Fidelity auto through fmpy in a fresh process: a run that must hand over (issue 11).

The soft body (E = 1e7 Pa, first mode 6.5 Hz, gravity off, maxh 0.06) is spun up by 0.5 N m;
at 0.58 s its rate passes 0.8 of the reduced model's spin limit and auto hands over to the full
model. Compared with a full-only run, and replayed bit for bit from states serialized just
before and just after the switch.
"""
import pytest

from fmu_helpers import run_driver

SWITCH = 58            # the step at whose start auto hands over (t = 0.58 s)


@pytest.fixture(scope="module")
def res(fmu_path):
    return run_driver(fmu_path, "fmu_auto.hand_over", snapshots=[SWITCH - 1, SWITCH + 1],
                      timeout=300)


def test_the_active_fidelity_output_and_the_info_log_show_the_hand_over(res):
    active = [row[3] for row in res["traj"]]
    assert active[:SWITCH] == [1] * SWITCH and active[SWITCH:] == [2] * (len(active) - SWITCH)
    msgs = [m for m in res["log"] if m.startswith("fidelity auto:")]
    assert msgs[0] == "fidelity auto: reduced at t = 0 s: the reduced model accepts the body"
    assert msgs[1].startswith("fidelity auto: reduced -> full at t = 0.58 s: peak spin rate")


def test_auto_follows_the_full_only_run(res):
    err = max(abs(a[0] - b[0]) for a, b in zip(res["traj"], res["ref"]))
    # measured 1.28e-2 rad: the reduced model's error on this very soft, torque-driven body
    # (tests/test_auto_fidelity.py), which the full model carries on after the hand-over
    assert err <= 1.5e-2


@pytest.mark.parametrize("k", [SWITCH - 1, SWITCH + 1])
def test_serialized_state_replays_bit_for_bit_across_the_switch(res, k):
    assert res["replays"][str(k)] == res["traj"][k:]
