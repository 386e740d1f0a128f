"""One sweep run, executed in a worker process (or serially in the caller's process).

`run_config(cfg, fmu_path)` designs the controller for the configuration (the experiment's
default design, `controllers.experiment.make_controller`, then scaled by `gain_scale`), runs it in
closed loop against the FMU and against the rigid ODE (same master, same m, I, ℓ read from the
FMU), and returns one result row: the metrics of `controllers.experiment.evaluate`, the status and
the wall time. It never raises for a failed run: an FMU that refuses (initialization with an
invalid parameter, or a discarded step) gives status "discarded" with the FMU's message, any other
exception "crashed" with the error.

FMU instances: each process keeps ONE instantiated FMU per FMU file (`_Slot`; per thread, and
the command's workers have one thread) and reuses it for every run through fmi2Reset (terminate → reset → setupExperiment → parameters → initialization),
the pattern of FMPy's parameter-variation example, so instantiation (loading the export library,
starting the embedded model) is paid once per process. pythonfmu 0.7.0 implements fmi2Reset by
re-creating the Python slave object, so every parameter is back at its start value and can be set
again (tests/test_fmu_step_api.py checks the defaults after reset); tests/test_sweep.py checks that a reused instance gives the same bits as a fresh one. After
a crash (an exception that may have left the instance in any state) and for a retry the instance
is freed and a fresh one is made.

The FMU file reaches a Dask worker through `FMUShipment`, a worker plugin that carries the FMU's
bytes: the scheduler keeps it and hands it to every worker that joins, also one restarted after a
crash, which writes it once into its local directory. The FMU is then extracted once per process
(`controllers.plants._extracted`).
"""
from __future__ import annotations

import hashlib
import math
import os
import socket
import threading
import time
import traceback
from pathlib import Path

from .plants import FMI2_ERROR, FMUPlant, PlantStepError, fmi_callbacks

COMPLETED, DISCARDED, CRASHED = "completed", "discarded", "crashed"
METRICS = ("rise_time", "overshoot", "settling_time", "settling_time_tol", "steady_state_error",
           "peak_torque", "dev_theta", "dev_Mz", "replay", "tip_peak", "tip_residual")
EXTRA = ("u_max", "mass", "inertia", "l_com", "theta_final", "theta_sha")
# test hook (tests/test_sweep.py): a run whose values contain NAME=VALUE of
# CONTROLLERS_SWEEP_EXIT_ON ends its process with os._exit while its FMU instance is live, the
# first time only (CONTROLLERS_SWEEP_EXIT_MARKER is created then and holds the pid)
EXIT_ON, EXIT_MARKER = "CONTROLLERS_SWEEP_EXIT_ON", "CONTROLLERS_SWEEP_EXIT_MARKER"


class _Slot:
    """One FMU instance of one extracted FMU in this process, reused through fmi2Reset."""

    def __init__(self, fmu_path: str):
        self.fmu_path, self.fmu, self.used, self.log = fmu_path, None, False, []
        self.instantiations = 0

    def _callbacks(self):
        return fmi_callbacks(self.log)

    def acquire(self, md, unzipdir: str):
        """The instance, ready for setupExperiment: instantiated the first time, reset after."""
        del self.log[:]
        if self.fmu is None:
            from fmpy.fmi2 import FMU2Slave

            self._cb = self._callbacks()  # referenced for the lifetime of the instance
            self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                                 modelIdentifier=md.coSimulation.modelIdentifier,
                                 instanceName="pendulum")
            self.fmu.instantiate(callbacks=self._cb, loggingOn=True)
            self.instantiations += 1
        elif self.used:
            self.fmu.reset()
        self.used = True
        return self.fmu

    def discard(self):
        """Free the instance (its state is not trusted); the next acquire makes a new one."""
        fmu, self.fmu, self.used = self.fmu, None, False
        if fmu is not None:
            try:
                fmu.freeInstance()
            except Exception:
                pass


_SLOTS: dict[tuple[str, int], _Slot] = {}


def slot_for(fmu_path: str) -> _Slot:
    """This thread's instance of fmu_path. One per thread: a foreign cluster whose workers run
    several threads then runs several independent instances per process (correct, but they
    share the GIL; `controllers.sweep` warns about such workers)."""
    key = (str(fmu_path), threading.get_ident())
    if key not in _SLOTS:
        _SLOTS[key] = _Slot(str(fmu_path))
    return _SLOTS[key]


def release_process_fmu(fmu_path) -> None:
    """Free this process's instance of fmu_path and delete the copy it extracted. Only for a
    process about to end (the command's --serial mode, which leaves with os._exit and so skips
    the atexit clean-up of controllers.plants._extracted)."""
    import shutil

    from .plants import _extracted

    slots = [_SLOTS.pop(k) for k in list(_SLOTS) if k[0] == str(fmu_path)]
    for slot in slots:
        slot.discard()
    if slots:
        shutil.rmtree(_extracted(str(fmu_path)), ignore_errors=True)


class PooledFMUPlant(FMUPlant):
    """FMUPlant on the process's reused instance: initialize() resets it, close() terminates it
    without freeing. Everything else (parameter conversion, stepping, log quoting, mass
    properties) is FMUPlant's."""

    def __init__(self, slot: _Slot, parameters: dict):
        super().__init__(slot.fmu_path, parameters)
        self.slot = slot
        self.log = slot.log  # the slot's logger appends here

    def initialize(self, t0: float = 0.0):
        if self._initialized:
            return
        self._fmu = self.slot.acquire(self.md, self._unzipdir)
        try:
            self._setup_and_initialize(t0)
        except Exception as exc:
            self.slot.discard()
            self._fmu = None
            raise PlantStepError(f"FMU initialization failed: {exc}{self._log_tail()}") from exc
        self._initialized = True
        errors = [m for status, _, m in self.log if status >= FMI2_ERROR]
        if errors:
            self.close()
            raise PlantStepError("FMU initialization failed: " + " | ".join(errors[-3:]))

    def close(self):
        fmu, self._fmu = self._fmu, None
        if fmu is not None and self._initialized:
            try:
                fmu.terminate()
            except Exception:
                self.slot.discard()
        self._initialized = False


# -- one run -----------------------------------------------------------------------------------
def worker_id() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def _design(cfg: dict, props, theta0: float):
    """Controller for cfg: the experiment's default design at the saturation u_max [N m]
    (settings.u_max, or sat_factor · m g ℓ), every gain multiplied by gain_scale."""
    from dataclasses import replace

    from .experiment import G_STANDARD, make_controller
    from .pid import PID

    s = cfg["settings"]
    g = props.g if props.g > 0 else G_STANDARD
    u_max = s["u_max"] if s["u_max"] is not None else s["sat_factor"] * props.mass * g * props.l_com
    ctrl, _ = make_controller(cfg["controller"], props, theta0, s["setpoint"], cfg["dt"], u_max)
    k = float(s["gain_scale"])
    if k != 1.0:
        if isinstance(ctrl, PID):
            gains = ctrl.gains
            ctrl = PID(replace(gains, kp=k * gains.kp, ki=k * gains.ki, kd=k * gains.kd),
                       cfg["dt"], u_max)
        else:
            ctrl.K = k * ctrl.K
    return ctrl, u_max


def _test_exit_hook(cfg: dict):
    spec, marker = os.environ.get(EXIT_ON), os.environ.get(EXIT_MARKER)
    if not (spec and marker) or "=" not in spec:
        return
    name, value = spec.split("=", 1)
    if name in cfg["values"] and str(cfg["values"][name]) == value and not os.path.exists(marker):
        Path(marker).write_text(str(os.getpid()))
        os._exit(17)


def _closed_loops(cfg: dict, slot: _Slot) -> dict:
    """Both loops and the metrics for cfg; raises PlantStepError if the FMU refuses."""
    import numpy as np

    from .experiment import Config, ControllerRun, evaluate
    from .flexrun import RESIDUAL_WINDOW, tip_metrics
    from .master import COMPLETED as MASTER_COMPLETED, INTERRUPTED, run_closed_loop
    from .plants import RigidPlant

    plant = PooledFMUPlant(slot, cfg["fmu_params"])
    plant.initialize(0.0)
    try:
        props = plant.rigid_properties()
        theta0, omega0 = plant.initial_state()
        ctrl, u_max = _design(cfg, props, theta0)
    except Exception:
        plant.close()
        raise
    _test_exit_hook(cfg)
    setpoint = cfg["settings"]["setpoint"]
    fem = run_closed_loop(plant, ctrl, setpoint, cfg["t_end"], cfg["dt"],
                          record=("tip_deflection",))
    if fem.status == INTERRUPTED:
        raise KeyboardInterrupt
    if fem.status != MASTER_COMPLETED:
        raise PlantStepError(fem.message)
    ctrl.reset()
    rigid = run_closed_loop(RigidPlant(props, theta0, omega0), ctrl, setpoint, cfg["t_end"],
                            cfg["dt"])
    run = ControllerRun(cfg["controller"], fem, rigid, props, u_max, {})
    econf = Config(setpoint=setpoint, duration=cfg["t_end"], h=cfg["dt"])
    m = evaluate(run, econf, theta0, omega0)["fem"]
    tip = tip_metrics(fem.data["time"], fem.data["tip_deflection"],
                      min(RESIDUAL_WINDOW, cfg["t_end"] / 3))
    m.update(tip_peak=tip["tip_peak"], tip_residual=tip["tip_residual"])
    theta = np.ascontiguousarray(fem.data["theta"])
    m.update(u_max=u_max, mass=props.mass, inertia=props.inertia, l_com=props.l_com,
             theta_final=float(theta[-1]),
             theta_sha=hashlib.sha256(theta.tobytes()).hexdigest()[:16])
    return m


def run_config(cfg: dict, fmu_path: str, attempt: int = 1, fresh: bool = False) -> dict:
    """Run one configuration; its result row (never raises except KeyboardInterrupt).

    attempt: 1 for the first try; a retry (attempt > 1) or fresh=True starts on a new instance.
    Row: key, status, message, attempts, worker, wall_time and cpu_time (of this thread) [s],
    instantiations (of this thread's instance so far), every METRICS and EXTRA value (NaN if the
    run did not complete). A discarded step ends the run: its row keeps the FMU's message, not
    the metrics of the part that ran.
    """
    slot = slot_for(fmu_path)
    if fresh or attempt > 1:
        slot.discard()
    start, cpu_start = time.perf_counter(), time.thread_time()
    row = {"key": cfg["key"], "status": COMPLETED, "message": "", "attempts": attempt,
           "worker": worker_id()}
    row.update({k: math.nan for k in METRICS + EXTRA})
    try:
        row.update(_closed_loops(cfg, slot))
    except KeyboardInterrupt:
        raise
    except PlantStepError as exc:
        row.update(status=DISCARDED, message=" ".join(str(exc).split()))
    except Exception as exc:
        slot.discard()
        tb = traceback.extract_tb(exc.__traceback__)[-1]
        text = " ".join(f"{type(exc).__name__}: {exc}".split())
        row.update(status=CRASHED, message=f"{text} ({Path(tb.filename).name}:{tb.lineno})")
    row["wall_time"] = time.perf_counter() - start
    row["cpu_time"] = time.thread_time() - cpu_start  # well below wall_time: cores were shared
    row["instantiations"] = slot.instantiations
    return row


# -- Dask side ---------------------------------------------------------------------------------
try:
    from distributed.diagnostics.plugin import WorkerPlugin
except ImportError:  # pragma: no cover - serial runs need no Dask
    WorkerPlugin = object


class FMUShipment(WorkerPlugin):
    """Worker plugin carrying the FMU's bytes; `setup` writes them once per worker into the
    worker's local directory (removed with the worker), in a folder per FMU content. name: one
    per invocation (token), so one sweep unregistering its plugin at the end does not take the
    FMU away from another sweep of the same FMU on a shared cluster."""

    def __init__(self, data: bytes, digest: str, token: str = ""):
        self.data, self.digest = data, digest
        self.name = f"fem-pendulum-fmu-{digest[:16]}-{token}"
        self.path = None

    def setup(self, worker):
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
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)


def dask_task(cfg: dict, plugin_name: str, attempt: int = 1) -> dict:
    """The Dask task of one run: the shipped FMU of this worker, then `run_config`."""
    from distributed import get_worker

    return run_config(cfg, get_worker().plugins[plugin_name].path, attempt)


def code_digest() -> str:
    """sha256 (12 hex digits) of this process's controllers/*.py: client and workers must run
    the same controller code for the rows to mean the same thing."""
    import controllers

    h = hashlib.sha256()
    for f in sorted(Path(controllers.__file__).resolve().parent.glob("*.py")):
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    return h.hexdigest()[:12]


def worker_environment() -> dict:
    """Where a worker imports from, its code digest and thread settings (checked by the tests)."""
    import controllers

    return {"controllers": str(Path(controllers.__file__).resolve().parent),
            "code": code_digest(), "pid": os.getpid(),
            "threads": {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                                       "MKL_NUM_THREADS")},
            "malloc_trim": os.environ.get("MALLOC_TRIM_THRESHOLD_")}
