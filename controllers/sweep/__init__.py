"""Sweeps: many closed-loop experiments at once, on Dask.

    python -m controllers.sweep --controller pid,lqr --sweep gain_scale=0.5:2:4 \\
        --sweep r_head=0.05,0.06,0.07 --fidelity reduced --t-end 5 --out results/sweep

Every run is the experiment of `controllers.experiment` for one configuration (one controller,
FMU in the loop and the same controller on the rigid ODE as reference); see
`controllers.sweep.grid` for what can be swept or sampled and `controllers.sweep.run` for a run.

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

Modules: `cli` (the command line), `names` (what can be set, and its syntax), `grid` (what runs:
the configurations and their keys), `driver`
(`run_sweep`: which runs remain, serially or on a cluster), `cluster` (the Dask side), `run` (one
run in a worker), `results` (runs.csv, progress, summary plot).
"""
import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # before numpy is imported: one thread per process
