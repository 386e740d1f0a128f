"""Flexible-scene parts of the experiment: tip metrics, open-loop FMU replay, checks.

Residual tip vibration (the issue's "residual after settling"): over the final `window` seconds
of the run (1 s, or a third of a shorter run; the hold, which must start after the 1e-3 rad
settling time: the experiment checks it), peak |δ − mean δ| and RMS (δ − mean δ) [m] of the recorded tip deflection δ. The mean is
removed because a static deflection is not vibration. The peak tip deflection is max |δ| over the
whole run.
"""
from __future__ import annotations

import math

import numpy as np

from .plants import FMUPlant

RESIDUAL_WINDOW = 1.0  # [s] the final stretch over which the residual vibration is measured
REPLAY_TOL = 1e-6      # issue 12: the open-loop replay reproduces θ [rad] and δ [m] to this
RATIO_MIN = 5.0        # issue 12: rigid-design residual / flexible-design residual at least this


def tip_metrics(t, tip, window: float = RESIDUAL_WINDOW) -> dict:
    """peak |δ| [m] over the run; residual peak |δ − mean| and RMS [m] over the final window;
    window_start [s]."""
    t, tip = np.asarray(t, float), np.asarray(tip, float)
    hold = t >= t[-1] - window - 1e-12
    dev = tip[hold] - tip[hold].mean()
    return {"tip_peak": float(np.abs(tip).max()), "tip_residual": float(np.abs(dev).max()),
            "tip_residual_rms": float(np.sqrt(np.mean(dev ** 2))),
            "window_start": float(t[hold][0])}


def replay_fmu(fmu, params: dict, data, h: float) -> dict:
    """Replay the recorded torque Mz[k] on [t_k, t_k + h) open loop into a fresh FMU instance
    with the same parameters (h [s]: the run's communication step, passed as the master did, not
    re-derived from the recorded times); max |Δθ| [rad] and max |Δδ| [m] against the run."""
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


def flex_checks(runs, fidelity: str) -> list[tuple[str, bool]]:
    """Acceptance checks of a flexible scene: (description, passed)."""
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
            and "tip_residual" in res.get("flex", {}):
        ratio = res["lqr"]["tip_residual"] / max(res["flex"]["tip_residual"], 1e-300)
        out.append((f"residual tip vibration rigid design / flexible design = {ratio:.3g} >= "
                    f"{RATIO_MIN:g}", ratio >= RATIO_MIN))
    return out
