"""Fixed-step co-simulation master: controller ↔ plant with a zero-order hold on the torque.

On the grid t_k = t0 + k·h (k = 0..n) the master reads (θ_k, ω_k) from the plant, lets the
controller compute Mz_k on every `substeps`-th point (the controller samples at substeps·h, the
torque is held in between), and steps the plant over [t_k, t_k+1] with Mz_k. Row k of the record
is (t_k, θ_k, ω_k, Mz_k, θ_ref(t_k)), so Mz_k is the torque that acts from t_k on: a replay of
`Mz[:-1]` with zero-order hold reproduces the run.

A run always returns what it recorded: Ctrl-C (SIGINT) stops after the current step, a plant that
refuses a step (FMU status not OK) stops the run with the reason in `RunResult.message`, and the
plant is closed (FMU terminated and freed) in every case.
"""
from __future__ import annotations

import csv
import math
import signal
import sys
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from .plants import PlantStepError

RECORD_DTYPE = np.dtype([("time", "f8"), ("theta", "f8"), ("omega", "f8"), ("Mz", "f8"),
                         ("theta_ref", "f8")])
COMPLETED, INTERRUPTED, FAILED = "completed", "interrupted", "failed"


@dataclass
class RunResult:
    """What a closed-loop run recorded.

    Parameters
    ----------
    data : ndarray, shape (rows,)
        Structured array of `record_dtype`, one row per communication point reached.
    status : str
        `COMPLETED`, `INTERRUPTED` or `FAILED`.
    message : str
        Why it stopped early ('' if it completed).
    wall_time : float
        [s].
    info : dict
        h [s], substeps and the plant's description.
    """

    data: np.ndarray
    status: str
    message: str = ""
    wall_time: float = 0.0
    info: dict = field(default_factory=dict)

    @property
    def completed(self) -> bool:
        """Whether the run reached its end."""
        return self.status == COMPLETED


class Progress:
    """Progress bar on stderr: redrawn in place on a terminal, one line per 10 % otherwise.

    Parameters
    ----------
    total : int
        Number of steps.
    label : str
        Printed before the bar.
    stream : file, optional
        Default sys.stderr.
    min_interval : float
        Least time [s] between redraws on a terminal.
    """

    def __init__(self, total: int, label: str = "", stream=None, min_interval: float = 0.2):
        self.total, self.label = max(int(total), 1), label
        self.stream = sys.stderr if stream is None else stream
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.start = time.perf_counter()
        self.min_interval, self._last, self._decile = min_interval, -math.inf, -1

    def update(self, done: int, t_sim: float):
        """Report progress.

        Parameters
        ----------
        done : int
            Steps done.
        t_sim : float
            Simulated time reached [s].
        """
        now = time.perf_counter()
        frac = min(done / self.total, 1.0)
        if self.tty:
            if now - self._last < self.min_interval and done < self.total:
                return
            bar = "#" * int(30 * frac)
            self.stream.write(f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}%  t={t_sim:.3f} s  "
                              f"wall {now - self.start:.1f} s")
        else:
            decile = int(10 * frac)
            if decile == self._decile:
                return
            self._decile = decile
            self.stream.write(f"{self.label} {100 * frac:5.1f}%  t={t_sim:.3f} s  "
                              f"wall {now - self.start:.1f} s\n")
        self._last = now
        self.stream.flush()

    def close(self):
        """End the bar's line on a terminal."""
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


class _StopOnSigint:
    """Turns the first Ctrl-C into a stop request checked between steps (so a step inside the FMU
    is never torn); a second Ctrl-C raises KeyboardInterrupt as usual."""

    def __init__(self):
        self.requested = False
        self._previous = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handler)
        return self

    def _handler(self, signum, frame):
        self.requested = True
        signal.signal(signal.SIGINT, self._previous or signal.default_int_handler)

    def __exit__(self, *exc):
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        return False


def _reference(theta_ref):
    return theta_ref if callable(theta_ref) else (lambda t, v=float(theta_ref): v)


def record_dtype(extra=()) -> np.dtype:
    """The dtype of a run's record.

    Parameters
    ----------
    extra : iterable of str
        Further plant outputs recorded (e.g. tip_deflection).

    Returns
    -------
    numpy.dtype
        `RECORD_DTYPE` followed by one float column per extra output.
    """
    return np.dtype(RECORD_DTYPE.descr + [(name, "f8") for name in extra])


def _check_arguments(controller, t_end: float, h: float, substeps: int) -> int:
    """Validate the run's grid and the controller's sample time; the number of steps n."""
    if not (h > 0 and math.isfinite(h)):
        raise ValueError(f"communication step must be finite and > 0, got {h!r}")
    if int(substeps) != substeps or substeps < 1:
        raise ValueError(f"substeps must be an integer >= 1, got {substeps!r}")
    if not (t_end > 0 and math.isfinite(t_end)):
        raise ValueError(f"duration must be finite and > 0, got {t_end!r}")
    n = int(round(t_end / h))
    if n < 1 or not math.isclose(n * h, t_end, rel_tol=1e-9):
        raise ValueError(f"duration {t_end!r} is not a whole number of steps h={h!r}")
    ts = getattr(controller, "dt", None)
    if ts is not None and not math.isclose(ts, substeps * h, rel_tol=1e-12):
        raise ValueError(f"controller samples every {ts!r} s but the master calls it every "
                         f"{substeps} x {h!r} s")
    return n


def _check_measurements(controller, record) -> tuple[tuple, tuple]:
    """(recorded outputs, the controller's measurements), which must be among them."""
    record = tuple(record)
    measured = tuple(getattr(controller, "measurements", ()))
    if not set(measured) <= set(record):
        raise ValueError(f"the controller measures {measured} but only {record} are recorded")
    return record, measured


def run_closed_loop(plant, controller, theta_ref, t_end: float, h: float, substeps: int = 1,
                    t0: float = 0.0, progress: bool = False, label: str = "",
                    record: tuple = ()) -> RunResult:
    """Run controller and plant in closed loop on t0, t0 + h, ..., t0 + n h, n = round(t_end/h).

    The plant is initialized here if it is not yet and is closed on return.

    Parameters
    ----------
    plant : object
        Has the interface of `controllers.cosim.plants`.
    controller : object
        Has ``update(theta_ref, theta, omega) -> Mz`` and ``dt == substeps * h`` (checked). One
        with a ``measurements`` attribute (names of outputs in `record`) gets them as keyword
        arguments of ``update``.
    theta_ref : float or callable
        Set point [rad], or a function of time [s].
    t_end, h : float
        Duration [s], a whole number of steps, and communication step [s].
    substeps : int
        The controller samples every substeps·h; the torque is held in between.
    t0 : float
        Start time [s].
    progress, label : bool, str
        Show a `Progress` bar with this label.
    record : tuple of str
        Further plant outputs (``plant.extra_outputs(names)``) read at every point and recorded
        as extra columns after `RECORD_DTYPE`'s.

    Returns
    -------
    RunResult
        Also when the run stopped early (Ctrl-C, a refused step).
    """
    n = _check_arguments(controller, t_end, h, substeps)
    record, measured = _check_measurements(controller, record)
    data = np.zeros(n + 1, dtype=record_dtype(record))
    bar = Progress(n, label) if progress else None
    start = time.perf_counter()
    try:
        rows, status, message = _loop(plant, controller, _reference(theta_ref), data, t0, h,
                                      substeps, record, measured, bar)
    finally:
        plant.close()
        if bar is not None:
            bar.close()
    return RunResult(data=data[:rows].copy(), status=status, message=message,
                     wall_time=time.perf_counter() - start,
                     info={"h": h, "substeps": int(substeps), "plant": plant.description})


def _loop(plant, controller, ref, data, t0, h, substeps, record, measured, bar):
    """The stepping of `run_closed_loop` into `data`; (rows recorded, status, message)."""
    n, rows = len(data) - 1, 0
    try:
        with _StopOnSigint() as stop:
            plant.initialize(t0)
            Mz = 0.0
            for k in range(n + 1):
                t = t0 + k * h  # multiplied, not accumulated: the grid does not drift
                theta, omega = plant.outputs()
                extra = tuple(plant.extra_outputs(record)) if record else ()
                r = ref(t)
                if k % substeps == 0:
                    kw = {name: extra[record.index(name)] for name in measured}
                    Mz = float(controller.update(r, theta, omega, **kw))
                data[k] = (t, theta, omega, Mz, r) + extra
                rows = k + 1
                if k == n:
                    break
                if stop.requested:
                    return rows, INTERRUPTED, f"interrupted by Ctrl-C at t={t:.6g} s"
                plant.step(Mz, t, h)
                if bar is not None:
                    bar.update(k + 1, t + h)
    except KeyboardInterrupt:
        return rows, INTERRUPTED, "interrupted by Ctrl-C"
    except PlantStepError as exc:
        return rows, FAILED, str(exc)
    return rows, COMPLETED, ""


# -- CSV -------------------------------------------------------------------------------------------
def write_csv(path, data: np.ndarray, comments: list[str] | None = None):
    """Write a structured array as CSV: comment lines, a header row, one row per record.

    Values are written with repr(), which round-trips float64 exactly.

    Parameters
    ----------
    path : str or path
        The file.
    data : ndarray
        Structured array whose first field is ``time``.
    comments : list of str, optional
        Lines written first, each after a ``#`` and a space.
    """
    names = data.dtype.names
    if names[0] != "time":
        raise ValueError(f"first column must be 'time', got {names[0]!r}")
    with open(path, "w", newline="") as fh:
        for line in comments or []:
            fh.write(f"# {line}\n")
        w = csv.writer(fh)
        w.writerow(names)
        for row in data:
            w.writerow([repr(float(v)) for v in row])


def read_csv(path) -> np.ndarray:
    """Read a CSV written by `write_csv`.

    Parameters
    ----------
    path : str or path
        The file.

    Returns
    -------
    ndarray
        float64 structured array, one field per column.
    """
    with open(path, newline="") as fh:
        lines = [ln for ln in fh if not ln.startswith("#")]
    reader = csv.reader(lines)
    names = next(reader)
    rows = [tuple(float(v) for v in r) for r in reader if r]
    return np.array(rows, dtype=[(n, "f8") for n in names])


def read_csv_comments(path) -> list[str]:
    """The comment lines of a CSV written by `write_csv`.

    Parameters
    ----------
    path : str or path
        As `read_csv`.

    Returns
    -------
    list of str
        Without the leading ``#`` and space.
    """
    with open(path) as fh:
        return [ln[2:].rstrip("\n") for ln in fh if ln.startswith("# ")]
