"""Flexible-scene parts of the experiment: tip metrics, design margins, FMU replay, checks.

Residual tip vibration: over the final `RESIDUAL_WINDOW` seconds of the run (or a third of a
shorter run; the hold, which must start after the 1e-3 rad settling time: `flex_checks` checks
it), peak ``|δ − mean δ|`` and RMS (δ − mean δ) [m] of the recorded tip deflection δ. The mean
is removed because a static deflection is not vibration. The peak tip deflection is max ``|δ|``
over the whole run. The tip settling time is the time after which ``|δ − mean δ|`` (the same
mean) stays below TIP_SETTLE_FRACTION of the peak tip deflection.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..cosim.master import COMPLETED
from ..cosim.fmu_plant import FMUPlant
from ..design.margins import margins

# outputs recorded per step in flexible scenes (controllers.cosim.master.run_closed_loop `record`)
FLEX_RECORD = ("tip_deflection", "root_strain")
RESIDUAL_WINDOW = 1.0  # [s] the final stretch over which the residual vibration is measured
REPLAY_TOL = 1e-6      # the open-loop replay reproduces θ [rad] and δ [m] to this
RATIO_MIN = 5.0        # rigid-design residual / shaped-design residual at least this
TIP_SETTLE_FRACTION = 0.02  # the tip has settled once |δ − mean δ| stays below this × peak |δ|
# extra columns of the flexible scenes' table: header -> metric key (or (key, format))
FLEX_COLUMNS = {"peak |δ| [m]": "tip_peak", "residual δ pk [m]": "tip_residual",
                "residual δ rms [m]": "tip_residual_rms",
                "tip settles [s]": ("tip_settling_time", "{:.3f}"),
                "GM [dB]": ("gain_margin_db", "{:.1f}"),
                "PM [deg]": ("phase_margin_deg", "{:.1f}"),
                "min|1+L|": ("stability_margin", "{:.2f}"),
                "replay max|Δθ| [rad]": "replay_theta", "replay max|Δδ| [m]": "replay_tip"}


def tip_metrics(t, tip, window: float = RESIDUAL_WINDOW) -> dict:
    """Peak and residual tip deflection of a run.

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s].
    tip : array_like, shape (n,)
        Tip deflection δ [m].
    window : float
        The final stretch [s] over which the residual is taken.

    Returns
    -------
    dict
        tip_peak: max ``|δ|`` over the run [m]; tip_residual, tip_residual_rms: peak
        ``|δ − mean|`` and RMS over the window [m]; window_start [s]; tip_settling_time: the
        time [s] after which ``|δ − mean|`` stays below TIP_SETTLE_FRACTION × tip_peak (inf:
        not within the run).
    """
    t, tip = np.asarray(t, float), np.asarray(tip, float)
    hold = t >= t[-1] - window - 1e-12
    mean = tip[hold].mean()
    dev = tip[hold] - mean
    peak = float(np.abs(tip).max())
    outside = np.flatnonzero(np.abs(tip - mean) >= TIP_SETTLE_FRACTION * peak)
    if peak == 0.0 or outside.size == 0:
        settle = float(t[0])
    elif outside[-1] + 1 < t.size:
        settle = float(t[outside[-1] + 1])
    else:
        settle = math.inf
    return {"tip_peak": peak, "tip_residual": float(np.abs(dev).max()),
            "tip_residual_rms": float(np.sqrt(np.mean(dev ** 2))),
            "window_start": float(t[hold][0]), "tip_settling_time": settle}


def replay_fmu(fmu, params: dict, data, h: float) -> dict:
    """Replay a run's recorded torque open loop into a fresh FMU instance.

    Parameters
    ----------
    fmu : str or path
        The .fmu file.
    params : dict
        The run's FMU parameters.
    data : ndarray
        The run's record with theta and tip_deflection; Mz[k] acts on [t_k, t_k + h).
    h : float
        The run's communication step [s], passed as the master did (not re-derived from the
        recorded times, which differ from it by round-off).

    Returns
    -------
    dict
        replay_theta: max ``|Δθ|`` [rad]; replay_tip: max ``|Δδ|`` [m] against the run.
    """
    plant = FMUPlant(fmu, params, instance_name="pendulum_replay")
    plant.initialize(float(data["time"][0]))
    try:
        th = np.empty(len(data))
        tip = np.empty(len(data))
        th[0], tip[0] = plant.outputs()[0], plant.extra_outputs(["tip_deflection"])[0]
        for k in range(len(data) - 1):
            plant.step(float(data["Mz"][k]), float(data["time"][k]), h)
            th[k + 1] = plant.outputs()[0]
            tip[k + 1] = plant.extra_outputs(["tip_deflection"])[0]
    finally:
        plant.close()
    return {"replay_theta": float(np.abs(th - data["theta"]).max()),
            "replay_tip": float(np.abs(tip - data["tip_deflection"]).max())}


def evaluate_flexible(run, cfg, log=print):
    """Add the tip metrics, the design margins and the FMU replay to run.metrics.

    Parameters
    ----------
    run : controllers.experiment.run.ControllerRun
        Its loops recorded tip_deflection.
    cfg : controllers.experiment.run.Config
        Duration (the residual window is min(`RESIDUAL_WINDOW`, duration/3)), the FMU and its
        parameters, and whether to replay.
    log : callable
        Receives the replay's wall time.
    """
    design = margins(run.ctrl) if hasattr(run.ctrl, "loop_at_input") else {}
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


def flex_checks(runs, fidelity: str) -> list[tuple[str, bool]]:
    """Acceptance checks of a flexible scene.

    Parameters
    ----------
    runs : list of controllers.experiment.run.ControllerRun
    fidelity : str
        The FMU's fidelity (at ``rigid`` the tip must not move).

    Returns
    -------
    list of (str, bool)
        (description, passed); the residual ratio of ``lqr`` over ``shaped`` if both ran.
    """
    out = []
    res = {r.name: r.metrics.get("fem", {}) for r in runs}
    for r in runs:
        m = res[r.name]
        if "tip_residual" not in m:
            continue
        settled = m.get("settling_time_tol", math.nan)
        out.append((f"{r.name}: settled to 1e-3 rad at {settled:.3f} s, before the residual "
                    f"window from {m['window_start']:.3f} s", settled <= m["window_start"]))
        if fidelity == "rigid":
            out.append((f"{r.name}: rigid FMU fidelity, no tip vibration (peak |δ| "
                        f"{m['tip_peak']:.1e} m)", m["tip_peak"] == 0.0))
        if "replay_theta" in m:
            out.append((f"{r.name}: FMU replay of the torque reproduces θ ({m['replay_theta']:.1e}"
                        f" rad) and δ ({m['replay_tip']:.1e} m) to {REPLAY_TOL:g}",
                        max(m["replay_theta"], m["replay_tip"]) <= REPLAY_TOL))
    if fidelity != "rigid" and "tip_residual" in res.get("lqr", {}) \
            and "tip_residual" in res.get("shaped", {}):
        ratio = res["lqr"]["tip_residual"] / max(res["shaped"]["tip_residual"], 1e-300)
        out.append((f"residual tip vibration rigid design / shaped design = {ratio:.3g} >= "
                    f"{RATIO_MIN:g}", ratio >= RATIO_MIN))
    return out
