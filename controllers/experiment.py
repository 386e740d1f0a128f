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

from .flex import FlexLQR, margins
from .flexrun import RESIDUAL_WINDOW, flex_checks, replay_fmu, tip_metrics
from .lqr import LQR
from .shaper import ShapedLQR
from .master import COMPLETED, INTERRUPTED, RunResult, run_closed_loop, write_csv
from .metrics import format_table, step_metrics
from .pid import PID, bandwidth_from_torque_budget, place_pid
from .plants import FMUPlant, PlantStepError, RigidPlant
from .plotting import plot, plot_flexible
from .scenes import DEFAULT_SCENE, FLEX_RECORD, SCENES

REPO = Path(__file__).resolve().parent.parent
DEFAULT_FMU = REPO / "dist" / "FEMPendulum.fmu"
CONTROLLERS = ("pid", "lqr")
ALL_CONTROLLERS = ("pid", "lqr", "flex", "tipfb")
FLEX_COLUMNS = {"peak |δ| [m]": "tip_peak", "residual δ pk [m]": "tip_residual",
                "residual δ rms [m]": "tip_residual_rms", "GM [dB]": ("gain_margin_db", "{:.1f}"),
                "PM [deg]": ("phase_margin_deg", "{:.1f}"),
                "min|1+L|": ("stability_margin", "{:.2f}"),
                "replay max|Δθ| [rad]": "replay_theta", "replay max|Δδ| [m]": "replay_tip"}
# saturation = SATURATION_FACTOR · m g ℓ: three times the torque that holds the pendulum
# horizontal, so two thirds of the actuator remain for accelerating and braking
SATURATION_FACTOR = 3.0
G_STANDARD = 9.81  # [m/s^2] sizes the actuator also when the FMU runs with gravity off


# -- FMU build ---------------------------------------------------------------------------------
def fmu_is_stale(fmu: Path) -> bool:
    """True if the .fmu is missing or older than build_fmu.py or any fmu_pendulum/*.py."""
    if not fmu.exists():
        return True
    sources = [REPO / "build_fmu.py", *sorted((REPO / "fmu_pendulum").rglob("*.py"))]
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


def make_controller(name: str, props, theta0: float, theta_ref: float, dt: float, u_max: float,
                    settle_time: float = 2.0, modal=None):
    """The default design of controller `name` for a step theta0 → theta_ref; (controller, info).

    settle_time [s]: the LQR designs' settling time; modal: (f1 [Hz], κ [m/(N m)]) of the FMU for
    "flex" (controllers.shaper.ShapedLQR) and "tipfb" (controllers.flex.FlexLQR); a body without
    a mode (f1 = inf, as at rigid fidelity) gets the rigid LQR."""
    has_mode = modal is not None and math.isfinite(modal[0]) and modal[1] != 0.0
    if name == "flex" and has_mode:
        ctrl = ShapedLQR(props, modal[0], theta_ref, dt, u_max, theta0=theta0,
                         settle_time=settle_time)
        info = {"f1": ctrl.f1, "taps": len(ctrl.taps), "K_theta": ctrl.K[0],
                "K_omega": ctrl.K[1], "K_z": ctrl.K[2], "band": ctrl.band}
    elif name == "tipfb" and has_mode:
        ctrl = FlexLQR(props, modal[0], modal[1], theta_ref, dt, u_max, theta0=theta0,
                       settle_time=settle_time)
        info = {"f1": ctrl.f1, "kappa": ctrl.kappa, **{f"K{i}": k for i, k in enumerate(ctrl.K)},
                "band": ctrl.band}
    elif name in ("flex", "tipfb"):
        ctrl, info = make_controller("lqr", props, theta0, theta_ref, dt, u_max, settle_time)
        info["no_mode"] = 1.0
    elif name == "pid":
        omega_c = bandwidth_from_torque_budget(props, theta0, theta_ref, u_max)
        gains = place_pid(props, theta_ref, omega_c)
        ctrl = PID(gains, dt, u_max)
        info = {"omega_c": omega_c, "kp": gains.kp, "ki": gains.ki, "kd": gains.kd,
                "tf": gains.tf, "tracking_time": ctrl.tracking_time}
    elif name == "lqr":
        ctrl = LQR(props, theta_ref, dt, u_max, theta0=theta0, settle_time=settle_time)
        info = {"K_theta": ctrl.K[0], "K_omega": ctrl.K[1], "K_z": ctrl.K[2],
                "feed_forward": ctrl.feed_forward(theta_ref), "band": ctrl.band}
    else:
        raise ValueError(f"unknown controller {name!r}, choose from {ALL_CONTROLLERS}")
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
    scene: str = DEFAULT_SCENE
    settle_time: float = 2.0        # [s] LQR design settling time
    flexible: bool = False          # record tip outputs, tip metrics, FMU replay, flexible plot
    replay: bool = True             # flexible scenes: replay the torque into the FMU

    @property
    def record(self) -> tuple:
        return FLEX_RECORD if self.flexible else ()


@dataclass
class ControllerRun:
    name: str
    fem: RunResult
    rigid: RunResult | None
    props: object
    u_max: float
    design: dict
    metrics: dict = field(default_factory=dict)
    ctrl: object = None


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
        modal = plant.modal_properties() if name in ("flex", "tipfb") else None
        ctrl, design = make_controller(name, props, theta0, cfg.setpoint, cfg.h * cfg.substeps,
                                       u_max, cfg.settle_time, modal)
    except Exception:
        plant.close()
        raise
    log(f"[{name}] m={props.mass:.6g} kg, I={props.inertia:.6g} kg m^2, l={props.l_com:.6g} m "
        f"(from the FMU's mesh), saturation {u_max:.4g} N m; design: "
        + ", ".join(f"{k}={v:.4g}" for k, v in design.items()))
    fem = run_closed_loop(plant, ctrl, cfg.setpoint, cfg.duration, cfg.h, cfg.substeps,
                          progress=cfg.progress, label=f"{name} FEM  ", record=cfg.record)
    run = ControllerRun(name, fem, None, props, u_max, design, ctrl=ctrl)
    if fem.status == INTERRUPTED:
        return run
    ctrl.reset()
    run.rigid = run_closed_loop(RigidPlant(props, theta0, omega0), ctrl, cfg.setpoint,
                                cfg.duration, cfg.h, cfg.substeps,
                                record=cfg.record)  # fast: no progress bar
    run.metrics = evaluate(run, cfg, theta0, omega0)
    if cfg.flexible:
        evaluate_flexible(run, cfg, log)
    return run


def evaluate_flexible(run: ControllerRun, cfg: Config, log=print):
    """Tip metrics of both loops (residual over the final min(1 s, duration/3)), the design
    margins, and (if cfg.replay) the open-loop FMU replay of the recorded torque, into
    run.metrics."""
    design = margins(run.ctrl) if hasattr(run.ctrl, "K") else {}
    for label, res in (("fem", run.fem), ("rigid", run.rigid)):
        if res is not None and len(res.data) > 1 and label in run.metrics:
            run.metrics[label].update(tip_metrics(res.data["time"], res.data["tip_deflection"],
                                                  min(RESIDUAL_WINDOW, cfg.duration / 3)))
            run.metrics[label].update(design)
    if cfg.replay and run.fem.status == COMPLETED and "fem" in run.metrics:
        t0 = time.perf_counter()
        run.metrics["fem"].update(replay_fmu(cfg.fmu, cfg.fmu_params, run.fem.data, cfg.h))
        log(f"[{run.name}] open-loop FMU replay of the recorded torque: "
            f"{time.perf_counter() - t0:.1f} s wall")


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
            for sig in [n for n in res.data.dtype.names if n not in ("time", "theta_ref")]:
                col = np.full(n, np.nan)
                col[:len(res.data)] = res.data[sig]
                cols.append((f"{r.name}_{loop}_{sig}", col))
    table = np.zeros(n, dtype=[(name, "f8") for name, _ in cols])
    for name, col in cols:
        table[name] = col
    return table


def metrics_rows(runs: list[ControllerRun], fmu_label: str = "FEM"):
    rows = []
    for r in runs:
        for loop, label in (("fem", fmu_label), ("rigid", "rigid ODE" if fmu_label != "FEM"
                                                  else "rigid")):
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
    fidelity = str(cfg.fmu_params.get("fidelity", "auto"))
    if cfg.plot and runs:
        png = cfg.out / "closed_loop.png"
        if cfg.flexible:
            plot_flexible(runs, cfg, png, fidelity)
        else:
            plot(runs, cfg, png)
        log(f"wrote {png}")
    rows = metrics_rows(runs, f"FMU {fidelity}" if cfg.flexible else "FEM")
    if rows:
        log("")
        log(format_table(rows, extra=FLEX_COLUMNS if cfg.flexible else
                         {"max|θ_FEM−θ_rigid| [rad]": "dev_theta",
                          "rigid replay max|Δθ| [rad]": "replay"}))
    log("")
    for text, ok in checks(runs) + (flex_checks(runs, fidelity) if cfg.flexible else []):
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
    ap.add_argument("--scene", choices=tuple(SCENES), default=DEFAULT_SCENE,
                    help="; ".join(f"{s.name}: {s.description}" for s in SCENES.values()))
    ap.add_argument("--controller", choices=("pid", "lqr", "flex", "tipfb", "both", "all"),
                    help="which controller(s) to run: flex = LQR with the moving-average input "
                         "shaper at f1, tipfb = LQR with tip-deflection feedback (unstable on the "
                         "soft FEM: spillover), both = pid and lqr, all = every one (default: the "
                         "scene's; steel: both, soft: lqr and flex)")
    ap.add_argument("--setpoint", type=float, help="θ_ref [rad] (default: the scene's; steel "
                                                   "π/2, soft 0.2)")
    ap.add_argument("--duration", type=float, help="simulated time [s] (default: the scene's; "
                                                   "steel 5, soft 3)")
    ap.add_argument("--dt", type=float, help="communication step [s] (default: the scene's; "
                                             "steel 0.01, soft 0.0025)")
    ap.add_argument("--substeps", type=int, default=1,
                    help="controller runs every SUBSTEPS communication steps (ZOH in between)")
    ap.add_argument("--u-max", type=float, default=None,
                    help=f"torque saturation [N m] (default: the scene's; steel "
                         f"{SATURATION_FACTOR:g}·m·g·ℓ of the FMU's mesh, about 5.8 N m; soft 1)")
    ap.add_argument("--no-replay", action="store_true",
                    help="flexible scenes: skip the open-loop FMU replay of the torque")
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
    fmu.add_argument("--scheme",
                     help="FMU parameter scheme (auto, em2, yoshida4, suzuki4); the FMU's "
                          "default auto picks the cheapest composition accurate enough per "
                          "step (README, \"The full model's integrator\")")
    fmu.add_argument("--param", type=_param, action="append", default=[], metavar="NAME=VALUE",
                     help="any FMU parameter, repeatable (e.g. --param theta0=0.1 "
                          "--param gravity=false)")
    ap.add_argument("--out", type=Path, default=REPO / "results", help="output folder")
    ap.add_argument("--no-plot", action="store_true", help="skip the PNG")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    return ap


def config_from_args(args) -> Config:
    scene = SCENES[args.scene]
    params = dict(scene.fmu_params)
    for name, flag in (("maxh", args.maxh), ("dt_max", args.dt_max),
                       ("fidelity", args.fidelity), ("order", args.order),
                       ("scheme", args.scheme)):
        if flag is not None:
            params[name] = flag
    params.update(dict(args.param))
    pick = lambda value, default: default if value is None else value
    names = {None: scene.controllers, "both": CONTROLLERS, "all": ALL_CONTROLLERS}
    return Config(controllers=names.get(args.controller, (args.controller,)),
                  setpoint=pick(args.setpoint, scene.setpoint),
                  duration=pick(args.duration, scene.duration), h=pick(args.dt, scene.h),
                  substeps=args.substeps, u_max=pick(args.u_max, scene.u_max), fmu=args.fmu,
                  fmu_params=params, out=args.out, rebuild=args.rebuild, plot=not args.no_plot,
                  progress=not args.no_progress, scene=scene.name,
                  settle_time=scene.settle_time, flexible=scene.flexible,
                  replay=not args.no_replay)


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
