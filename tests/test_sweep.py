"""Sweeps on Dask (issue 13): `python -m controllers.sweep` on LocalClusters of 2 worker processes.

The FMU is never loaded in the pytest process (pythonfmu can abort at interpreter exit): the
command runs in subprocesses (own LocalCluster, --serial), or here with `--scheduler` against a
module cluster started here, where only the workers load the FMU. That cluster's workers carry
the test-only hook that makes one chosen run end its worker process with os._exit the first
time (controllers.sweep.run.EXIT_ON/EXIT_MARKER).
Short experiments (0.5–2 s; reduced fidelity where the FEM model matters, rigid where only the
sweep machinery is tested) keep the file at about a minute.
"""
import csv
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
import zlib
from itertools import product
from pathlib import Path

import numpy as np
import pytest

from fmu_helpers import built_fmu

REPO = Path(__file__).resolve().parent.parent
KILL_VALUE = "0.7"  # gain_scale of the run whose worker dies the first time


def env():
    """This checkout first on the path (also for the command's own worker processes)."""
    e = dict(os.environ, PYTHONPATH=str(REPO))
    for k in ("CONTROLLERS_SWEEP_EXIT_ON", "CONTROLLERS_SWEEP_EXIT_MARKER"):
        e.pop(k, None)
    return e


def sweep(*args, timeout=240):
    return subprocess.run([sys.executable, "-m", "controllers.sweep", "--fmu", built_fmu(),
                           "--no-progress", *args], cwd=REPO, env=env(), capture_output=True,
                          text=True, timeout=timeout)


def sweep_here(capsys, *args):
    """The command in this process, for --scheduler runs: the FMU is loaded by the cluster's
    workers only, never here. (returncode, stdout)"""
    from controllers.sweep.cli import main

    capsys.readouterr()
    rc = main(["--fmu", built_fmu(), "--no-progress", *args])
    return rc, capsys.readouterr().out


def rows(out: Path) -> list[dict]:
    with open(out / "runs.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def pid(row) -> int:
    return int(row["worker"].rsplit(":", 1)[1])


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A LocalCluster of 2 single-threaded worker processes with the worker-exit hook armed."""
    distributed = pytest.importorskip("distributed")
    marker = tmp_path_factory.mktemp("kill") / "killed.pid"
    hook = {"CONTROLLERS_SWEEP_EXIT_ON": f"gain_scale={KILL_VALUE}",
            "CONTROLLERS_SWEEP_EXIT_MARKER": str(marker), "PYTHONPATH": str(REPO),
            "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    c = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                 dashboard_address=None, env=hook, silence_logs=50)
    c.marker = marker
    yield c
    c.close()


def test_grid_gives_one_row_per_configuration_with_its_values(cluster, tmp_path, capsys):
    out = tmp_path / "grid"
    rc, stdout = sweep_here(capsys, "--controller", "pid,lqr", "--sweep", "gain_scale=0.5,1",
                            "--sweep", "r_head=0.055,0.06", "--t-end", "1",
                            "--scheduler", cluster.scheduler_address, "--out", str(out))
    assert rc == 0, stdout
    assert f"importing controllers from {REPO / 'controllers'}" in stdout  # this checkout
    got = rows(out)
    combos = [(r["controller"], float(r["gain_scale"]), float(r["r_head"])) for r in got]
    assert sorted(combos) == sorted(product(("pid", "lqr"), (0.5, 1.0), (0.055, 0.06)))
    assert {r["status"] for r in got} == {"completed"}
    assert {r["fidelity"] for r in got} == {"reduced"} and {r["t_end"] for r in got} == {"1.0"}
    assert len({r["key"] for r in got}) == 8
    assert {r["instantiations"] for r in got} == {"1"}  # one instance per worker, reset between
    assert len({pid(r) for r in got}) == 2  # both workers ran
    # the swept values reached the FMU and the controller
    mass = {float(r["r_head"]): float(r["mass"]) for r in got}
    assert mass[0.055] < mass[0.06]
    assert len({r["theta_sha"] for r in got}) == 8
    # the default design reproduces the main job's table (PID rise 0.81 s, LQR 0.33 s)
    base = {r["controller"]: r for r in got if r["gain_scale"] == "1.0" and r["r_head"] == "0.06"}
    assert math.isclose(float(base["pid"]["rise_time"]), 0.81, abs_tol=1e-9)
    assert math.isclose(float(base["lqr"]["rise_time"]), 0.33, abs_tol=1e-9)
    assert float(base["pid"]["dev_theta"]) < 1e-5  # reduced FEM vs rigid loop
    for r in got:  # the FMU's tip deflection reached the rows
        assert 0.0 < float(r["tip_residual"]) <= float(r["tip_peak"]) < 1e-4, r
    assert "MALLOC_TRIM_THRESHOLD_=65536" in stdout  # this plain LocalCluster's Nanny default
    assert (out / "sweep.png").stat().st_size > 10_000

    # half of it serially, one process and one reused instance: the same keys, the same bits
    serial = tmp_path / "serial"
    proc = sweep("--serial", "--controller", "pid,lqr", "--sweep", "gain_scale=0.5,1",
                 "--param", "r_head=0.055", "--t-end", "1", "--out", str(serial))
    assert proc.returncode == 0, proc.stderr
    ignore = ("worker", "wall_time", "cpu_time", "instantiations")
    dist = {r["key"]: r for r in got}
    for r in rows(serial):
        assert {k: v for k, v in r.items() if k not in ignore} == \
            {k: v for k, v in dist[r["key"]].items() if k in r and k not in ignore}


def test_refused_configuration_is_recorded_with_the_message(cluster, tmp_path, capsys):
    out = tmp_path / "bad"
    args = ["--sweep", "E=-1,2.1e11,1e11", "--fidelity", "rigid", "--t-end", "0.5",
            "--scheduler", cluster.scheduler_address, "--out", str(out)]
    rc, stdout = sweep_here(capsys, *args)
    assert rc == 1, stdout  # some runs failed
    got = {float(r["E"]): r for r in rows(out)}
    assert sorted(got) == [-1.0, 1e11, 2.1e11]
    bad = got[-1.0]
    assert bad["status"] == "discarded"
    assert "parameter E must be > 0, got -1.0" in bad["message"]
    assert bad["attempts"] == "2"  # retried once
    assert bad["rise_time"] == "nan"
    for e in (1e11, 2.1e11):
        assert got[e]["status"] == "completed" and got[e]["message"] == ""
        assert got[e]["attempts"] == "1"
    rc, stdout = sweep_here(capsys, *args, "--retry-failed")
    assert "ran 1 " in stdout and "skipped 2" in stdout  # only the failed one
    assert [r["E"] for r in rows(out)].count("-1.0") == 2


def test_killed_worker_run_is_rerun_on_another(cluster, tmp_path, capsys):
    out = tmp_path / "kill"
    rc, stdout = sweep_here(capsys, "--sweep", f"gain_scale=1.0,{KILL_VALUE},1.3", "--fidelity",
                            "rigid", "--t-end", "0.5", "--scheduler", cluster.scheduler_address,
                            "--out", str(out))
    assert rc == 0, stdout
    assert cluster.marker.exists()  # the hook fired: a worker process died during the run
    dead = int(cluster.marker.read_text())
    got = {r["gain_scale"]: r for r in rows(out)}
    assert sorted(got) == ["0.7", "1.0", "1.3"]
    assert all(r["status"] == "completed" for r in got.values())
    assert pid(got[KILL_VALUE]) != dead  # re-queued by the scheduler, run elsewhere
    assert len(rows(out)) == 3  # recorded once


def test_second_invocation_runs_nothing_new_and_extends(cluster, tmp_path, capsys):
    out = tmp_path / "mc"
    args = ["--controller", "lqr", "--sample", "rho=normal(7800,300)", "--seed", "5",
            "--fidelity", "rigid", "--t-end", "0.5", "--scheduler", cluster.scheduler_address, "--out", str(out)]
    rc, stdout = sweep_here(capsys, *args, "--samples", "2")
    assert rc == 0 and "ran 2 " in stdout, stdout
    before = (out / "runs.csv").read_bytes()
    rc, stdout = sweep_here(capsys, *args, "--samples", "2")
    assert rc == 0 and "ran 0 " in stdout and "skipped 2" in stdout
    assert (out / "runs.csv").read_bytes() == before  # nothing appended
    # the first two draws are the same with 3 samples: one new run
    rc, stdout = sweep_here(capsys, *args, "--samples", "3")
    assert rc == 0 and "ran 1 " in stdout and "skipped 2" in stdout
    got = sorted(rows(out), key=lambda r: int(r["sample"]))
    draws = np.random.default_rng([5, zlib.crc32(b"rho")]).normal(7800, 300, 3)
    assert [float(r["rho"]) for r in got] == list(draws)
    assert {r["seed"] for r in got} == {"5"}
    assert (out / "runs.csv").read_bytes().startswith(before)


# long enough that the sweep is still running when the first row appears: at 1 s a rigid run
# takes ~20 ms, and on a loaded machine all 16 finished between two polls (CI, 2026-12-17)
T_END_CTRL_C = "10"


def test_ctrl_c_stops_cleanly_and_keeps_the_finished_rows(tmp_path):
    """SIGINT to the command's process group (what Ctrl-C in a terminal does, workers included)
    once a run is recorded: exit 130, no traceback, the rows stay and a re-run completes."""
    out = tmp_path / "int"
    args = [sys.executable, "-m", "controllers.sweep", "--fmu", built_fmu(), "--no-progress",
            "--sweep", "gain_scale=0.5:2:8", "--fidelity", "rigid", "--t-end", T_END_CTRL_C,
            "--workers", "2", "--out", str(out)]
    # a terminal starts the command with SIGINT at its default; this process's disposition
    # (an ignored SIGINT is inherited through exec) must not decide the test
    inherited = signal.getsignal(signal.SIGINT)
    proc = subprocess.Popen(args, cwd=REPO, env=env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "runs.csv").exists() and len((out / "runs.csv").read_text().splitlines()) > 1:
            break
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, f"SIGINT in the test process: {inherited!r}\n" + stdout + stderr
    assert "LocalCluster of 2 single-threaded worker processes" in stdout  # its own cluster
    assert "interrupted by Ctrl-C" in stderr and "Traceback" not in stderr, stderr
    kept = rows(out)
    assert 1 <= len(kept) < 8 and {r["status"] for r in kept} == {"completed"}
    again = sweep("--sweep", "gain_scale=0.5:2:8", "--fidelity", "rigid", "--t-end",
                  T_END_CTRL_C, "--serial", "--out", str(out))
    assert again.returncode == 0 and f"skipped {len(kept)};" in again.stdout
    assert len(rows(out)) == 8


def test_reused_instance_gives_the_bits_of_a_fresh_one(tmp_path):
    """fmi2Reset reuse: A on a fresh instance, B, then A again on the reset instance, and A on a
    new instance again; the three A rows agree in every metric and in the θ digest."""
    script = textwrap.dedent(f"""
        import json
        from controllers.sweep.cli import spec_from_args, build_parser
        from controllers.sweep.run import run_config
        fmu = {built_fmu()!r}
        def cfg(*a):
            args = build_parser().parse_args([*a, "--t-end", "0.5"])
            return spec_from_args(args, fmu).runs()[0]
        a, b = cfg("--param", "r_head=0.055"), cfg("--param", "E=1e9", "--controller", "lqr")
        out = [run_config(a, fmu, fresh=True), run_config(b, fmu), run_config(a, fmu),
               run_config(a, fmu, fresh=True)]
        print("@@" + json.dumps(out))
    """)
    proc = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=env(),
                          capture_output=True, text=True, timeout=120)
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("@@")]
    assert line and proc.returncode == 0, proc.stderr  # a normal exit after freeing the FMU
    import json
    fresh, other, reused, fresh2 = json.loads(line[0][2:])
    assert [r["instantiations"] for r in (fresh, other, reused, fresh2)] == [1, 1, 1, 2]
    assert other["theta_sha"] != fresh["theta_sha"]
    drop = lambda r: {k: v for k, v in r.items() if k not in ("wall_time", "cpu_time",
                                                                 "instantiations")}
    assert drop(reused) == drop(fresh) == drop(fresh2)
    assert fresh["status"] == "completed"


@pytest.mark.parametrize("args, message", [
    (["--sweep", "E=1:2"], "range must be lo:hi:n"),
    (["--sweep", "E"], "expected NAME=VALUES"),
    (["--sweep", "nosuch=1,2"], "unknown name 'nosuch'"),
    (["--sweep", "E=1e9:2e9:2.5"], "integer n >= 1"),
    (["--sweep", "fidelity=0:1:3"], "not numeric"),
    (["--sweep", "gain_scale=1,-1"], "gain_scale must be"),
    (["--sweep", "E=1,2", "--sweep", "E=3,4"], "given twice"),
    (["--sample", "E=gauss(1,2)", "--samples", "2", "--seed", "1"], "expected normal(mu,sigma)"),
    (["--sample", "E=normal(1,2)", "--samples", "2"], "needs --samples N >= 1 and --seed"),
    (["--sample", "order=normal(1,2)", "--samples", "2", "--seed", "1"], "cannot be sampled"),
    (["--controller", "pd"], "controller must be pid or lqr"),
    (["--t-end", "1", "--dt", "0.3"], "not a whole number of steps"),
    (["--workers", "0"], "--workers must be >= 1"),
])
def test_bad_command_lines_are_argparse_errors(args, message, capsys):
    from controllers.sweep.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["--fmu", built_fmu(), *args])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_a_retry_keeps_the_first_reason():
    from controllers.sweep.run import after_retry

    crash = {"status": "crashed", "message": "RuntimeError: boom (x.py:1)", "attempts": 1}
    ok = {"status": "completed", "message": "", "attempts": 2, "rise_time": 0.8}
    row = after_retry(crash, ok)
    assert row["status"] == "completed" and row["rise_time"] == 0.8 and row["attempts"] == 2
    assert row["message"] == "attempt 1 crashed: RuntimeError: boom (x.py:1)"
    same = after_retry(dict(crash), dict(crash, attempts=2))
    assert same["message"] == crash["message"] and same["status"] == "crashed"


def test_out_holding_another_sweep_is_refused(tmp_path, capsys):
    from controllers.sweep.cli import main

    (tmp_path / "runs.csv").write_text("key,controller,other\n")
    assert main(["--fmu", built_fmu(), "--serial", "--out", str(tmp_path)]) == 2
    assert "use another --out" in capsys.readouterr().err


def test_local_cluster_workers_run_with_glibc_malloc_defaults():
    """The command's own LocalCluster unsets the Nanny's MALLOC_TRIM_THRESHOLD_ (12 % CPU per
    run, see controllers/sweep/cluster.py) and keeps one BLAS thread per worker."""
    pytest.importorskip("distributed")
    from distributed import Client

    from controllers.sweep.cluster import local_cluster, worker_environment

    with local_cluster(1) as c, Client(c) as client:
        env = next(iter(client.run(worker_environment).values()))
    assert env["malloc_trim"] is None
    assert env["threads"]["OPENBLAS_NUM_THREADS"] == "1"
