"""Shared pieces of the benchmark scripts: machine description, CSV output, subprocess runner.

Peak memory is `resource.getrusage(RUSAGE_SELF).ru_maxrss` of a FRESH subprocess per
configuration (psutil is not installed here and tracemalloc does not see NGSolve's C++
allocations), so each configuration's number is its own high-water mark including the Python
interpreter and the NGSolve libraries (~150 MB of that is the import alone).
"""
from __future__ import annotations

import argparse
import csv
import datetime as _dt
import json
import os
import platform
import resource
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
# the benchmarks (and their worker subprocesses, which import this module first) measure this
# checkout's fmu_pendulum, not whatever the editable install points at: a fresh clone's
# `.ci/run` repoints that install to the clone
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def git_commit() -> str:
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, text=True,
                             capture_output=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=ROOT, text=True, capture_output=True).stdout.strip()
        return rev + ("+dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def machine_info() -> dict:
    """Everything a reader needs to judge the wall times: CPU, cores, load, versions, commit."""
    import ngsolve
    import numpy
    import scipy
    return {
        "date": _dt.datetime.now().isoformat(timespec="seconds"),
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "load_avg_1min": round(os.getloadavg()[0], 2),
        "python": platform.python_version(),
        "ngsolve": ngsolve.__version__,
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "ngsolve_threads": 1,
        "git_commit": git_commit(),
        "memory_probe": "ru_maxrss of a fresh subprocess per configuration",
    }


def source_hash() -> str:
    """Hash of the model sources (fmu_pendulum/*.py) a worker ran with: other engineers edit the
    shared tree while a long benchmark runs, and mixed versions must be visible in the results."""
    import hashlib
    h = hashlib.sha1()
    for f in sorted((ROOT / "fmu_pendulum").glob("*.py")):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:10]


def peak_rss_mb() -> float:
    """High-water resident set size of this process [MB] (Linux reports ru_maxrss in kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def write_csv(path: Path, rows: list[dict], header: dict, columns: list[str] | None = None):
    """CSV with '# key: value' comment lines (machine, versions, settings) above the table."""
    path.parent.mkdir(parents=True, exist_ok=True)
    columns = columns or list(dict.fromkeys(k for r in rows for k in r))
    with open(path, "w", newline="") as f:
        for k, v in header.items():
            f.write(f"# {k}: {v}\n")
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: _fmt(r.get(k, "")) for k in columns})


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.6g}"
    return v


def run_worker(script: Path, config: dict, timeout: float = 3600.0) -> dict:
    """Run `python script --worker JSON` in a fresh process; it prints one JSON line last."""
    env = dict(os.environ, PYTHONHASHSEED="0")
    proc = subprocess.run([sys.executable, str(script), "--worker", json.dumps(config)],
                          cwd=ROOT, text=True, capture_output=True, timeout=timeout, env=env)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        raise RuntimeError(f"worker failed for {config}:\n{proc.stderr[-3000:]}")
    return json.loads(lines[-1])


def parse_or_work(ap, worker, argv=None):
    """Parse the command line of a benchmark script; in a `--worker JSON` child process run
    `worker(config)`, print its result as the last JSON line and return None."""
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        print(json.dumps(worker(json.loads(a.worker))))
        return None
    return a
