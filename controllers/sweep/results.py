"""Sweep results: the CSV written row by row, the progress bar, the summary plot.

`runs.csv` has a header and one row per finished run, appended and flushed (and fsync'ed) as
each run finishes, so a crash or Ctrl-C loses nothing that finished. Floats are written with
repr(), which round-trips float64 exactly (bit-identical comparisons work on the file). A
re-run reads the keys already present and skips them; if a row appears twice for a key (a
--retry-failed re-run), the last one counts.
"""
from __future__ import annotations

import csv
import io
import math
import os
import sys
import time
from pathlib import Path

from .run import COMPLETED, EXTRA, METRICS

STATUS_COLUMNS = ("status", "message", "attempts", "worker", "wall_time", "cpu_time",
                  "instantiations")


def columns_for(value_names: list[str]) -> list[str]:
    """Header of runs.csv.

    Parameters
    ----------
    value_names : list of str
        The recorded names (`controllers.sweep.grid.SweepSpec.value_names`).

    Returns
    -------
    list of str
        key, the recorded values, sample, seed, t_end, dt, status columns, then the metrics.
    """
    return (["key", *value_names, "sample", "seed", "t_end", "dt", *STATUS_COLUMNS, *METRICS,
             *EXTRA])


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


class ResultStore:
    """runs.csv in `folder`: existing rows are read (`rows`, key -> row of strings); `append`
    writes one row and flushes it to disk.

    Parameters
    ----------
    folder : path
        Where runs.csv is (created with its header if missing).
    columns : list of str
        The header; an existing file with another one is a ValueError.
    """

    def __init__(self, folder: Path, columns: list[str]):
        self.path = Path(folder) / "runs.csv"
        self.columns = list(columns)
        self.rows: dict[str, dict] = {}
        if self.path.exists() and self.path.stat().st_size > 0:
            self._read()
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with open(self.path, "w", newline="") as fh:
                csv.writer(fh).writerow(self.columns)

    def _read(self):
        with open(self.path, newline="") as fh:
            text = fh.read()
        reader = csv.reader(io.StringIO(text))
        header = next(reader, None)
        if header != self.columns:
            raise ValueError(f"{self.path} holds a sweep with other columns ({header}); this "
                             f"sweep writes {self.columns}: use another --out")
        for row in reader:
            if len(row) == len(header):  # a torn last line (process killed mid-write) is dropped
                self.rows[row[0]] = dict(zip(header, row))
        if text and not text.endswith("\n"):
            with open(self.path, "a") as fh:
                fh.write("\n")

    def done(self, retry_failed: bool = False) -> set[str]:
        """Keys recorded.

        Parameters
        ----------
        retry_failed : bool
            Only those that completed.

        Returns
        -------
        set of str
        """
        return {k for k, r in self.rows.items() if not retry_failed or r["status"] == COMPLETED}

    def append(self, row: dict):
        """Write one row and flush it to disk (fsync).

        Parameters
        ----------
        row : dict
            column -> value (missing columns are empty).
        """
        buf = io.StringIO()
        csv.writer(buf).writerow([_cell(row.get(c)) for c in self.columns])
        with open(self.path, "a", newline="") as fh:
            fh.write(buf.getvalue())
            fh.flush()
            os.fsync(fh.fileno())
        self.rows[row["key"]] = {c: _cell(row.get(c)) for c in self.columns}


def full_row(cfg: dict, result: dict) -> dict:
    """The CSV row of a run.

    Parameters
    ----------
    cfg : dict
        The configuration.
    result : dict
        The worker's row (`controllers.sweep.run.run_config`).

    Returns
    -------
    dict
        The recorded values plus the result.
    """
    row = dict(cfg["values"], key=cfg["key"], sample=cfg["sample"], seed=cfg["seed"],
               t_end=cfg["t_end"], dt=cfg["dt"])
    row.update(result)
    return row


class SweepProgress:
    """Progress on stderr: runs done/total, failures, elapsed and estimated time left. Redrawn in
    place on a terminal; otherwise one line per finished run at most every 5 s (and the last).

    Parameters
    ----------
    total : int
        Runs to do.
    stream : file, optional
        Default sys.stderr.
    enabled : bool
        Write anything at all.
    """

    def __init__(self, total: int, stream=None, enabled: bool = True):
        self.total, self.enabled = total, enabled and total > 0
        self.stream = sys.stderr if stream is None else stream
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.start, self.done, self.failed, self._last = time.perf_counter(), 0, 0, -math.inf

    def update(self, ok: bool):
        """Count one finished run.

        Parameters
        ----------
        ok : bool
            It completed.
        """
        self.done += 1
        self.failed += 0 if ok else 1
        if not self.enabled:
            return
        now = time.perf_counter()
        if not self.tty and now - self._last < 5.0 and self.done < self.total:
            return
        self._last = now
        elapsed = now - self.start
        eta = elapsed / self.done * (self.total - self.done)
        bar = "#" * int(30 * self.done / self.total)
        text = (f"sweep [{bar:<30}] {self.done}/{self.total} runs, {self.failed} failed, "
                f"{elapsed:.1f} s elapsed, ETA {eta:.0f} s")
        self.stream.write(("\r" + text) if self.tty else (text + "\n"))
        self.stream.flush()

    def close(self):
        """End the line on a terminal."""
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


# -- summary plot ------------------------------------------------------------------------------
def _num(text: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def plot_summary(rows: list[dict], grid: dict, samples: dict, path: Path, metric="settling_time"):
    """PNG summary of settling time [s] (NaN = did not settle or failed, drawn grey/omitted):
    Monte Carlo -> histogram plus scatter against each sampled name; a 2-D grid -> heat map
    (worst value over any further dimension); a 1-D grid -> line plot; one panel per controller
    if the controller is swept.

    Parameters
    ----------
    rows : list of dict
        Rows of runs.csv (strings).
    grid, samples : dict
        The sweep's grid and samples (`controllers.sweep.grid.SweepSpec`).
    path : pathlib.Path
        The PNG written.
    metric : str
        The column shown.

    Returns
    -------
    pathlib.Path or None
        path, or None without rows.
    """
    if not rows:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ctrls = list(dict.fromkeys(r["controller"] for r in rows))
    dims = [n for n in grid if n != "controller" and len(grid[n]) > 1]
    n_panels = len(samples) + 1 if samples else len(ctrls)
    fig, axes = plt.subplots(1, n_panels, figsize=(5.2 * n_panels, 4.2), squeeze=False)
    axes = axes[0]
    if samples:
        _plot_monte_carlo(axes, rows, ctrls, list(samples), metric)
    else:
        for ax, c in zip(axes, ctrls):
            _plot_grid(fig, ax, [r for r in rows if r["controller"] == c], c, grid, dims, metric)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plot_grid(fig, ax, sub, controller, grid, dims, metric):
    """One controller's panel of a grid sweep: heat map, line or bar by the swept dimensions."""
    if len(dims) >= 2:
        _heat_map(fig, ax, sub, grid, dims, metric)
    elif len(dims) == 1:
        _line(ax, sub, grid, dims[0], metric)
    else:
        ax.bar([controller], [_num(sub[0][metric])])
        ax.set_ylabel(f"{metric} [s]")
    ax.set_title(f"{controller.upper()}: {metric.replace('_', ' ')} [s]")


def _plot_monte_carlo(axes, rows, ctrls, names, metric):
    for c in ctrls:
        vals = [_num(r[metric]) for r in rows if r["controller"] == c]
        finite = [v for v in vals if math.isfinite(v)]
        axes[0].hist(finite, bins=max(5, min(30, len(finite) // 3 or 1)), alpha=0.6,
                     label=f"{c} ({len(finite)}/{len(vals)} settled)")
    axes[0].set_xlabel(f"{metric} [s]")
    axes[0].set_ylabel("runs")
    axes[0].legend(fontsize=8)
    for ax, name in zip(axes[1:], names):
        for c in ctrls:
            sub = [r for r in rows if r["controller"] == c]
            ax.scatter([_num(r[name]) for r in sub], [_num(r[metric]) for r in sub], s=12,
                       label=c)
        ax.set_xlabel(name)
        ax.set_ylabel(f"{metric} [s]")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)


def _heat_map(fig, ax, rows, grid, dims, metric):
    import numpy as np

    xs, ys = grid[dims[0]], grid[dims[1]]
    z = np.full((len(ys), len(xs)), np.nan)
    failed = np.zeros(z.shape, dtype=bool)
    for r in rows:
        i = [_cell(v) for v in ys].index(r[dims[1]])
        j = [_cell(v) for v in xs].index(r[dims[0]])
        v = _num(r[metric])
        failed[i, j] |= r["status"] != COMPLETED
        if r["status"] == COMPLETED and not math.isfinite(v):
            v = math.inf  # completed but never settled: worse than any settled run
        z[i, j] = v if math.isnan(z[i, j]) else max(z[i, j], v)
    shown = np.where(np.isinf(z), np.nan, z)
    import matplotlib

    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.8")
    im = ax.imshow(np.ma.masked_invalid(shown), origin="lower", aspect="auto", cmap=cmap)
    if z.size <= 150:  # values in the cells; white on the dark end of the colour map
        for (i, j), v in np.ndenumerate(z):
            text = "failed" if failed[i, j] else ("n.s." if math.isinf(v) else f"{v:.3g}")
            dark = math.isfinite(v) and im.norm(v) < 0.5
            ax.text(j, i, text, ha="center", va="center", fontsize=7,
                    color="w" if dark else "k")
    fig.colorbar(im, ax=ax, label=f"{metric} [s] (grey: failed or n.s. = not settled)")
    ax.set_xticks(range(len(xs)), [f"{v:.3g}" if isinstance(v, float) else str(v) for v in xs],
                  rotation=45, fontsize=8)
    ax.set_yticks(range(len(ys)), [f"{v:.3g}" if isinstance(v, float) else str(v) for v in ys],
                  fontsize=8)
    ax.set_xlabel(dims[0] + (f" (worst over {', '.join(dims[2:])})" if len(dims) > 2 else ""))
    ax.set_ylabel(dims[1])


def _line(ax, rows, grid, dim, metric):
    order = {_cell(v): i for i, v in enumerate(grid[dim])}
    rows = sorted(rows, key=lambda r: order.get(r[dim], 0))
    numeric = all(isinstance(v, (int, float)) for v in grid[dim])
    x = [_num(r[dim]) if numeric else r[dim] for r in rows]
    ax.plot(x, [_num(r[metric]) for r in rows], "o-")
    if numeric and min(x) > 0 and max(x) / min(x) > 100:
        ax.set_xscale("log")
    failed = [xi for xi, r in zip(x, rows) if r["status"] != COMPLETED]
    if failed:
        ax.plot(failed, [0] * len(failed), "rx", label="failed")
        ax.legend(fontsize=8)
    ax.set_xlabel(dim)
    ax.set_ylabel(f"{metric} [s]")
    ax.grid(alpha=0.3)
