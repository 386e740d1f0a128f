"""Fidelity auto through fmpy in a fresh process: a run that must hand over (issue 11).

The soft body (E = 1e8 Pa, first mode 20 Hz, gravity off, maxh 0.06) is driven by 0.1 N m for
0.3 s (reduced), then by 0.6 N m, beyond the reduced model's validated range: auto hands over to
the full model at 0.3 s. Compared with a full-only run, and replayed bit for bit from states
serialized just before and just after the switch.
"""
import pytest

SWITCH = 30            # the step at whose start auto hands over (t = 0.3 s)
hand_over = pytest.mark.fmu_check("fmu_auto.hand_over", group="auto",
                                  snapshots=[SWITCH - 1, SWITCH + 1], timeout=300)


@pytest.fixture
def res(fmu_check):
    return fmu_check


@hand_over
def test_the_active_fidelity_output_and_the_info_log_show_the_hand_over(res):
    active = [row[3] for row in res["traj"]]
    assert active[:SWITCH] == [1] * SWITCH and active[SWITCH:] == [2] * (len(active) - SWITCH)
    msgs = [m for m in res["log"] if m.startswith("fidelity auto:")]
    assert msgs[0] == "fidelity auto: reduced at t = 0 s: the reduced model accepts the body"
    assert msgs[1].startswith("fidelity auto: reduced -> full at t = 0.3 s: the step")


@hand_over
def test_auto_follows_the_full_only_run(res):
    err = max(abs(a[0] - b[0]) for a, b in zip(res["traj"], res["ref"]))
    # measured 1.0e-5 rad (the reduced model's error before the switch, carried on): within
    # the default theta_tol 1e-4 rad
    assert err <= 3e-5


@hand_over
@pytest.mark.parametrize("k", [SWITCH - 1, SWITCH + 1])
def test_serialized_state_replays_bit_for_bit_across_the_switch(res, k):
    assert res["replays"][str(k)] == res["outputs"][k:]  # every output
