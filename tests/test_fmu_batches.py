"""run_drivers: many driver calls in one fresh process, each with its own outcome.

A call that raises fails alone (its traceback) and the process goes on; a call that kills its
process or outlives its timeout fails alone and the calls after it run in a new process. The
process sees neither this repository nor PYTHONPATH, and works in an empty temp folder.
"""
from fmu_helpers import DRIVERS, REPO, DriverCall, DriverError, run_drivers


def test_each_call_gets_its_own_outcome_and_a_failure_stays_its_own():
    calls = [DriverCall("batch_probe.answer", {"x": 1}), DriverCall("batch_probe.raises"),
             DriverCall("batch_probe.answer", {"x": 2}), DriverCall("batch_probe.dies"),
             DriverCall("batch_probe.answer", {"x": 3}), DriverCall("batch_probe.hangs",
                                                                    timeout=2),
             DriverCall("batch_probe.answer", {"x": 4})]
    a1, err, a2, died, a3, hung, a4 = run_drivers("no.fmu", calls)
    assert [a["x"] for a in (a1, a2, a3, a4)] == [1, 2, 3, 4]
    assert isinstance(err, DriverError) and "ValueError: raised on purpose" in str(err)
    assert isinstance(died, DriverError) and "ended (rc 3) before the result" in str(died)
    assert isinstance(hung, DriverError) and "timed out after 2 s" in str(hung)
    # one process until a call ends it: the raising call did not, dying and hanging did
    assert a1["pid"] == a2["pid"] != a3["pid"] != a4["pid"]
    for a in (a1, a2, a3, a4):
        assert a["fmu"] == "no.fmu" and a["pythonpath"] is None
        assert a["cwd"] == a["tmpdir"] and a["cwd_files"] == ["args.json", "stderr.txt"]
        assert a["path"][0] == str(DRIVERS)
        assert not [p for p in a["path"] if p in ("", ".", str(REPO))]
