"""The main job's command line: --help, a tiny full-FEM run (coarse mesh) checked against the rigid
ODE replay from its CSV, a rigid-fidelity run, and a bad parameter."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from controllers.cosim.master import read_csv, read_csv_comments
from fmu_pendulum.rigid import RigidProperties, simulate

REPO = Path(__file__).resolve().parent.parent


def cli(*args, cwd=None, timeout=300):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run([sys.executable, "-m", "controllers.experiment", *args], cwd=cwd or REPO,
                          env=env, capture_output=True, text=True, timeout=timeout)


def test_help_lists_the_options():
    proc = cli("--help")
    assert proc.returncode == 0
    for opt in ("--controller", "--setpoint", "--duration", "--dt", "--maxh", "--dt-max",
                "--fidelity", "--param", "--out", "--u-max"):
        assert opt in proc.stdout


def props_from_csv(path, name):
    """The mass properties the run used, from the CSV's comment lines."""
    line = next(c for c in read_csv_comments(path) if c.startswith(f"{name}: saturation"))
    words = line.replace(",", "").split()
    val = lambda key: float(words[words.index(key) + 1])
    return RigidProperties(val("m"), val("I"), val("l"), val("g")), val("saturation")


@pytest.fixture(scope="module")
def tiny_fem_run(fmu_path, tmp_path_factory):
    """Both controllers, full FEM at maxh = 0.06 (the mesh does not set the FEM-vs-rigid deviation,
    see test_master), 0.8 s: long enough for the saturated swing-up of both controllers."""
    out = tmp_path_factory.mktemp("cli_fem")
    proc = cli("--fmu", fmu_path, "--maxh", "0.06", "--duration", "0.8", "--out", str(out),
               "--no-progress", cwd=out)
    return proc, out


def test_tiny_fem_run_writes_csv_png_and_table(tiny_fem_run):
    proc, out = tiny_fem_run
    assert proc.returncode == 0, proc.stdout + proc.stderr
    d = read_csv(out / "closed_loop.csv")
    assert d.dtype.names[:2] == ("time", "theta_ref") and len(d) == 81
    for c in ("pid", "lqr"):
        for loop in ("fem", "rigid"):
            assert f"{c}_{loop}_Mz" in d.dtype.names
    assert (out / "closed_loop.png").stat().st_size > 10_000
    for row in ("PID FEM", "PID rigid", "LQR FEM", "LQR rigid"):
        assert row in proc.stdout


def test_tiny_fem_run_torque_replay_matches_fem_theta(tiny_fem_run):
    # acceptance: the torque recorded in the CSV, replayed open loop into the rigid ODE with
    # zero-order hold, gives θ within 1e-3 rad of the FEM θ in the CSV over the whole run.
    # Measured (maxh 0.06, 0.8 s): replay PID 4.3e-6, LQR 2.1e-5 rad; FEM loop − rigid loop PID
    # 2.9e-6, LQR 7.6e-6 rad. Deterministic: bounds 2x the measured values (were 1e-3)
    replay_bound = {"pid": 9e-6, "lqr": 4.2e-5}
    loop_bound = {"pid": 6e-6, "lqr": 1.6e-5}
    proc, out = tiny_fem_run
    path = out / "closed_loop.csv"
    d = read_csv(path)
    for c in ("pid", "lqr"):
        props, u_max = props_from_csv(path, c)
        th, _ = simulate(props, 0.0, 0.0, d[f"{c}_fem_Mz"][:-1], d["time"])
        print(f"{c}: replay {np.abs(th - d[f'{c}_fem_theta']).max():.3e}, FEM − rigid loop "
              f"{np.abs(d[f'{c}_fem_theta'] - d[f'{c}_rigid_theta']).max():.3e}")
        assert np.abs(th - d[f"{c}_fem_theta"]).max() < replay_bound[c]
        assert np.abs(d[f"{c}_fem_Mz"]).max() <= u_max
        assert u_max == pytest.approx(3 * props.mass * props.g * props.l_com)
        # and the closed loops agree: the FEM loop is the rigid loop up to elasticity
        assert np.abs(d[f"{c}_fem_theta"] - d[f"{c}_rigid_theta"]).max() < loop_bound[c]


def test_rigid_fidelity_lqr_reaches_setpoint(fmu_path, tmp_path):
    proc = cli("--fmu", fmu_path, "--fidelity", "rigid", "--controller", "lqr",
               "--duration", "3", "--setpoint", "1.2", "--out", str(tmp_path), "--no-plot",
               "--no-progress", cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "[PASS] lqr: steady-state error" in proc.stdout
    d = read_csv(tmp_path / "closed_loop.csv")
    print(f"final error {abs(d['lqr_fem_theta'][-1] - 1.2):.3e}, FMU rigid − master rigid "
          f"{np.abs(d['lqr_fem_theta'] - d['lqr_rigid_theta']).max():.3e}")
    # measured: final error 4.1e-6 rad (bound 2.2x, was 1e-3); the FMU's rigid fidelity and the
    # master's rigid plant are the same ODE: measured bit-identical (bound 1e-15, was 1e-9)
    assert abs(d["lqr_fem_theta"][-1] - 1.2) < 9e-6
    assert np.abs(d["lqr_fem_theta"] - d["lqr_rigid_theta"]).max() <= 1e-15


def test_bad_parameter_is_a_clear_error(fmu_path, tmp_path):
    proc = cli("--fmu", fmu_path, "--param", "maxh=-1", "--out", str(tmp_path), cwd=tmp_path)
    assert proc.returncode == 2
    assert "maxh must be > 0" in proc.stderr and "Traceback" not in proc.stderr
    proc = cli("--fmu", fmu_path, "--param", "no_such=1", "--out", str(tmp_path), cwd=tmp_path)
    assert proc.returncode == 2 and "no parameter 'no_such'" in proc.stderr
