"""The FMU's instances leave nothing behind (issue 24): a process that used them exits normally,
and memory stays flat over fmi2Reset and instantiate/free. Fresh processes through fmpy
(tests/drivers/fmu_exit.py); the long counts (100 resets, 20 cycles, 50 fresh processes, a
2-worker sweep) are in benchmarks/memory_flat.py.

pythonfmu 0.7.0's defects and the slave's workarounds: fmu_pendulum/pythonfmu_fixes.py and
docs/guide/fmu.rst. Without them, measured here: the export library's pyState was still set at C exit in
every run (the use-after-free behind "corrupted double-linked list", which aborts only in some
runs), the slave module's __dict__ lost one reference per instantiation, and each reset at full
fidelity kept the previous model (+50.6 MB over resets 1 to 8).
"""
import json

from fmu_helpers import MARK, driver_process, run_driver

EXIT_MARK = "@@EXIT@@"  # drivers/fmu_exit.py
ABORTS = ("corrupted", "double free", "free(): invalid", "malloc(): ", "Fatal Python error",
          "Segmentation fault", "Aborted")


def test_exit_after_instances_of_two_copies_is_clean(fmu_path):
    """Two instantiate/step/free cycles on each of two extracted copies of the .fmu (each copy is
    an export library of its own), then a normal interpreter exit: status 0, no abort message,
    neither library holds its PyState any more when the C exit handlers run, and the slave
    module's __dict__ keeps all its references (the balance stays at its first value)."""
    proc = driver_process(fmu_path, "fmu_exit.exit_state", copies=2, cycles=2)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert not [a for a in ABORTS if a in proc.stderr], proc.stderr[-3000:]
    lines = proc.stdout.splitlines()
    result = json.loads(next(ln for ln in lines if ln.startswith(MARK))[len(MARK):])["result"]
    at_exit = json.loads(next(ln for ln in lines if ln.startswith(EXIT_MARK))[len(EXIT_MARK):])
    # the probe sees the state while in use: the first copy's library cannot be unloaded (it
    # defines the GNU_UNIQUE symbols the second binds to), so the state is there before exit
    assert result["live_pystate_now"][0] is True
    assert at_exit["live_pystate"] == [False, False]
    # measured 0, 0, 0, 0; pythonfmu alone: -1, -2, -3, -4
    assert len(set(result["module_dict_balance"])) == 1, result["module_dict_balance"]


def test_resets_at_full_fidelity_keep_memory_flat(fmu_path):
    """Eight fmi2Reset + initialization + one step at full fidelity on one instance.

    Measured (RSS [MB], two runs): 206.6 after the first initialization, 210.0 and 210.1 after
    the first reset, 210.8 and 211.4 after the eighth: +0.8 and +1.3 over resets 1 to 8
    (pythonfmu alone: 225.4 -> 276.0, each reset keeping the previous model; with netgen's
    shape-property table left to grow, about +0.5 more). The bound, 4 MB over 7 resets, is 3x the
    larger run; a model kept per reset adds about 6 MB each. 100 resets:
    benchmarks/memory_flat.py."""
    rss = run_driver(fmu_path, "fmu_exit.reset_memory", resets=8, fidelity="full")["rss"]
    print("RSS [MB] after init and each reset:", [round(r, 1) for r in rss])
    assert rss[-1] - rss[1] < 4.0
    assert rss[-1] - rss[0] < 10.0  # measured 4.2 and 4.8 (the first reset: +3.4)


def test_instantiate_free_cycles_keep_memory_flat(fmu_path):
    """Eight instantiate/initialize/step/free cycles at full fidelity.

    Measured (RSS [MB] after each cycle, three runs): 206.5 to 206.7 after the first, 211.4 to
    213.8 after the eighth (+4.7 to +7.1). The first cycles raise it most: while the second
    instance is made, the first, freed, still holds its model (pythonfmu drops it without
    telling the slave, which collects it when the next instance is created). pythonfmu alone:
    206.9 -> 229.5. Bound 12 MB, 1.7x the largest run; a model kept per cycle adds about
    7 x 6 = 42 MB. 20 cycles: benchmarks/memory_flat.py."""
    rss = run_driver(fmu_path, "fmu_exit.cycle_memory", cycles=8, fidelity="full")["rss"]
    print("RSS [MB] after each cycle:", [round(r, 1) for r in rss])
    assert rss[-1] - rss[0] < 12.0
