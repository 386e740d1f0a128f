"""Sweeps: many closed-loop experiments at once, on Dask.

    python -m controllers.sweep --controller pid,lqr --sweep gain_scale=0.5:2:4 \\
        --sweep r_head=0.05,0.06,0.07 --fidelity reduced --t-end 5 --out results/sweep

Every run is the experiment of `controllers.experiment` for one configuration (one controller,
FMU in the loop and the same controller on the rigid ODE as reference); see
`controllers.sweep_grid` for what can be swept or sampled and `controllers.sweep_run` for a run.

Execution: by default a `dask.distributed.LocalCluster` with `--workers` single-threaded worker
processes (one FMU instance per process: instances in threads of one process would share the
GIL), started and stopped here; `--scheduler ADDRESS` uses an existing cluster instead. The FMU
file is shipped to the workers (a worker plugin holding its bytes), so workers need the Python
environment (this package, ngsolve, fmpy, pythonfmu) but no shared file system.

Results: <out>/runs.csv, one row per run appended as each run finishes; <out>/sweep.png, the
summary plot; <out>/sweep.json, the command's specification. A failed run (FMU refused or
crashed) is retried once on a fresh FMU instance and recorded with its reason; a run whose worker
died is re-queued by the Dask scheduler (up to `distributed.scheduler.allowed-failures` worker
deaths, default 3, then recorded as crashed). Re-running the same command with the same --out
runs only what is not recorded yet. Ctrl-C stops: finished rows stay, running ones are dropped.

Exit status: 0 all recorded runs completed, 1 some failed, 2 bad input, 130 Ctrl-C.
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # before numpy is imported: one thread per process

import argparse
import json
import sys
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from .experiment import DEFAULT_FMU, REPO, ensure_fmu
from .sweep_grid import SpecError, SweepSpec, fmu_name_table, model_digest, \
    split_assignment
from .sweep_results import ResultStore, SweepProgress, columns_for, full_row, plot_summary
from .sweep_run import COMPLETED, CRASHED, FMUShipment, IgnoreSigint, code_digest, dask_task, \
    release_process_fmu, run_config, worker_environment

# imported by each LocalCluster worker at start-up (in parallel), not in its first run
PRELOAD = ("controllers.experiment", "controllers.sweep_run")
WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
# Dask's Nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536, which also switches off glibc's
# adaptive mmap threshold: every array above 128 KiB is then mmap'ed and unmapped again, and a
# reduced-fidelity run costs 12 % more CPU than in a plain process (0.487 s vs 0.437 s measured,
# reproduced by setting the variable on a serial run). Workers started here run with glibc's
# defaults, like the serial baseline.
NANNY_MALLOC_TRIM = "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_"
# Background work of each worker that only feeds the dashboard (off) or guards memory limits a
# 5 s experiment does not approach: the statistical profiler samples the running thread every
# 10 ms, the event-loop tick fires every 20 ms and the memory monitor every 100 ms, each taking
# the GIL from the running experiment.
QUIET_WORKERS = {"distributed.worker.profile.enabled": False,
                 "distributed.admin.tick.interval": "500ms",
                 "distributed.worker.memory.monitor-interval": "1s"}


@dataclass
class SweepOutcome:
    """What a sweep did: rows of this sweep's runs (key -> row of strings, from runs.csv),
    how many it ran now, skipped (already recorded) and failed, and whether it was interrupted."""

    rows: dict = field(default_factory=dict)
    ran: int = 0
    skipped: int = 0
    failed: int = 0
    interrupted: bool = False
    wall_time: float = 0.0
    csv: Path | None = None
    plot: Path | None = None


def default_workers() -> int:
    """One worker per core this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def local_cluster(n_workers: int):
    """LocalCluster of n single-threaded worker processes, one BLAS/OpenMP thread each (NGSolve
    is pinned to one thread by the model itself). They import PRELOAD when they start and do
    not run Dask's statistical profiler (it samples the running thread every 10 ms and only
    feeds the dashboard, which is off). Workers are spawned processes: they inherit this
    process's environment (PYTHONPATH included, also passed explicitly) and its sys.path."""
    import dask
    from distributed import LocalCluster

    env = dict(WORKER_ENV)
    if os.environ.get("PYTHONPATH"):
        env["PYTHONPATH"] = os.environ["PYTHONPATH"]
    # spawned workers inherit this process's environment, where an earlier default Nanny in
    # this process has put the variable (Nanny.start does os.environ.update)
    os.environ.pop("MALLOC_TRIM_THRESHOLD_", None)
    with dask.config.set({NANNY_MALLOC_TRIM: None, **QUIET_WORKERS}):  # read by each Nanny
        return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                            dashboard_address=None, env=env, silence_logs=40,
                            preload=list(PRELOAD), config=QUIET_WORKERS)


def _serial(todo, fmu_path, store, progress, outcome):
    """Runs in this process, one after another, on this process's reused FMU instance."""
    for cfg in todo:
        row = run_config(cfg, str(fmu_path))
        if row["status"] != COMPLETED:
            row = after_retry(row, run_config(cfg, str(fmu_path), attempt=2))
        _record(cfg, row, store, progress, outcome)


def after_retry(first: dict, second: dict) -> dict:
    """The row recorded for a retried run: the second attempt's, keeping the first's reason."""
    row = dict(second, attempts=2)
    if first.get("message") != second.get("message"):
        note = f"attempt 1 {first['status']}: {first.get('message', '')}"
        row["message"] = f"{second['message']} ({note})" if second.get("message") else note
    return row


def _record(cfg, row, store, progress, outcome):
    store.append(full_row(cfg, row))
    outcome.ran += 1
    ok = row["status"] == COMPLETED
    outcome.failed += 0 if ok else 1
    progress.update(ok)


def _distributed(todo, fmu_path, client, store, progress, outcome):
    """Submit every run, record each as it finishes, resubmit a failed first attempt once."""
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    token = uuid.uuid4().hex[:8]  # this invocation's plugin and task keys on a shared cluster
    plugin = FMUShipment(Path(fmu_path).read_bytes(), model_digest(fmu_path), token)
    client.register_plugin(plugin, name=plugin.name)
    cfgs = {}

    def submit(cfg, attempt, first=None):
        fut = client.submit(dask_task, cfg, plugin.name, attempt, pure=False,
                            key=f"sweep-{token}-{cfg['key']}-{attempt}")
        cfgs[fut.key] = (cfg, attempt, first)
        return fut

    pending = as_completed([submit(cfg, 1) for cfg in todo])
    try:
        for fut in pending:
            cfg, attempt, first = cfgs.pop(fut.key)
            try:
                row = fut.result()
            except KilledWorker as exc:  # it took down allowed-failures workers: no retry
                row = _crash_row(cfg, attempt, f"worker died running it, not retried: {exc}")
                attempt = 2
            except Exception as exc:
                row = _crash_row(cfg, attempt, f"{type(exc).__name__}: {exc}")
            fut.release()
            if row["status"] != COMPLETED and attempt == 1:
                pending.add(submit(cfg, 2, row))
                continue
            _record(cfg, after_retry(first, row) if first else row, store, progress, outcome)
    finally:
        left = [f for f in pending.futures] if hasattr(pending, "futures") else []
        if left:
            client.cancel(left)
        try:
            client.unregister_worker_plugin(plugin.name)
        except Exception:
            pass


def _crash_row(cfg, attempt, message):
    return {"key": cfg["key"], "status": CRASHED, "message": " ".join(message.split()),
            "attempts": attempt}


def run_sweep(spec: SweepSpec, fmu_path: Path, out: Path, workers: int | None = None,
              scheduler: str | None = None, serial: bool = False, retry_failed: bool = False,
              progress: bool = True, plot: bool = True, log=print) -> SweepOutcome:
    """Run every configuration of spec not yet recorded in out/runs.csv; see the module doc.

    workers: LocalCluster size (default one per core); scheduler: address of an existing
    cluster; serial: no Dask, everything in this process (the benchmark's baseline).
    """
    runs = spec.runs()
    out.mkdir(parents=True, exist_ok=True)
    store = ResultStore(out, columns_for(spec.value_names()))
    done = store.done(retry_failed)
    todo = [c for c in runs if c["key"] not in done]
    outcome = SweepOutcome(skipped=len(runs) - len(todo), csv=store.path)
    log(f"sweep: {len(runs)} runs, {outcome.skipped} already in {store.path}, {len(todo)} to run")
    start = time.perf_counter()
    bar = SweepProgress(len(todo), enabled=progress)
    try:
        if not todo:
            pass
        elif serial:
            _serial(todo, fmu_path, store, bar, outcome)
        else:
            _on_cluster(todo, fmu_path, store, bar, outcome, workers, scheduler, log)
    except KeyboardInterrupt:
        outcome.interrupted = True
    finally:
        bar.close()
    outcome.wall_time = time.perf_counter() - start
    keys = [c["key"] for c in runs]
    outcome.rows = {k: store.rows[k] for k in keys if k in store.rows}
    if plot and outcome.rows:
        outcome.plot = plot_summary(list(outcome.rows.values()), spec.grid, spec.samples,
                                    out / "sweep.png")
    return outcome


def _on_cluster(todo, fmu_path, store, bar, outcome, workers, scheduler, log):
    from distributed import Client

    cluster = None
    if scheduler is None:
        n = workers or default_workers()
        log(f"starting a LocalCluster of {n} single-threaded worker processes")
        cluster = local_cluster(n)
        client = Client(cluster)
        client.register_plugin(IgnoreSigint(), name=IgnoreSigint.name)
    else:
        client = Client(scheduler, timeout="30s")
    try:
        _check_workers(client, log)
        _distributed(todo, fmu_path, client, store, bar, outcome)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _check_workers(client, log):
    """Log the workers; warn about multi-threaded workers and other controller code."""
    workers = client.scheduler_info().get("workers", {})
    envs = client.run(worker_environment)
    paths = sorted({w["controllers"] for w in envs.values()})
    log(f"scheduler {client.scheduler.address}, {len(workers)} workers, importing "
        f"controllers from {', '.join(paths)}")
    threads = sorted({w.get("nthreads", 1) for w in workers.values()})
    if max(threads, default=1) > 1:
        log(f"warning: workers with {threads} threads run that many FMU instances per process, "
            "which share the GIL; start workers with --nthreads 1")
    trimmed = sorted({str(w.get("malloc_trim")) for w in envs.values() if w.get("malloc_trim")})
    if trimmed:
        log(f"warning: workers run with MALLOC_TRIM_THRESHOLD_={', '.join(trimmed)} (Dask's "
            "Nanny default), which costs about 12 % CPU per run here; unset it in "
            "distributed.nanny.pre-spawn-environ (see the README)")
    mine = code_digest()
    other = sorted({w["code"] for w in envs.values()} - {mine})
    if other:
        log(f"warning: workers run other controllers code ({', '.join(other)}) than this "
            f"client ({mine}); install the same version on the workers")


# -- CLI ---------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python -m controllers.sweep",
        description="Many closed-loop experiments (controller + FEM pendulum FMU, rigid ODE as "
                    "reference) over a grid or Monte Carlo samples of FMU parameters and "
                    "controller settings, on Dask. Writes OUT/runs.csv (one row per run), "
                    "OUT/sweep.png and OUT/sweep.json.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--controller", default="pid",
                    help="controller(s): pid, lqr, or a list pid,lqr (swept)")
    ap.add_argument("--sweep", action="append", default=[], metavar="NAME=VALUES",
                    help="sweep NAME over a list a,b,c or lo:hi:n (n points); any FMU parameter "
                         "(E, rho, r_head, maxh, dt_max, ...) or controller setting (gain_scale, "
                         "u_max [N m], sat_factor, setpoint [rad]); repeatable, full factorial")
    ap.add_argument("--sample", action="append", default=[], metavar="NAME=DIST",
                    help="Monte Carlo: NAME drawn from normal(mu,sigma), uniform(a,b) or "
                         "lognormal(mu,sigma); repeatable; needs --samples and --seed")
    ap.add_argument("--samples", type=int, default=0, help="number of Monte Carlo samples")
    ap.add_argument("--seed", type=int, default=None, help="seed of the Monte Carlo draws")
    ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                    help="a fixed FMU parameter or controller setting for every run")
    ap.add_argument("--fidelity", default="reduced", help="FMU fidelity: reduced, full, rigid")
    ap.add_argument("--t-end", type=float, default=5.0, help="experiment duration [s]")
    ap.add_argument("--dt", type=float, default=0.01, help="communication step [s]")
    ap.add_argument("--workers", type=int, default=None,
                    help="LocalCluster worker processes (default: one per core)")
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="attach to an existing Dask scheduler (tcp://host:8786) instead")
    ap.add_argument("--serial", action="store_true", help="no Dask: run in this process")
    ap.add_argument("--fmu", type=Path, default=DEFAULT_FMU,
                    help="FMU path; built with build_fmu.py if missing or stale")
    ap.add_argument("--out", type=Path, default=REPO / "results" / "sweep", help="output folder")
    ap.add_argument("--retry-failed", action="store_true",
                    help="also re-run configurations recorded as failed")
    ap.add_argument("--no-plot", action="store_true", help="skip sweep.png")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    return ap


def spec_from_args(args, fmu: Path) -> SweepSpec:
    """SweepSpec of the parsed arguments; SpecError for anything that cannot run."""
    import math

    if not (math.isfinite(args.t_end) and args.t_end > 0):
        raise SpecError(f"--t-end must be finite and > 0, got {args.t_end!r}")
    if not (math.isfinite(args.dt) and 0 < args.dt <= args.t_end):
        raise SpecError(f"--dt must be finite, > 0 and <= --t-end, got {args.dt!r}")
    n = round(args.t_end / args.dt)
    if not math.isclose(n * args.dt, args.t_end, rel_tol=1e-9):
        raise SpecError(f"--t-end {args.t_end!r} is not a whole number of steps --dt {args.dt!r}")
    if args.workers is not None and args.workers < 1:
        raise SpecError(f"--workers must be >= 1, got {args.workers}")
    if args.samples < 0:
        raise SpecError(f"--samples must be >= 0, got {args.samples}")
    spec = SweepSpec(names=fmu_name_table(fmu), model=model_digest(fmu), t_end=args.t_end,
                     dt=args.dt, n_samples=args.samples, seed=args.seed)
    spec.set_fixed("fidelity", args.fidelity)
    ctrls = [c.strip() for c in args.controller.split(",")]
    if len(ctrls) > 1:
        spec.add_grid("controller", args.controller)
    else:
        spec.set_fixed("controller", ctrls[0])
    for text in args.param:
        spec.set_fixed(*split_assignment(text))
    for text in args.sweep:
        spec.add_grid(*split_assignment(text))
    for text in args.sample:
        spec.add_sample(*split_assignment(text))
    spec.runs()  # checks --samples/--seed consistency now, as a command-line error
    return spec


def main(argv=None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        fmu = ensure_fmu(args.fmu, log=lambda m: print(m, file=sys.stderr))
        spec = spec_from_args(args, fmu)
    except SpecError as exc:
        ap.error(str(exc))  # exits with status 2
    except (FileNotFoundError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "sweep.json").write_text(json.dumps(
        {"argv": sys.argv[1:] if argv is None else list(argv), "fmu": str(fmu),
         "model": spec.model, "fixed": spec.fixed, "grid": spec.grid, "samples": spec.samples,
         "n_samples": spec.n_samples, "seed": spec.seed, "t_end": spec.t_end, "dt": spec.dt},
        indent=1, default=str) + "\n")
    try:
        res = run_sweep(spec, fmu, args.out, workers=args.workers, scheduler=args.scheduler,
                        serial=args.serial, retry_failed=args.retry_failed,
                        progress=not args.no_progress, plot=not args.no_plot)
    except ValueError as exc:  # e.g. --out holds another sweep
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        if args.serial:
            release_process_fmu(fmu)
    failed = sum(r["status"] != COMPLETED for r in res.rows.values())
    print(f"sweep: ran {res.ran} in {res.wall_time:.1f} s, skipped {res.skipped}; "
          f"{len(res.rows)} recorded, {failed} failed; wrote {res.csv}"
          + (f" and {res.plot}" if res.plot else ""))
    if res.interrupted:
        print("interrupted by Ctrl-C: finished runs are kept; re-run to continue",
              file=sys.stderr)
        return 130
    return 1 if failed else 0


if __name__ == "__main__":
    status = main()
    # leave without interpreter teardown, as controllers.experiment does: pythonfmu 0.7.0 can
    # abort there after FMU instances were freed (a --serial run loads the FMU here)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)
