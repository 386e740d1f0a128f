"""FMU state: rollback, serialization into a new instance and a new process, for each fidelity.

The state holds the whole integrator state (FEM displacement, velocity, multipliers, proxy
angle, last torque, work), the FMU time and input and the parameters, so continuations must be
bit-identical, not merely close.
"""
import pytest

from fmu_helpers import FIDELITIES, run_driver

# the replay after each snapshot (varying torque, irregular steps): drivers/fmu_state.REPLAY


@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_rollback_replays_bit_identically(fmu_path, fidelity):
    res = run_driver(fmu_path, "fmu_state.rollback", fidelity=fidelity)
    assert res["errors"] == []
    assert res["again"][0] == res["first"] and res["again"][1] == res["first"]
    assert res["first"][0] != res["first"][1]  # the replay does move the pendulum


def test_rollback_also_restores_the_input_and_time(fmu_path):
    res = run_driver(fmu_path, "fmu_state.rollback_input_and_time")
    assert res["Mz"] == 0.1 and res["old_time"] == 0 and res["new_time"] == 2


@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_serialized_state_continues_identically_in_a_new_instance_and_process(fmu_path, fidelity):
    # the receiving instance runs another fidelity, so restoring must rebuild the model
    other_fidelity = FIDELITIES[(FIDELITIES.index(fidelity) + 1) % len(FIDELITIES)]
    first = run_driver(fmu_path, "fmu_state.serialize", fidelity=fidelity,
                       other_fidelity=other_fidelity)
    assert first["errors"] == []
    assert first["other"] == first["orig"]
    assert first["params"] == [fidelity, 0.4]
    second = run_driver(fmu_path, "fmu_state.deserialize", state_b64=first["bytes"],
                        t=first["t"])
    assert second["errors"] == []
    assert second["cont"] == first["orig"]


def test_corrupt_serialized_state_is_rejected_and_loses_nothing(fmu_path):
    res = run_driver(fmu_path, "fmu_state.corrupt_state")
    assert res["status"] != 4  # pythonfmu 0.7.0 reports OK; the log carries the Error
    assert res["msgs"][0][0] == 3 and "setFMUstate failed, state unchanged" in res["msgs"][0][1]
    assert "cannot deserialize FMU state" in res["msgs"][0][1]
    assert res["same"] is True and res["step"] == 0


def test_a_state_of_the_previous_format_is_refused_with_the_reason(fmu_path):
    """The state's classes moved with the package's layout (format 2): a format-1 state is
    refused before any class is looked up, the log says which formats, nothing is lost."""
    res = run_driver(fmu_path, "fmu_state.old_format_state")
    assert res["status"] != 4
    assert res["msgs"][0][0] == 3 and "setFMUstate failed, state unchanged" in res["msgs"][0][1]
    assert "'FEMPendulum-state-1'" in res["msgs"][0][1] and "'FEMPendulum-state-2'" in \
        res["msgs"][0][1]
    assert res["same"] is True and res["step"] == 0
