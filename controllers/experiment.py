"""Main job: closed-loop torque control of the FEM pendulum FMU, PID and LQR, FEM vs rigid loop.

    python -m controllers.experiment            # the default experiment (see --help)

For each controller: load dist/FEMPendulum.fmu (built by build_fmu.py if missing or older than the
sources) through fmpy, read the pendulum's mass properties m, I, ℓ of the FMU's own mesh, design
the controller from them (PID by pole placement, LQR by Bryson's rule; see controllers.pid /
controllers.lqr), and run it in closed loop, gravity on, from θ = 0 to θ_ref = π/2 and holding
there. The same controller then runs in the same master against the rigid ODE with the same
m, I, ℓ (the monolithic-style reference), and the torque recorded in the FEM loop is replayed
open-loop into the rigid ODE (zero-order hold) to check the plant in the loop.

Writes <out>/closed_loop.csv (time first, one column per signal and run) and <out>/closed_loop.png
and prints the metrics table. Exit status: 0 done, 1 a run failed (FMU refused a step), 130 Ctrl-C
(partial results are still written).
"""
from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .lqr import LQR
from .master import COMPLETED, INTERRUPTED, RunResult, run_closed_loop, write_csv
from .metrics import format_table, step_metrics
from .pid import PID, bandwidth_from_torque_budget, place_pid
from .plants import FMUPlant, PlantStepError, RigidPlant

REPO = Path(__file__).resolve().parent.parent
DEFAULT_FMU = REPO / "dist" / "FEMPendulum.fmu"
CONTROLLERS = ("pid", "lqr")
# saturation = SATURATION_FACTOR · m g ℓ: three times the torque that holds the pendulum
# horizontal, so two thirds of the actuator remain for accelerating and braking
SATURATION_FACTOR = 3.0
G_STANDARD = 9.81  # [m/s^2] sizes the actuator also when the FMU runs with gravity off


# -- FMU build ---------------------------------------------------------------------------------
def fmu_is_stale(fmu: Path) -> bool:
    """True if the .fmu is missing or older than build_fmu.py or any fmu_pendulum/*.py."""
    if not fmu.exists():
        return True
    sources = [REPO / "build_fmu.py", *sorted((REPO / "fmu_pendulum").glob("*.py"))]
    newest = max((p.stat().st_mtime for p in sources if p.exists()), default=0.0)
    return newest > fmu.stat().st_mtime


def ensure_fmu(fmu: Path, rebuild: bool = False, log=print) -> Path:
    """Build the FMU with build_fmu.py (a subprocess, as a user would) if needed; its path."""
    fmu = Path(fmu)
    if not (rebuild or fmu_is_stale(fmu)):
        return fmu
    script = REPO / "build_fmu.py"
    if not script.exists():
        raise FileNotFoundError(f"{fmu} does not exist and there is no {script} to build it")
    log(f"building {fmu} with {script.name} ...")
    proc = subprocess.run([sys.executable, str(script), "--dest", str(fmu.parent)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"build_fmu.py failed:\n{proc.stdout}{proc.stderr}")
    built = Path(proc.stdout.strip().splitlines()[-1])
    if built.resolve() != fmu.resolve():
        raise RuntimeError(f"build_fmu.py wrote {built}, expected {fmu}")
    return fmu


# -- controllers -------------------------------------------------------------------------------
def saturation_limit(props) -> float:
    """Default torque limit [N m]: SATURATION_FACTOR · m g ℓ (g = 9.81 if gravity is off)."""
    g = props.g if props.g > 0 else G_STANDARD
    return SATURATION_FACTOR * props.mass * g * props.l_com


def make_controller(name: str, props, theta0: float, theta_ref: float, dt: float, u_max: float):
    """The default design of controller `name` for a step theta0 → theta_ref; (controller, info)."""
    if name == "pid":
        omega_c = bandwidth_from_torque_budget(props, theta0, theta_ref, u_max)
        gains = place_pid(props, theta_ref, omega_c)
        ctrl = PID(gains, dt, u_max)
        info = {"omega_c": omega_c, "kp": gains.kp, "ki": gains.ki, "kd": gains.kd,
                "tf": gains.tf, "tracking_time": ctrl.tracking_time}
    elif name == "lqr":
        ctrl = LQR(props, theta_ref, dt, u_max, theta0=theta0)
        info = {"K_theta": ctrl.K[0], "K_omega": ctrl.K[1], "K_z": ctrl.K[2],
                "feed_forward": ctrl.feed_forward(theta_ref), "band": ctrl.band}
    else:
        raise ValueError(f"unknown controller {name!r}, choose from {CONTROLLERS}")
    return ctrl, info


# -- experiment --------------------------------------------------------------------------------
@dataclass
class Config:
    controllers: tuple = CONTROLLERS
    setpoint: float = math.pi / 2   # [rad]
    duration: float = 5.0           # [s]
    h: float = 0.01                 # communication step [s]
    substeps: int = 1               # controller samples every substeps·h
    u_max: float | None = None      # [N m]; None: saturation_limit(props)
    fmu: Path = DEFAULT_FMU
    fmu_params: dict = field(default_factory=dict)
    out: Path = REPO / "results"
    rebuild: bool = False
    plot: bool = True
    progress: bool = True


@dataclass
class ControllerRun:
    name: str
    fem: RunResult
    rigid: RunResult | None
    props: object
    u_max: float
    design: dict
    metrics: dict = field(default_factory=dict)


def replay_rigid(props, data, theta0: float, omega0: float) -> np.ndarray:
    """θ of the rigid ODE driven open loop by the recorded torque Mz[k] on [t_k, t_k+1) (ZOH)."""
    from fmu_pendulum.rigid import simulate

    th, _ = simulate(props, theta0, omega0, data["Mz"][:-1], data["time"])
    return th


def run_controller(name: str, cfg: Config, log=print) -> ControllerRun:
    plant = FMUPlant(cfg.fmu, cfg.fmu_params, instance_name=f"pendulum_{name}")
    plant.initialize(0.0)
    try:
        props = plant.rigid_properties()
        theta0, omega0 = plant.initial_state()
        u_max = cfg.u_max if cfg.u_max is not None else saturation_limit(props)
        ctrl, design = make_controller(name, props, theta0, cfg.setpoint, cfg.h * cfg.substeps,
                                       u_max)
    except Exception:
        plant.close()
        raise
    log(f"[{name}] m={props.mass:.6g} kg, I={props.inertia:.6g} kg m^2, l={props.l_com:.6g} m "
        f"(from the FMU's mesh), saturation {u_max:.4g} N m; design: "
        + ", ".join(f"{k}={v:.4g}" for k, v in design.items()))
    fem = run_closed_loop(plant, ctrl, cfg.setpoint, cfg.duration, cfg.h, cfg.substeps,
                          progress=cfg.progress, label=f"{name} FEM  ")
    run = ControllerRun(name, fem, None, props, u_max, design)
    if fem.status == INTERRUPTED:
        return run
    ctrl.reset()
    run.rigid = run_closed_loop(RigidPlant(props, theta0, omega0), ctrl, cfg.setpoint,
                                cfg.duration, cfg.h, cfg.substeps)  # fast: no progress bar
    run.metrics = evaluate(run, cfg, theta0, omega0)
    return run


def evaluate(run: ControllerRun, cfg: Config, theta0: float, omega0: float) -> dict:
    """Closed-loop metrics of both loops, their deviation and the open-loop replay check."""
    hold = min(1.0, 0.2 * cfg.duration)
    out = {}
    for label, res in (("fem", run.fem), ("rigid", run.rigid)):
        d = res.data
        if res.status == COMPLETED:
            out[label] = step_metrics(d["time"], d["theta"], d["Mz"], cfg.setpoint,
                                      hold_window=hold)
    fem, rigid = run.fem.data, run.rigid.data
    n = min(len(fem), len(rigid))
    if n:
        out["fem"] = out.get("fem", {})
        out["fem"]["dev_theta"] = float(np.abs(fem["theta"][:n] - rigid["theta"][:n]).max())
        out["fem"]["dev_Mz"] = float(np.abs(fem["Mz"][:n] - rigid["Mz"][:n]).max())
    if len(fem) > 1:
        th = replay_rigid(run.props, fem, theta0, omega0)
        out.setdefault("fem", {})["replay"] = float(np.abs(th - fem["theta"]).max())
    return out


def combined_table(runs: list[ControllerRun]) -> np.ndarray:
    """One structured array on the common time grid: time, theta_ref, then per controller and
    loop theta/omega/Mz (columns `<ctrl>_<fem|rigid>_<signal>`); NaN past a run that stopped."""
    n = max(len(r.fem.data) for r in runs)
    base = max((r.fem for r in runs), key=lambda res: len(res.data)).data
    cols = [("time", base["time"]), ("theta_ref", base["theta_ref"])]
    for r in runs:
        for loop, res in (("fem", r.fem), ("rigid", r.rigid)):
            if res is None:
                continue
            for sig in ("theta", "omega", "Mz"):
                col = np.full(n, np.nan)
                col[:len(res.data)] = res.data[sig]
                cols.append((f"{r.name}_{loop}_{sig}", col))
    table = np.zeros(n, dtype=[(name, "f8") for name, _ in cols])
    for name, col in cols:
        table[name] = col
    return table


def plot(runs: list[ControllerRun], cfg: Config, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, len(runs), figsize=(6.5 * len(runs), 8.5), sharex=True,
                             squeeze=False)
    for j, r in enumerate(runs):
        ax_th, ax_mz, ax_dev = axes[:, j]
        fem = r.fem.data
        ax_th.plot(fem["time"], fem["theta_ref"], color="0.6", lw=1, ls=":", label="θ_ref")
        ax_th.plot(fem["time"], fem["theta"], lw=1.8, label="FEM (FMU)")
        ax_mz.plot(fem["time"], fem["Mz"], lw=1.8, label="FEM (FMU)")
        if r.rigid is not None:
            rig = r.rigid.data
            ax_th.plot(rig["time"], rig["theta"], lw=1.2, ls="--", label="rigid ODE")
            ax_mz.plot(rig["time"], rig["Mz"], lw=1.2, ls="--", label="rigid ODE")
            n = min(len(fem), len(rig))
            ax_dev.semilogy(fem["time"][:n], np.abs(fem["theta"][:n] - rig["theta"][:n]) + 1e-16,
                            lw=1.2, label="|θ_FEM − θ_rigid|")
        ax_dev.semilogy(fem["time"], np.abs(fem["theta"] - fem["theta_ref"]) + 1e-16, lw=1.2,
                        label="|θ_FEM − θ_ref|")
        ax_dev.axhline(1e-3, color="k", lw=0.8, ls=":", label="1e-3 rad")
        for s in (-1, 1):
            ax_mz.axhline(s * r.u_max, color="r", lw=0.8, ls=":")
        ax_th.set_title(f"{r.name.upper()}: θ 0 → {cfg.setpoint:.4g} rad, gravity "
                        f"(saturation ±{r.u_max:.3g} N m)")
        ax_th.set_ylabel("θ [rad]")
        ax_mz.set_ylabel("Mz [N m]")
        ax_dev.set_ylabel("error [rad]")
        ax_dev.set_xlabel("time [s]")
        ax_dev.set_ylim(1e-9, 10)
        for ax in (ax_th, ax_mz, ax_dev):
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def metrics_rows(runs: list[ControllerRun]):
    rows = []
    for r in runs:
        for loop, label in (("fem", "FEM"), ("rigid", "rigid")):
            m = r.metrics.get(loop)
            if m and "rise_time" in m:
                rows.append((f"{r.name.upper()} {label}", m))
    return rows


def checks(runs: list[ControllerRun], tol: float = 1e-3) -> list[tuple[str, bool]]:
    """The acceptance checks of the experiment: (description, passed)."""
    out = []
    for r in runs:
        m = r.metrics.get("fem", {})
        peak = np.abs(r.fem.data["Mz"]).max()
        out.append((f"{r.name}: FEM run completed", r.fem.status == COMPLETED))
        if "steady_state_error" in m:
            out.append((f"{r.name}: steady-state error {m['steady_state_error']:.2e} <= {tol:g} "
                        "rad", m["steady_state_error"] <= tol))
        out.append((f"{r.name}: peak |Mz| {peak:.4g} <= saturation {r.u_max:.4g} N m",
                    peak <= r.u_max))
        if "replay" in m:
            out.append((f"{r.name}: rigid replay of the FEM torque within {m['replay']:.2e} <= "
                        f"{tol:g} rad of the FEM θ", m["replay"] <= tol))
    return out


def run_experiment(cfg: Config, log=print) -> tuple[list[ControllerRun], int]:
    cfg.out.mkdir(parents=True, exist_ok=True)
    ensure_fmu(cfg.fmu, cfg.rebuild, log)
    runs, code = [], 0
    for name in cfg.controllers:
        t0 = time.perf_counter()
        run = run_controller(name, cfg, log)
        runs.append(run)
        wall = time.perf_counter() - t0
        log(f"[{name}] FEM loop: {run.fem.status} in {run.fem.wall_time:.1f} s wall"
            + (f" — {run.fem.message}" if run.fem.message else "")
            + (f"; rigid loop {run.rigid.wall_time:.1f} s" if run.rigid else "")
            + f"; total {wall:.1f} s")
        if run.fem.status == INTERRUPTED:
            code = 130
            break
        if run.fem.status != COMPLETED:
            code = 1
    table = combined_table(runs)
    csv_path = cfg.out / "closed_loop.csv"
    comments = [f"closed-loop experiment: controllers {','.join(r.name for r in runs)}, "
                f"setpoint {cfg.setpoint!r} rad, duration {cfg.duration!r} s, "
                f"communication step {cfg.h!r} s, controller every {cfg.substeps} step(s)",
                f"FMU {cfg.fmu} parameters {cfg.fmu_params or 'default'}"]
    for r in runs:
        comments.append(f"{r.name}: status {r.fem.status} {r.fem.message}".rstrip())
        p = r.props
        comments.append(f"{r.name}: saturation {float(r.u_max)!r} N m; m {float(p.mass)!r} kg, "
                        f"I {float(p.inertia)!r} kg m^2, l {float(p.l_com)!r} m, "
                        f"g {float(p.g)!r} m/s^2")
    write_csv(csv_path, table, comments)
    log(f"wrote {csv_path}")
    if cfg.plot and runs:
        png = cfg.out / "closed_loop.png"
        plot(runs, cfg, png)
        log(f"wrote {png}")
    rows = metrics_rows(runs)
    if rows:
        log("")
        log(format_table(rows, extra={"max|θ_FEM−θ_rigid| [rad]": "dev_theta",
                                      "rigid replay max|Δθ| [rad]": "replay"}))
    log("")
    for text, ok in checks(runs):
        log(f"  [{'PASS' if ok else 'FAIL'}] {text}")
    return runs, code


# -- CLI ---------------------------------------------------------------------------------------
def _param(text: str):
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected name=value, got {text!r}")
    name, value = text.split("=", 1)
    return name.strip(), value.strip()


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python -m controllers.experiment",
        description="Closed-loop torque control of the FEM pendulum FMU (PID and LQR), compared "
                    "with the same controllers on the rigid ODE. Writes closed_loop.csv and "
                    "closed_loop.png to the output folder and prints the metrics table.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--controller", choices=("pid", "lqr", "both"), default="both",
                    help="which controller(s) to run")
    ap.add_argument("--setpoint", type=float, default=math.pi / 2, help="θ_ref [rad]")
    ap.add_argument("--duration", type=float, default=5.0, help="simulated time [s]")
    ap.add_argument("--dt", type=float, default=0.01, help="communication step [s]")
    ap.add_argument("--substeps", type=int, default=1,
                    help="controller runs every SUBSTEPS communication steps (ZOH in between)")
    ap.add_argument("--u-max", type=float, default=None,
                    help=f"torque saturation [N m] (default {SATURATION_FACTOR:g}·m·g·ℓ of the "
                         "FMU's mesh, about 5.8 N m)")
    fmu = ap.add_argument_group("FMU")
    fmu.add_argument("--fmu", type=Path, default=DEFAULT_FMU,
                     help="FMU path; built with build_fmu.py if missing or stale")
    fmu.add_argument("--rebuild", action="store_true", help="rebuild the FMU first")
    fmu.add_argument("--maxh", type=float, help="FMU parameter maxh, mesh size [m]")
    fmu.add_argument("--dt-max", type=float, help="FMU parameter dt_max, largest internal step [s]")
    fmu.add_argument("--fidelity", default="full",
                     help="FMU parameter fidelity: full (nonlinear FEM, the default here: the "
                          "experiment shows the FEM in the loop), reduced (the FMU's default, "
                          "much cheaper: README, Benchmarks), rigid")
    fmu.add_argument("--order", type=int, help="FMU parameter order, polynomial order")
    fmu.add_argument("--scheme", default="yoshida4",
                     help="FMU parameter scheme (em2, yoshida4, suzuki4); yoshida4 by default "
                          "here, the cheaper composition when the communication step (0.01 s) "
                          "is below dt_max")
    fmu.add_argument("--param", type=_param, action="append", default=[], metavar="NAME=VALUE",
                     help="any FMU parameter, repeatable (e.g. --param theta0=0.1 "
                          "--param gravity=false)")
    ap.add_argument("--out", type=Path, default=REPO / "results", help="output folder")
    ap.add_argument("--no-plot", action="store_true", help="skip the PNG")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    return ap


def config_from_args(args) -> Config:
    params = {}
    for name, flag in (("maxh", args.maxh), ("dt_max", args.dt_max),
                       ("fidelity", args.fidelity), ("order", args.order),
                       ("scheme", args.scheme)):
        if flag is not None:
            params[name] = flag
    params.update(dict(args.param))
    return Config(controllers=CONTROLLERS if args.controller == "both" else (args.controller,),
                  setpoint=args.setpoint, duration=args.duration, h=args.dt,
                  substeps=args.substeps, u_max=args.u_max, fmu=args.fmu, fmu_params=params,
                  out=args.out, rebuild=args.rebuild, plot=not args.no_plot,
                  progress=not args.no_progress)


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    cfg = config_from_args(args)
    try:
        _, code = run_experiment(cfg)
    except (ValueError, PlantStepError, FileNotFoundError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return code


if __name__ == "__main__":
    status = main()
    # Leave without interpreter teardown: pythonfmu 0.7.0's export library can abort there
    # ("corrupted double-linked list") after every FMU instance has been freed and all results
    # are written, which would turn a finished run into a crash exit status.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)
