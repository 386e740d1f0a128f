"""The Dask side of a sweep: the command's LocalCluster, submission and resubmission of the runs,
the worker plugins (the shipped FMU, Ctrl-C) and the checks that the workers run this code."""
from __future__ import annotations

import hashlib
import logging
import os
import uuid
from pathlib import Path

from .names import model_digest
from .run import COMPLETED, CRASHED, after_retry, run_config

try:
    from distributed.diagnostics.plugin import WorkerPlugin
except ImportError:  # pragma: no cover - serial runs need no Dask
    WorkerPlugin = object

# imported by each LocalCluster worker at start-up (in parallel), not in its first run
PRELOAD = ("controllers.experiment.run", "controllers.sweep.run")
WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
# Dask's Nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536, which also switches off glibc's
# adaptive mmap threshold: every array above 128 KiB is then mmap'ed and unmapped again, which
# costs CPU in every run (the guide's sweeps page). Workers started here run with glibc's
# defaults, like the serial baseline.
NANNY_MALLOC_TRIM = "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_"
# Background work of each worker that only feeds the dashboard (off) or guards memory limits a
# 5 s experiment does not approach: the statistical profiler samples the running thread every
# 10 ms, the event-loop tick fires every 20 ms and the memory monitor every 100 ms, each taking
# the GIL from the running experiment.
QUIET_WORKERS = {"distributed.worker.profile.enabled": False,
                 "distributed.admin.tick.interval": "500ms",
                 "distributed.worker.memory.monitor-interval": "1s"}


def default_workers() -> int:
    """The default LocalCluster size.

    Returns
    -------
    int
        One worker per core this process may run on.
    """
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def local_cluster(n_workers: int):
    """LocalCluster of n single-threaded worker processes, one BLAS/OpenMP thread each (NGSolve
    is pinned to one thread by the model itself). They import PRELOAD when they start and do
    not run Dask's statistical profiler (it samples the running thread every 10 ms and only
    feeds the dashboard, which is off). Workers are spawned processes: they inherit this
    process's environment (PYTHONPATH included, also passed explicitly) and its sys.path.

    Parameters
    ----------
    n_workers : int
        Number of worker processes.

    Returns
    -------
    distributed.LocalCluster
    """
    import dask
    from distributed import LocalCluster

    env = dict(WORKER_ENV)
    if os.environ.get("PYTHONPATH"):
        env["PYTHONPATH"] = os.environ["PYTHONPATH"]
    # spawned workers inherit this process's environment, where an earlier default Nanny in
    # this process has put the variable (Nanny.start does os.environ.update)
    os.environ.pop("MALLOC_TRIM_THRESHOLD_", None)
    # silence_logs CRITICAL: a worker whose scheduler closes first (Ctrl-C, or the end of a
    # sweep on a loaded machine) logs its failed heartbeat as an ERROR with a traceback; a run's
    # own failure is reported in its row, not through distributed's log
    with dask.config.set({NANNY_MALLOC_TRIM: None, **QUIET_WORKERS}):  # read by each Nanny
        return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                            dashboard_address=None, env=env, silence_logs=logging.CRITICAL,
                            preload=list(PRELOAD), config=QUIET_WORKERS)


def _distributed(todo, fmu_path, client, record):
    """Submit every run, record(cfg, row) each as it finishes, resubmit a failed first attempt
    once."""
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
            record(cfg, after_retry(first, row) if first else row)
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


def on_cluster(todo, fmu_path, record, workers=None, scheduler=None, log=print):
    """Run configurations on Dask: the command's own LocalCluster, or an existing scheduler.

    Parameters
    ----------
    todo : list of dict
        Run configurations (`controllers.sweep.grid.SweepSpec.runs`).
    fmu_path : path
        The FMU, shipped to the workers (`FMUShipment`).
    record : callable
        record(cfg, row) for each finished run, in the order they finish.
    workers : int, optional
        LocalCluster size (default one per core).
    scheduler : str, optional
        Address of an existing scheduler instead.
    log : callable
        Receives the cluster's description and warnings.
    """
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
        _distributed(todo, fmu_path, client, record)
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
            "Nanny default), which costs CPU in every run; unset it in "
            "distributed.nanny.pre-spawn-environ (see the README)")
    mine = code_digest()
    other = sorted({w["code"] for w in envs.values()} - {mine})
    if other:
        log(f"warning: workers run other controllers code ({', '.join(other)}) than this "
            f"client ({mine}); install the same version on the workers")


class FMUShipment(WorkerPlugin):
    """Worker plugin carrying the FMU's bytes; `setup` writes them once per worker into the
    worker's local directory (removed with the worker), in a folder per FMU content. name: one
    per invocation (token), so one sweep unregistering its plugin at the end does not take the
    FMU away from another sweep of the same FMU on a shared cluster.

    Parameters
    ----------
    data : bytes
        The .fmu file's contents.
    digest : str
        `controllers.sweep.grid.model_digest` of it.
    token : str
        This invocation's token.
    """

    def __init__(self, data: bytes, digest: str, token: str = ""):
        self.data, self.digest = data, digest
        self.name = f"fem-pendulum-fmu-{digest[:16]}-{token}"
        self.path = None

    def setup(self, worker):
        """Write the FMU into the worker's local directory (once) and remember its path.

        Parameters
        ----------
        worker : distributed.Worker
            The worker starting the plugin.
        """
        folder = Path(worker.local_directory) / f"fem-pendulum-fmu-{self.digest[:16]}"
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / "FEMPendulum.fmu"
        if not path.exists():
            tmp = path.with_suffix(f".{os.getpid()}.part")
            tmp.write_bytes(self.data)
            tmp.replace(path)
        self.path = str(path)


class IgnoreSigint(WorkerPlugin):
    """Worker plugin for the command's own LocalCluster: its worker processes share the
    terminal's process group, so Ctrl-C reaches them too; they ignore it and the command shuts
    them down cleanly instead (a worker of a foreign cluster is never given this plugin)."""

    name = "controllers-sweep-ignore-sigint"

    def setup(self, worker):
        """Ignore SIGINT in the worker's main thread.

        Parameters
        ----------
        worker : distributed.Worker
            The worker starting the plugin.
        """
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)


def dask_task(cfg: dict, plugin_name: str, attempt: int = 1) -> dict:
    """The Dask task of one run: the shipped FMU of this worker, then `run_config`.

    Parameters
    ----------
    cfg : dict
        The run's configuration.
    plugin_name : str
        The `FMUShipment` of this sweep.
    attempt : int
        1, or 2 for the retry.

    Returns
    -------
    dict
        The result row.
    """
    from distributed import get_worker

    return run_config(cfg, get_worker().plugins[plugin_name].path, attempt)


def code_digest() -> str:
    """Digest of this process's controllers code: client and workers must run the same controller
    code for the rows to mean the same thing.

    Returns
    -------
    str
        12 hex digits of the sha256 over ``controllers/**/*.py`` (relative paths and contents).
    """
    import controllers

    root = Path(controllers.__file__).resolve().parent
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes())
    return h.hexdigest()[:12]


def worker_environment() -> dict:
    """What a worker runs with (checked by the command and the tests).

    Returns
    -------
    dict
        controllers: the folder it imports controllers from; code: `code_digest`; pid; threads:
        the BLAS/OpenMP thread variables; malloc_trim: the value of
        ``MALLOC_TRIM_THRESHOLD_`` or None.
    """
    import controllers

    return {"controllers": str(Path(controllers.__file__).resolve().parent),
            "code": code_digest(), "pid": os.getpid(),
            "threads": {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                                       "MKL_NUM_THREADS")},
            "malloc_trim": os.environ.get("MALLOC_TRIM_THRESHOLD_")}
