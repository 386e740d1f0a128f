"""One controller's runs (FMU loop, rigid loop, replay, metrics) and the whole experiment; its
outputs are `controllers.experiment.report`'s."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..cosim.build import DEFAULT_FMU, REPO, ensure_fmu
from ..cosim.master import COMPLETED, INTERRUPTED, RunResult, run_closed_loop
from ..cosim.fmu_plant import FMUPlant
from ..cosim.plants import RigidPlant
from ..design.defaults import DESIGNS, make_controller, saturation_limit
from .flexible import FLEX_RECORD, evaluate_flexible
from .metrics import step_metrics
from .report import report


@dataclass
class Config:
    """Everything an experiment runs with.

    Parameters
    ----------
    controllers : tuple of str
        Design names, run in order.
    setpoint : float
        θ_ref [rad].
    duration : float
        Simulated time [s].
    h : float
        Communication step [s].
    substeps : int
        The controller samples every substeps·h.
    u_max : float or None
        Torque saturation [N m]; None: `controllers.design.defaults.saturation_limit`.
    fmu : pathlib.Path
        The .fmu file (built if stale).
    fmu_params : dict
        FMU parameters.
    out : pathlib.Path
        Output folder.
    rebuild : bool
        Rebuild the FMU first.
    plot : bool
        Write closed_loop.png.
    progress : bool
        Progress bar on stderr.
    scene : str
        Name of the experiment scene (for titles).
    settle_time : float
        LQR design settling time [s].
    flexible : bool
        Record tip outputs; tip metrics, FMU replay and the flexible plot.
    replay : bool
        Flexible scenes: replay the torque into the FMU.
    """

    controllers: tuple = ("pid", "lqr")
    setpoint: float = math.pi / 2
    duration: float = 5.0
    h: float = 0.01
    substeps: int = 1
    u_max: float | None = None
    fmu: Path = DEFAULT_FMU
    fmu_params: dict = field(default_factory=dict)
    out: Path = REPO / "results"
    rebuild: bool = False
    plot: bool = True
    progress: bool = True
    scene: str = "steel"
    settle_time: float = 2.0
    flexible: bool = False
    replay: bool = True

    @property
    def record(self) -> tuple:
        """The extra plant outputs each run records."""
        return FLEX_RECORD if self.flexible else ()


@dataclass
class ControllerRun:
    """One controller's loops and results.

    Parameters
    ----------
    name : str
        The design's name.
    fem : RunResult
        The loop with the FMU.
    rigid : RunResult or None
        The same controller on the rigid ODE (None if the FMU loop was interrupted).
    props : fmu_pendulum.rigid.RigidProperties
        m, I, ℓ, g read from the FMU.
    u_max : float
        Torque saturation [N m].
    design : dict
        The design's values (gains, ...).
    metrics : dict
        ``"fem"`` / ``"rigid"`` -> metrics of that loop.
    ctrl : object
        The controller.
    """

    name: str
    fem: RunResult
    rigid: RunResult | None
    props: object
    u_max: float
    design: dict
    metrics: dict = field(default_factory=dict)
    ctrl: object = None


def replay_rigid(props, data, theta0: float, omega0: float) -> np.ndarray:
    """The rigid ODE driven open loop by a run's recorded torque.

    Parameters
    ----------
    props : fmu_pendulum.rigid.RigidProperties
        Mass properties.
    data : ndarray
        The run's record; Mz[k] acts on [t_k, t_k+1) (zero-order hold).
    theta0, omega0 : float
        Initial state [rad], [rad/s].

    Returns
    -------
    ndarray, shape (len(data),)
        θ [rad] on the run's grid.
    """
    from fmu_pendulum.rigid import simulate

    th, _ = simulate(props, theta0, omega0, data["Mz"][:-1], data["time"])
    return th


def _design(plant, name: str, cfg: Config, designs):
    """Props, start, torque limit and the controller of `name` for the initialized plant."""
    props = plant.rigid_properties()
    theta0, omega0 = plant.initial_state()
    u_max = cfg.u_max if cfg.u_max is not None else saturation_limit(props)
    modal = plant.modal_properties() if designs[name].modal else None
    ctrl, design = make_controller(name, props, theta0, cfg.setpoint, cfg.h * cfg.substeps,
                                   u_max, cfg.settle_time, modal, designs)
    return props, (theta0, omega0), u_max, ctrl, design


def run_controller(name: str, cfg: Config, log=print, designs=None) -> ControllerRun:
    """Design controller `name` from the FMU's data, run it with the FMU and the rigid ODE.

    Parameters
    ----------
    name : str
        A key of `designs`.
    cfg : Config
        The experiment.
    log : callable
        Receives the design line.
    designs : dict, optional
        name -> `controllers.design.defaults.Design`; default `DESIGNS`.

    Returns
    -------
    ControllerRun
        With metrics, unless the FMU loop was interrupted.
    """
    designs = DESIGNS if designs is None else designs
    if name not in designs:
        raise ValueError(f"unknown controller {name!r}, choose from {tuple(designs)}")
    plant = FMUPlant(cfg.fmu, cfg.fmu_params, instance_name=f"pendulum_{name}")
    plant.initialize(0.0)
    try:
        props, (theta0, omega0), u_max, ctrl, design = _design(plant, name, cfg, designs)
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


def evaluate(run: ControllerRun, cfg: Config, theta0: float, omega0: float) -> dict:
    """Closed-loop metrics of both loops, their deviation and the open-loop replay check.

    Parameters
    ----------
    run : ControllerRun
        Both loops recorded.
    cfg : Config
        Set point and duration (the hold window is min(1 s, duration/5)).
    theta0, omega0 : float
        Initial state [rad], [rad/s] for the replay.

    Returns
    -------
    dict
        ``"fem"`` and ``"rigid"`` -> `step_metrics` of each completed loop; ``"fem"`` also has
        dev_theta [rad] and dev_Mz [N m] (max deviation FEM − rigid loop) and replay [rad]
        (max ``|θ_replay − θ_FEM|``).
    """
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


def run_experiment(cfg: Config, log=print, designs=None) -> tuple[list[ControllerRun], int]:
    """Run every controller of cfg, then `controllers.experiment.report.report`.

    Parameters
    ----------
    cfg : Config
    log : callable
        Receives each line of the log.
    designs : dict, optional
        name -> `controllers.design.defaults.Design`; default `DESIGNS`.

    Returns
    -------
    runs : list of ControllerRun
    code : int
        Exit status: 0 all completed, 1 a run failed, 130 interrupted.
    """
    cfg.out.mkdir(parents=True, exist_ok=True)
    ensure_fmu(cfg.fmu, cfg.rebuild, log)
    runs, code = [], 0
    for name in cfg.controllers:
        t0 = time.perf_counter()
        run = run_controller(name, cfg, log, designs)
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
    report(runs, cfg, log)
    return runs, code
