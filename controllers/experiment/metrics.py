"""Closed-loop step metrics of a recorded run.

Rise time, overshoot and settling time come from `control.step_info` applied to the response
shifted to start at 0 with the step size as final value (so the 10–90 % rise and the 2 % band are
relative to the commanded step, not to wherever the run happened to end). Steady-state error is
the largest ``|θ − θ_ref|`` over the final hold window, which is stricter than the last sample
alone.
"""
from __future__ import annotations

import math

import control
import numpy as np

METRIC_COLUMNS = (  # (key, header, unit, format)
    ("rise_time", "rise", "s", "{:.3f}"),
    ("overshoot", "overshoot", "%", "{:.2f}"),
    ("settling_time", "settle 2%", "s", "{:.3f}"),
    ("settling_time_tol", "settle 1e-3", "s", "{:.3f}"),
    ("steady_state_error", "ss error", "rad", "{:.2e}"),
    ("peak_torque", "peak |Mz|", "N m", "{:.3f}"),
)


def step_metrics(t, theta, Mz, theta_ref: float, hold_window: float = 1.0,
                 tol: float = 1e-3, settling_threshold: float = 0.02) -> dict:
    """Metrics of a step from theta[0] to the constant theta_ref.

    Parameters
    ----------
    t, theta, Mz : array_like, shape (n,)
        Time [s], angle [rad], torque [N m].
    theta_ref : float
        Set point [rad].
    hold_window : float
        The final stretch [s] over which the steady-state error is taken.
    tol : float
        Band [rad] for ``settling_time_tol``, the time after which ``|θ − θ_ref|`` ≤ tol for
        good.
    settling_threshold : float
        Relative band of ``settling_time`` (2 %).

    Returns
    -------
    dict
        rise_time, overshoot [%], settling_time, settling_time_tol [s] (NaN if the run never
        settles; rise, overshoot and settling NaN if it never reaches 90 % of the step),
        steady_state_error [rad], peak_torque [N m].
    """
    t, theta, Mz = (np.asarray(a, dtype=float) for a in (t, theta, Mz))
    step = theta_ref - theta[0]
    if step == 0.0:
        raise ValueError("the run starts at the setpoint: no step to measure")
    y = (theta - theta[0]) / step  # normalised so that the sign of the step does not matter
    try:
        info = control.step_info(y, t, yfinal=1.0, SettlingTimeThreshold=settling_threshold)
    except IndexError:  # python-control cannot cope with a response that never reaches 90 %
        info = {"RiseTime": math.nan, "Overshoot": math.nan, "SettlingTime": math.nan}
    err = np.abs(theta - theta_ref)
    hold = t >= t[-1] - hold_window
    t_tol = _settled_at(t, err, tol)
    return {
        "rise_time": float(info["RiseTime"]),
        "overshoot": float(info["Overshoot"]),
        "settling_time": float(info["SettlingTime"]),
        "settling_time_tol": float(t_tol - t[0]),
        "steady_state_error": float(err[hold].max()),
        "peak_torque": float(np.abs(Mz).max()),
    }


def _settled_at(t, err, tol):
    """The first time from which err <= tol for good (NaN if the last sample is outside)."""
    outside = np.nonzero(err > tol)[0]
    if len(outside) == 0:
        return t[0]
    if outside[-1] == len(t) - 1:
        return math.nan
    return t[outside[-1] + 1]


def format_table(rows: list[tuple[str, dict]], extra: dict[str, str] | None = None) -> str:
    """Plain-text table of metrics.

    Parameters
    ----------
    rows : list of (str, dict)
        One row per (label, metrics dict); the dicts have every `METRIC_COLUMNS` key.
    extra : dict, optional
        Further columns: {header: key} (formatted with {:.2e}) or {header: (key, format)};
        "-" where a row lacks the key.

    Returns
    -------
    str
    """
    extra = extra or {}
    headers = ["run"] + [f"{h} [{u}]" for _, h, u, _ in METRIC_COLUMNS] + list(extra)
    body = []
    for label, m in rows:
        cells = [label] + [fmt.format(m[k]) for k, _, _, fmt in METRIC_COLUMNS]
        for spec in extra.values():
            k, fmt = (spec, "{:.2e}") if isinstance(spec, str) else spec
            cells.append(fmt.format(m[k]) if k in m else "-")
        body.append(cells)
    widths = [max(len(r[i]) for r in [headers] + body) for i in range(len(headers))]
    line = lambda cells: "| " + " | ".join(c.rjust(w) for c, w in zip(cells, widths)) + " |"
    sep = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
    return "\n".join([line(headers), sep] + [line(r) for r in body])
