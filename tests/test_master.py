"""Co-simulation master: ZOH record semantics, sub-sampling, CSV round-trip, Ctrl-C, refused steps,
and a small closed-loop run of the built FMU loaded through fmpy in a fresh process."""
import io
import math
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from controllers.cosim.master import (COMPLETED, FAILED, INTERRUPTED, Progress, read_csv,
                                read_csv_comments, run_closed_loop, write_csv)
from controllers.design.pid import PID, bandwidth_from_torque_budget, place_pid
from controllers.cosim.plants import PlantStepError, RigidPlant
from fmu_pendulum.rigid import RigidProperties, simulate

from fmu_helpers import run_driver

REPO = Path(__file__).resolve().parent.parent
PROPS = RigidProperties(mass=1.0842961, inertia=0.0442268, l_com=0.1816509, g=9.81)
U_MAX = 3 * PROPS.mass * PROPS.g * PROPS.l_com
REF = math.pi / 2


def pid(dt):
    wc = bandwidth_from_torque_budget(PROPS, 0.0, REF, U_MAX)
    return PID(place_pid(PROPS, REF, wc), dt, U_MAX)


class Recorder(RigidPlant):
    """Rigid plant that remembers being closed and can fail or interrupt at a given step."""

    def __init__(self, fail_at=None, interrupt_at=None):
        super().__init__(PROPS)
        self.closed, self.calls = False, 0
        self.fail_at, self.interrupt_at = fail_at, interrupt_at

    def step(self, Mz, t, h):
        if self.calls == self.fail_at:
            raise PlantStepError("plant refused the step (test)")
        if self.calls == self.interrupt_at:
            raise KeyboardInterrupt
        self.calls += 1
        super().step(Mz, t, h)

    def close(self):
        self.closed = True


def test_record_is_zero_order_hold_replayable():
    res = run_closed_loop(RigidPlant(PROPS), pid(0.01), REF, 1.0, 0.01)
    d = res.data
    assert res.status == COMPLETED and len(d) == 101
    np.testing.assert_allclose(d["time"], np.arange(101) * 0.01, rtol=0, atol=1e-15)
    assert d.dtype.names[0] == "time" and np.all(d["theta_ref"] == REF)
    # Mz[k] acts on [t_k, t_k+1): the open-loop replay is the same computation (up to the last
    # bit of the step sizes t_k+1 − t_k vs h, hence not bit-identical)
    th, om = simulate(PROPS, 0.0, 0.0, d["Mz"][:-1], d["time"])
    np.testing.assert_allclose(th, d["theta"], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(om, d["omega"], rtol=1e-12, atol=1e-14)
    # a one-step shift of the torque would be visible far above that
    th_late, _ = simulate(PROPS, 0.0, 0.0, np.r_[0.0, d["Mz"][:-2]], d["time"])
    assert np.abs(th_late - d["theta"]).max() > 1e-3


def test_controller_sub_sampling_holds_torque():
    res = run_closed_loop(RigidPlant(PROPS), pid(0.03), REF, 0.9, 0.01, substeps=3)
    mz = res.data["Mz"][:90].reshape(-1, 3)
    assert np.all(mz == mz[:, :1]) and len(np.unique(mz[:, 0])) > 10
    with pytest.raises(ValueError, match="samples every"):
        run_closed_loop(RigidPlant(PROPS), pid(0.01), REF, 0.9, 0.01, substeps=3)
    with pytest.raises(ValueError, match="whole number"):
        run_closed_loop(RigidPlant(PROPS), pid(0.01), REF, 0.905, 0.01)


def test_time_reference_callable():
    ramp = lambda t: min(t, 0.5)
    d = run_closed_loop(RigidPlant(PROPS), pid(0.01), ramp, 0.2, 0.01).data
    np.testing.assert_allclose(d["theta_ref"], np.minimum(d["time"], 0.5))


def test_csv_round_trip_is_exact(tmp_path):
    d = run_closed_loop(RigidPlant(PROPS), pid(0.01), REF, 0.5, 0.01).data
    d["omega"][3] = np.nan  # NaN (a run that stopped early in a combined table) survives too
    path = tmp_path / "run.csv"
    write_csv(path, d, comments=["first line", "second, with a comma"])
    back = read_csv(path)
    assert back.dtype.names == d.dtype.names
    for name in d.dtype.names:
        np.testing.assert_array_equal(back[name], d[name])
    assert read_csv_comments(path) == ["first line", "second, with a comma"]
    assert path.read_text().splitlines()[2].startswith("time,")
    bad = np.zeros(2, dtype=[("theta", "f8"), ("time", "f8")])
    with pytest.raises(ValueError, match="time"):
        write_csv(tmp_path / "bad.csv", bad)


def test_refused_step_stops_with_message_and_keeps_rows():
    plant = Recorder(fail_at=7)
    res = run_closed_loop(plant, pid(0.01), REF, 1.0, 0.01)
    assert res.status == FAILED and "refused" in res.message
    assert len(res.data) == 8 and plant.closed  # rows t_0..t_7 recorded, t_7 is where it stopped


def test_ctrl_c_stops_cleanly_and_keeps_rows():
    class SigintAt:
        dt = 0.01

        def __init__(self):
            self.k = 0

        def update(self, r, th, om):
            self.k += 1
            if self.k == 10:
                os.kill(os.getpid(), signal.SIGINT)  # as a user's Ctrl-C
            return 0.5

    plant = Recorder()
    before = signal.getsignal(signal.SIGINT)
    res = run_closed_loop(plant, SigintAt(), REF, 1.0, 0.01)
    assert res.status == INTERRUPTED and plant.closed
    assert len(res.data) == 10 and plant.calls == 9  # stopped before the 10th step
    assert signal.getsignal(signal.SIGINT) is before  # handler restored
    # a KeyboardInterrupt raised anywhere in the loop (second Ctrl-C) is caught as well
    plant = Recorder(interrupt_at=4)
    res = run_closed_loop(plant, pid(0.01), REF, 1.0, 0.01)
    assert res.status == INTERRUPTED and plant.closed and len(res.data) == 5


def test_progress_lines_on_a_non_terminal():
    buf = io.StringIO()
    bar = Progress(200, "run", stream=buf)
    for k in range(1, 201):
        bar.update(k, k * 0.01)
    bar.close()
    lines = buf.getvalue().splitlines()
    assert len(lines) == 11 and "100.0%" in lines[-1] and lines[0].startswith("run")


# ---------------------------------------------------------------------- the real FMU
@pytest.fixture(scope="module")
def fmu_run(fmu_path, tmp_path_factory):
    """drivers/master.closed_loop in a fresh interpreter (cwd outside the repo) against the built
    FMU.

    maxh = 0.06 suffices: what is checked is the master and the plant in the loop, and the
    FEM-vs-rigid deviation of this loop is set by elasticity and time step, not by the mesh
    (measured 2.6e-4 rad after 2 s of the LQR loop with both maxh = 0.06 and 0.03).
    """
    out = tmp_path_factory.mktemp("master_fmu")
    return run_driver(fmu_path, "master.closed_loop", timeout=300, out_dir=str(out)), out


def test_fmu_loop_runs_the_packaged_model(fmu_run):
    res, _ = fmu_run
    assert "resources" in res["module"] and str(REPO) not in res["module"]
    m, inertia, l_com, g = res["props"]
    print(f"mass rel diff {abs(m - PROPS.mass) / PROPS.mass:.3e}")
    # PROPS are the default mesh's values, the FMU runs maxh 0.06: measured 1.9e-6 relative
    # (bound 2x, was 1e-5)
    assert m == pytest.approx(PROPS.mass, rel=4e-6) and g == 9.81


def test_fmu_loop_torque_replayed_into_rigid_ode(fmu_run):
    res, out = fmu_run
    assert res["status"] == COMPLETED
    fem, rigid = read_csv(out / "fem.csv"), read_csv(out / "rigid.csv")
    assert len(fem) == 61 and np.all(fem["Mz"][0::2][:30] == fem["Mz"][1::2][:30])
    props = RigidProperties(*res["props"])
    th, _ = simulate(props, 0.0, 0.0, fem["Mz"][:-1], fem["time"])
    # the plant in the loop is right: the rigid ODE under the recorded torque follows the FEM θ.
    # 1e-3 rad is the acceptance bound; measured 1.3e-6 rad (replay) and 3.1e-7 rad (FEM loop vs
    # rigid loop), deterministic elastic + time error: bounds 2x the measured values
    print(f"replay {np.abs(th - fem['theta']).max():.3e}, "
          f"FEM − rigid loop {np.abs(rigid['theta'] - fem['theta']).max():.3e}")
    assert np.abs(th - fem["theta"]).max() < 2.6e-6
    assert np.abs(rigid["theta"] - fem["theta"]).max() < 6.2e-7
    assert np.abs(fem["Mz"]).max() <= 3 * props.mass * props.g * props.l_com


def test_fmu_refused_step_stops_the_run_with_the_fmu_reason(fmu_run):
    status, message, rows = fmu_run[0]["nan"]
    assert status == FAILED and rows == 5
    assert "t=0.04" in message and "Mz must be finite" in message


def test_fmu_run_interrupted_by_ctrl_c(fmu_run):
    status, rows = fmu_run[0]["sigint"]
    assert status == INTERRUPTED and rows == 4
