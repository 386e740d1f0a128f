"""The experiment's outputs: closed_loop.csv (all runs on one time grid), closed_loop.png, the
metrics table and the acceptance checks."""
from __future__ import annotations

import numpy as np

from ..cosim.master import COMPLETED, write_csv
from .flexible import FLEX_COLUMNS, flex_checks
from .metrics import format_table
from .plotting import plot, plot_flexible


def combined_table(runs) -> np.ndarray:
    """All runs on the common time grid, for the CSV.

    Parameters
    ----------
    runs : list of controllers.experiment.run.ControllerRun

    Returns
    -------
    ndarray
        Structured array: time, theta_ref, then per controller and loop theta/omega/Mz (and the
        recorded extras), columns ``<ctrl>_<fem|rigid>_<signal>``; NaN past a run that stopped.
    """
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


def metrics_rows(runs, fmu_label: str = "FEM"):
    """Rows of the metrics table.

    Parameters
    ----------
    runs : list of controllers.experiment.run.ControllerRun
    fmu_label : str
        Label of the FMU loop ("FEM", or "FMU <fidelity>" in flexible scenes).

    Returns
    -------
    list of (str, dict)
        (``"<NAME> <loop>"``, metrics) of each loop with step metrics.
    """
    rows = []
    for r in runs:
        for loop, label in (("fem", fmu_label), ("rigid", "rigid ODE" if fmu_label != "FEM"
                                                  else "rigid")):
            m = r.metrics.get(loop)
            if m and "rise_time" in m:
                rows.append((f"{r.name.upper()} {label}", m))
    return rows


def checks(runs, tol: float = 1e-3) -> list[tuple[str, bool]]:
    """The acceptance checks of the experiment.

    Parameters
    ----------
    runs : list of controllers.experiment.run.ControllerRun
    tol : float
        Bound [rad] on the steady-state error and the replay deviation.

    Returns
    -------
    list of (str, bool)
        (description, passed).
    """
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


def _csv_comments(runs, cfg) -> list[str]:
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
    return comments


def report(runs, cfg, log=print):
    """Write closed_loop.csv and closed_loop.png, log the metrics table and the checks.

    Parameters
    ----------
    runs : list of controllers.experiment.run.ControllerRun
    cfg : controllers.experiment.run.Config
        Output folder, plot switch, scene kind.
    log : callable
        Receives each line.
    """
    csv_path = cfg.out / "closed_loop.csv"
    write_csv(csv_path, combined_table(runs), _csv_comments(runs, cfg))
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
