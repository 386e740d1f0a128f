"""Running a sweep: which configurations remain, serially or on Dask, each row recorded as its run
finishes."""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from .cluster import on_cluster
from .grid import SweepSpec
from .results import ResultStore, SweepProgress, columns_for, full_row, plot_summary
from .run import COMPLETED, after_retry, run_config


@dataclass
class SweepOutcome:
    """What a sweep did.

    Parameters
    ----------
    rows : dict
        key -> row of strings (from runs.csv) of this sweep's runs.
    ran, skipped, failed : int
        Runs made now, already recorded, failed.
    interrupted : bool
        Stopped by Ctrl-C.
    wall_time : float
        [s].
    csv, plot : pathlib.Path or None
        runs.csv and sweep.png.
    """

    rows: dict = field(default_factory=dict)
    ran: int = 0
    skipped: int = 0
    failed: int = 0
    interrupted: bool = False
    wall_time: float = 0.0
    csv: Path | None = None
    plot: Path | None = None


def _serial(todo, fmu_path, record):
    """Runs in this process, one after another, on this process's reused FMU instance."""
    for cfg in todo:
        row = run_config(cfg, str(fmu_path))
        if row["status"] != COMPLETED:
            row = after_retry(row, run_config(cfg, str(fmu_path), attempt=2))
        record(cfg, row)


def _record(cfg, row, store, progress, outcome):
    store.append(full_row(cfg, row))
    outcome.ran += 1
    ok = row["status"] == COMPLETED
    outcome.failed += 0 if ok else 1
    progress.update(ok)


def _pending(spec, runs, out, retry_failed):
    """The result store in out and the configurations it does not hold yet."""
    out.mkdir(parents=True, exist_ok=True)
    store = ResultStore(out, columns_for(spec.value_names()))
    done = store.done(retry_failed)
    return store, [c for c in runs if c["key"] not in done]


def run_sweep(spec: SweepSpec, fmu_path: Path, out: Path, workers: int | None = None,
              scheduler: str | None = None, serial: bool = False, retry_failed: bool = False,
              progress: bool = True, plot: bool = True, log=print) -> SweepOutcome:
    """Run every configuration of spec not yet recorded in out/runs.csv (`controllers.sweep`).

    Parameters
    ----------
    spec : controllers.sweep.grid.SweepSpec
        What to run.
    fmu_path : pathlib.Path
        The .fmu file.
    out : pathlib.Path
        Output folder (runs.csv, sweep.png).
    workers, scheduler : int, str, optional
        LocalCluster size (default one per core), or the address of an existing scheduler.
    serial : bool
        No Dask, everything in this process (the benchmark's baseline).
    retry_failed : bool
        Also re-run configurations recorded as failed.
    progress, plot : bool
        Progress on stderr; write sweep.png.
    log : callable
        Receives each line of the log.

    Returns
    -------
    SweepOutcome
    """
    runs = spec.runs()
    store, todo = _pending(spec, runs, out, retry_failed)
    outcome = SweepOutcome(skipped=len(runs) - len(todo), csv=store.path)
    log(f"sweep: {len(runs)} runs, {outcome.skipped} already in {store.path}, {len(todo)} to run")
    start = time.perf_counter()
    bar = SweepProgress(len(todo), enabled=progress)
    record = lambda cfg, row: _record(cfg, row, store, bar, outcome)
    try:
        if todo:
            if serial:
                _serial(todo, fmu_path, record)
            else:
                on_cluster(todo, fmu_path, record, workers, scheduler, log)
    except KeyboardInterrupt:
        outcome.interrupted = True
    finally:
        bar.close()
    outcome.wall_time = time.perf_counter() - start
    _summarize(outcome, store, spec, runs, out / "sweep.png" if plot else None)
    return outcome


def _summarize(outcome, store, spec, runs, png):
    """This sweep's recorded rows into the outcome, and the summary plot if png is a path."""
    keys = [c["key"] for c in runs]
    outcome.rows = {k: store.rows[k] for k in keys if k in store.rows}
    if png is not None and outcome.rows:
        outcome.plot = plot_summary(list(outcome.rows.values()), spec.grid, spec.samples, png)
