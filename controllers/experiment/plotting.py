"""Figures of the experiment: `plot` (the default experiment's θ / torque / error panels) and
`plot_flexible` (flexible scenes: θ, torque, tip deflection and its spectrum with f1 marked)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot(runs, cfg, path: Path):
    """The default figure: per controller θ, torque and ``|error|`` of the FEM and rigid loops.

    Parameters
    ----------
    runs : list of controllers.experiment.run.ControllerRun
        One column each.
    cfg : controllers.experiment.run.Config
        For the titles.
    path : pathlib.Path
        The PNG written.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(3, len(runs), figsize=(6.5 * len(runs), 8.5), sharex=True,
                             squeeze=False)
    for j, r in enumerate(runs):
        _plot_column(axes[:, j], r, cfg)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_column(axes, r, cfg):
    """θ, torque and error panels of one controller's loops."""
    ax_th, ax_mz, ax_dev = axes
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


def tip_spectrum(t, tip, t_start: float):
    """One-sided amplitude spectrum of δ − mean over t >= t_start (Hann window, amplitude
    corrected).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Time [s], evenly spaced.
    tip : ndarray, shape (n,)
        Tip deflection δ [m].
    t_start : float
        Start of the window [s].

    Returns
    -------
    f : ndarray
        Frequencies [Hz].
    amplitude : ndarray
        Amplitudes [m] (empty with fewer than 4 samples).
    """
    sel = t >= t_start
    x = tip[sel] - tip[sel].mean()
    if len(x) < 4:
        return np.zeros(0), np.zeros(0)
    w = np.hanning(len(x))
    amp = 2.0 * np.abs(np.fft.rfft(x * w)) / w.sum()
    return np.fft.rfftfreq(len(x), t[1] - t[0]), amp


def plot_flexible(runs, cfg, path: Path, fidelity: str = "full"):
    """Flexible scenes: θ, torque, tip deflection δ [mm] per controller (FMU loop), and the
    amplitude spectrum of δ over the residual window with the FMU's f1 marked.

    Parameters
    ----------
    runs, cfg, path
        As `plot`; the runs carry the tip metrics of `controllers.experiment.flexible`.
    fidelity : str
        The FMU's fidelity, for the labels.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(9, 11))
    _flexible_traces(axes, runs, fidelity)
    _flexible_labels(axes, runs, cfg, fidelity)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _flexible_traces(axes, runs, fidelity):
    """The curves of `plot_flexible`: per run θ, torque, δ and its spectrum; f1 marked."""
    ax_th, ax_mz, ax_tip, ax_sp = axes
    f1 = None
    for r in runs:
        d = r.fem.data
        lab = f"{r.name.upper()} (FMU {fidelity})"
        ax_th.plot(d["time"], d["theta"], lw=1.5, label=lab)
        ax_mz.step(d["time"], d["Mz"], where="post", lw=1.2, label=lab)
        ax_tip.plot(d["time"], 1e3 * d["tip_deflection"], lw=1.0, label=lab)
        m = r.metrics.get("fem", {})
        if "window_start" in m:
            f, a = tip_spectrum(d["time"], d["tip_deflection"], m["window_start"])
            ax_sp.semilogy(f, 1e3 * a + 1e-12, lw=1.2, label=f"{lab}, t ≥ {m['window_start']:g} s")
        f1 = r.design.get("f1", f1)
    ax_th.plot(runs[0].fem.data["time"], runs[0].fem.data["theta_ref"], color="0.5", ls=":",
               lw=1, label="θ_ref")
    for s in (-1, 1):
        ax_mz.axhline(s * runs[0].u_max, color="r", lw=0.8, ls=":")
    if f1 is not None:
        ax_sp.axvline(f1, color="k", ls="--", lw=0.8, label=f"f1 = {f1:.2f} Hz (FMU)")


def _flexible_labels(axes, runs, cfg, fidelity):
    """Title, axis labels, limits, grid and legends of `plot_flexible`."""
    ax_th, ax_mz, ax_tip, ax_sp = axes
    ax_th.set_title(f"scene {cfg.scene}: θ 0 → {cfg.setpoint:g} rad, saturation "
                    f"±{runs[0].u_max:.3g} N m, full FEM in the loop" if fidelity == "full"
                    else f"scene {cfg.scene}, FMU fidelity {fidelity}")
    ax_th.set_ylabel("θ [rad]")
    ax_mz.set_ylabel("Mz [N m]")
    ax_tip.set_ylabel("tip deflection δ [mm]")
    ax_tip.set_xlabel("time [s]")
    ax_sp.set_xlabel("frequency [Hz]")
    ax_sp.set_ylabel("|δ| spectrum [mm]")
    ax_sp.set_ylim(1e-7, None)
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
