"""FMU state: rollback, serialization into a new instance and a new process, for each fidelity.

The state holds the whole integrator state (FEM displacement, velocity, multipliers, proxy
angle, last torque, work), the FMU time and input and the parameters, so continuations must be
bit-identical, not merely close.
"""
import pytest

from fmu_helpers import FIDELITIES, run_driver

# the replay after each snapshot (varying torque, irregular steps): drivers/fmu_state.REPLAY


@pytest.mark.fmu_check("fmu_state.rollback")
@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_rollback_replays_bit_identically(fmu_check, fidelity):
    res = fmu_check
    assert res["errors"] == []
    assert res["again"][0] == res["first"] and res["again"][1] == res["first"]
    assert res["first"][0] != res["first"][1]  # the replay does move the pendulum


@pytest.mark.fmu_check("fmu_state.rollback_input_and_time")
def test_rollback_also_restores_the_input_and_time(fmu_check):
    res = fmu_check
    assert res["Mz"] == 0.1 and res["old_time"] == 0 and res["new_time"] == 2


def _other(fidelity):
    """The fidelity of the receiving instance: another one, so restoring must rebuild the
    model."""
    return FIDELITIES[(FIDELITIES.index(fidelity) + 1) % len(FIDELITIES)]


@pytest.mark.fmu_check("fmu_state.serialize", other_fidelity=_other)
@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_serialized_state_continues_identically_in_a_new_instance_and_process(
        fmu_path, fmu_check, fidelity):
    first = fmu_check
    assert first["errors"] == []
    assert first["other"] == first["orig"]
    assert first["params"] == [fidelity, 0.4]
    # a process of its own: nothing of the serializing process is left to help
    second = run_driver(fmu_path, "fmu_state.deserialize", state_b64=first["bytes"],
                        t=first["t"])
    assert second["errors"] == []
    assert second["cont"] == first["orig"]


@pytest.mark.fmu_check("fmu_state.corrupt_state")
def test_corrupt_serialized_state_is_rejected_and_loses_nothing(fmu_check):
    res = fmu_check
    assert res["status"] != 4  # pythonfmu 0.7.0 reports OK; the log carries the Error
    assert res["msgs"][0][0] == 3 and "setFMUstate failed, state unchanged" in res["msgs"][0][1]
    assert "cannot deserialize FMU state" in res["msgs"][0][1]
    assert res["same"] is True and res["step"] == 0


@pytest.mark.fmu_check("fmu_state.old_format_state")
def test_a_state_of_the_previous_format_is_refused_with_the_reason(fmu_check):
    """The state's classes moved with the package's layout (format 2): a format-1 state is
    refused before any class is looked up, the log says which formats, nothing is lost."""
    res = fmu_check
    assert res["status"] != 4
    assert res["msgs"][0][0] == 3 and "setFMUstate failed, state unchanged" in res["msgs"][0][1]
    assert "'FEMPendulum-state-1'" in res["msgs"][0][1] and "'FEMPendulum-state-2'" in \
        res["msgs"][0][1]
    assert res["same"] is True and res["step"] == 0
