"""One sweep run, executed in a worker process (or serially in the caller's process).

`run_config(cfg, fmu_path)` designs the controller for the configuration (the experiment's
default design, `controllers.design.defaults.make_controller`, then scaled by `gain_scale`),
runs it in closed loop against the FMU and against the rigid ODE (same master, same m, I, ℓ read
from the FMU), and returns one result row: the metrics of `controllers.experiment.run.evaluate`,
the status and the wall time. It never raises for a failed run: an FMU that refuses
(initialization with an invalid parameter, or a discarded step) gives status "discarded" with
the FMU's message, any other exception "crashed" with the error.

FMU instances: each process keeps ONE instantiated FMU per FMU file (`_Slot`; per thread, and
the command's workers have one thread) and reuses it for every run through fmi2Reset (terminate
→ reset → setupExperiment → parameters → initialization), the pattern of FMPy's
parameter-variation example, so instantiation (loading the export library, starting the
embedded model) is paid once per process. pythonfmu 0.7.0 implements fmi2Reset by re-creating
the Python slave object, so every parameter is back at its start value and can be set again
(tests/test_fmu_step_api.py checks the defaults after reset; tests/test_sweep.py that a reused
instance gives the same bits as a fresh one). After a crash (an exception that may have left the
instance in any state) and for a retry the instance is freed and a fresh one is made.

The FMU file reaches a Dask worker through `controllers.sweep.cluster.FMUShipment`, a worker
plugin that carries the FMU's bytes: the scheduler keeps it and hands it to every worker that
joins, also one restarted after a crash, which writes it once into its local directory. The FMU
is then extracted once per process (`controllers.cosim.fmi.extracted_copy`).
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

from ..cosim.fmi import extracted_copy, fmi_callbacks
from ..cosim.fmu_plant import FMUPlant
from ..cosim.plants import PlantStepError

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

    def acquire(self, md, unzipdir: str):
        """The instance, ready for setupExperiment: instantiated the first time, reset after."""
        del self.log[:]
        if self.fmu is None:
            from fmpy.fmi2 import FMU2Slave

            self._cb = fmi_callbacks(self.log)  # referenced for the lifetime of the instance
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


def _slot_for(fmu_path: str) -> _Slot:
    """This thread's instance of fmu_path. One per thread: a foreign cluster whose workers run
    several threads then runs several independent instances per process (correct, but they
    share the GIL; `controllers.sweep.cluster` warns about such workers)."""
    key = (str(fmu_path), threading.get_ident())
    if key not in _SLOTS:
        _SLOTS[key] = _Slot(str(fmu_path))
    return _SLOTS[key]


def release_process_fmu(fmu_path) -> None:
    """Free this process's instance of fmu_path and delete the copy it extracted.

    Only for a process about to end (the command's --serial mode): the FMU is freed before the
    interpreter shuts down, and the folder is gone even if the process is killed before the
    atexit clean-up of `controllers.cosim.fmi.extracted_copy`.

    Parameters
    ----------
    fmu_path : str or path
        The .fmu file.
    """
    import shutil

    slots = [_SLOTS.pop(k) for k in list(_SLOTS) if k[0] == str(fmu_path)]
    for slot in slots:
        slot.discard()
    if slots:
        shutil.rmtree(extracted_copy(str(fmu_path)), ignore_errors=True)


class PooledFMUPlant(FMUPlant):
    """FMUPlant on the process's reused instance: initialize() resets it, close() terminates it
    without freeing. Everything else (parameter conversion, stepping, log quoting, mass
    properties) is FMUPlant's.

    Parameters
    ----------
    slot : _Slot
        This process's instance of the FMU.
    parameters : dict
        FMU parameters of the run.
    """

    def __init__(self, slot: _Slot, parameters: dict):
        super().__init__(slot.fmu_path, parameters)
        self.slot = slot
        self.log = slot.log  # the slot's logger appends here

    def initialize(self, t0: float = 0.0):
        """Reset (or first instantiate) the process's instance and initialize it.

        Parameters
        ----------
        t0 : float
            Start time [s].
        """
        if self._initialized:
            return
        self._fmu = self.slot.acquire(self.md, self._unzipdir)
        try:
            self._setup_and_initialize(t0)
        except Exception as exc:
            self.slot.discard()
            self._fmu = None
            raise self._initialization_error(exc) from exc
        self._initialized = True
        self._check_initialization_log()

    def close(self):
        """Terminate the instance, keeping it for the next run (freed if it refuses)."""
        fmu, self._fmu = self._fmu, None
        if fmu is not None and self._initialized:
            try:
                fmu.terminate()
            except Exception:
                self.slot.discard()
        self._initialized = False


# -- one run -----------------------------------------------------------------------------------
def worker_id() -> str:
    """This process's name in the rows.

    Returns
    -------
    str
        host:pid.
    """
    return f"{socket.gethostname()}:{os.getpid()}"


def _design(cfg: dict, props, theta0: float):
    """Controller for cfg: the experiment's default design at the saturation u_max [N m]
    (settings.u_max, or sat_factor · m g ℓ), every gain multiplied by gain_scale."""
    from dataclasses import replace

    from ..design.defaults import make_controller, saturation_limit
    from ..design.pid import PID

    s = cfg["settings"]
    u_max = s["u_max"] if s["u_max"] is not None else saturation_limit(props, s["sat_factor"])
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

    from ..cosim.master import COMPLETED as MASTER_COMPLETED, INTERRUPTED, run_closed_loop
    from ..cosim.plants import RigidPlant
    from ..experiment.flexible import RESIDUAL_WINDOW, tip_metrics
    from ..experiment.run import Config, ControllerRun, evaluate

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
    """Run one configuration (never raises except KeyboardInterrupt).

    A discarded step ends the run: its row keeps the FMU's message, not the metrics of the part
    that ran.

    Parameters
    ----------
    cfg : dict
        The configuration (`controllers.sweep.grid.SweepSpec.runs`).
    fmu_path : str
        The .fmu file.
    attempt : int
        1 for the first try; a retry (attempt > 1) starts on a new instance.
    fresh : bool
        Start on a new instance also on the first try.

    Returns
    -------
    dict
        key, status, message, attempts, worker, wall_time and cpu_time (of this thread) [s],
        instantiations (of this thread's instance so far), every METRICS and EXTRA value (NaN if
        the run did not complete).
    """
    slot = _slot_for(fmu_path)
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
    row["cpu_time"] = time.thread_time() - cpu_start
    row["instantiations"] = slot.instantiations
    return row


def after_retry(first: dict, second: dict) -> dict:
    """The row recorded for a retried run: the second attempt's, keeping the first's reason.

    Parameters
    ----------
    first, second : dict
        The rows of the two attempts.

    Returns
    -------
    dict
    """
    row = dict(second, attempts=2)
    if first.get("message") != second.get("message"):
        note = f"attempt 1 {first['status']}: {first.get('message', '')}"
        row["message"] = f"{second['message']} ({note})" if second.get("message") else note
    return row
