"""The flexible-link scene end to end: `python -m controllers.experiment --scene soft` in a fresh
process, full FEM in the loop (the scene's coarse mesh maxh 0.06) for 0.9 s, and the same scene
at rigid fidelity. Checks the CSV's tip columns, the residual tip vibration of the rigid-model
LQR against the shaped LQR, the saturation, and the open-loop FMU replay."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from controllers.cosim.master import read_csv

REPO = Path(__file__).resolve().parent.parent


def cli(*args, cwd, timeout=300):
    # this checkout's controllers/ (the editable install may point at another one)
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, "-m", "controllers.experiment", *args], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=timeout)


def residual(t, tip, window):
    sel = t >= t[-1] - window - 1e-12
    return np.abs(tip[sel] - tip[sel].mean()).max()


@pytest.fixture(scope="module")
def soft_run(fmu_path, tmp_path_factory):
    """0.9 s: both designs settle to 1e-3 rad by 0.38 s (measured: LQR 0.255, shaped 0.375 s),
    so the residual window, the final 0.3 s, starts after settling."""
    out = tmp_path_factory.mktemp("soft")
    proc = cli("--scene", "soft", "--fmu", fmu_path, "--duration", "0.9", "--out", str(out),
               "--no-progress", cwd=out)
    return proc, out


def test_soft_scene_csv_has_the_tip_columns(soft_run):
    proc, out = soft_run
    assert proc.returncode == 0, proc.stdout + proc.stderr
    d = read_csv(out / "closed_loop.csv")
    assert len(d) == 361 and d["time"][1] == pytest.approx(0.0025)
    for c in ("lqr", "shaped"):
        for sig in ("theta", "omega", "Mz", "tip_deflection", "root_strain"):
            assert f"{c}_fem_{sig}" in d.dtype.names and f"{c}_rigid_{sig}" in d.dtype.names
        assert np.all(d[f"{c}_rigid_tip_deflection"] == 0.0)
        assert np.abs(d[f"{c}_fem_tip_deflection"]).max() > 1e-5  # the FEM body deflects
        assert np.abs(d[f"{c}_fem_Mz"]).max() <= 1.0  # the scene's saturation
    assert (out / "closed_loop.png").stat().st_size > 10_000
    for row in ("LQR FMU full", "SHAPED FMU full", "LQR rigid ODE"):
        assert row in proc.stdout
    assert "[FAIL]" not in proc.stdout, proc.stdout


@pytest.fixture(scope="module")
def undamped_run(fmu_path, tmp_path_factory):
    """The same 0.9 s on the undamped body (--param damping_ratio=0)."""
    out = tmp_path_factory.mktemp("soft_undamped")
    proc = cli("--scene", "soft", "--param", "damping_ratio=0", "--fmu", fmu_path,
               "--duration", "0.9", "--out", str(out), "--no-progress", "--no-plot",
               "--no-replay", cwd=out)
    return proc, out


def test_shaped_design_removes_the_residual_vibration(undamped_run):
    proc, out = undamped_run
    assert proc.returncode == 0, proc.stdout + proc.stderr
    d = read_csv(out / "closed_loop.csv")
    t = d["time"]
    r_lqr = residual(t, d["lqr_fem_tip_deflection"], 0.3)
    r_shaped = residual(t, d["shaped_fem_tip_deflection"], 0.3)
    print(f"residual over the last 0.3 s: LQR {r_lqr:.3e} m, shaped {r_shaped:.3e} m, "
          f"ratio {r_lqr / r_shaped:.1f}")
    # measured (0.9 s, maxh 0.06, deterministic): LQR 1.288e-4 m, shaped 3.17e-6 m, ratio 40.7.
    # The acceptance ratio is 5; the rigid design's ringing is undamped, so it cannot shrink
    # below half its measured size (5e-5), and the shaped one stays 3x under its measured size
    assert r_lqr / r_shaped >= 5.0
    assert r_lqr > 5e-5 and r_shaped < 1e-5
    for c in ("lqr", "shaped"):
        assert np.abs(d[f"{c}_fem_theta"][t >= 0.6] - 0.2).max() <= 1e-3


def test_the_damped_link_rings_down(soft_run):
    """At the scene's damping (ζ₁ = 0.05) the rigid design's tip vibration decays with the
    material's rate ζ₁ ω₁ = 6.5 /s: over the last 0.3 s of the 0.9 s run it is 30x below the
    undamped one (measured 4.4e-6 against 1.29e-4 m; bound 10x, 3x margin), and both tips
    settle within the run (measured at 3 s: LQR 0.59 s, shaped 0.42 s; `tip_metrics`)."""
    proc, out = soft_run
    d = read_csv(out / "closed_loop.csv")
    t = d["time"]
    r_lqr = residual(t, d["lqr_fem_tip_deflection"], 0.3)
    print(f"damped LQR residual over the last 0.3 s: {r_lqr:.3e} m")
    assert r_lqr < 1.29e-4 / 10
    settles = [ln for ln in proc.stdout.splitlines() if ln.startswith("|") and "FMU full" in ln]
    assert len(settles) == 2 and all("inf" not in ln.split("|")[11] for ln in settles), settles


def test_replay_into_the_fmu_is_deterministic(soft_run):
    proc, out = soft_run
    line = [ln for ln in proc.stdout.splitlines() if "FMU replay of the torque" in ln]
    assert len(line) == 2 and all("[PASS]" in ln for ln in line)


def test_rigid_fidelity_shows_no_tip_vibration(fmu_path, tmp_path):
    proc = cli("--scene", "soft", "--fmu", fmu_path, "--fidelity", "rigid", "--duration", "0.9",
               "--out", str(tmp_path), "--no-plot", "--no-progress", cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    d = read_csv(tmp_path / "closed_loop.csv")
    for c in ("lqr", "shaped"):
        assert np.all(d[f"{c}_fem_tip_deflection"] == 0.0)
        assert np.all(d[f"{c}_fem_root_strain"] == 0.0)
    assert proc.stdout.count("no tip vibration") == 2 and "[FAIL]" not in proc.stdout
    # the rigid FMU reports f1 = inf: the shaped design falls back to the rigid LQR
    assert "no_mode=1" in proc.stdout
