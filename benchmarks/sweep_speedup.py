"""Speed-up of a sweep on a 2-worker LocalCluster against the same sweep serially (issue 13).

    python benchmarks/sweep_speedup.py     -> benchmarks/results/sweep_speedup.csv and .md

The sweep: 16 runs, reduced fidelity, 5 s closed-loop experiments at a 0.01 s communication
step: controller {pid, lqr} × gain_scale {0.75, 1, 1.25, 1.5} × r_head {0.055, 0.06} m (r_head
changes the FMU's mesh and mass properties, so each reset really re-initializes the model).

In one invocation:
1. serial: `controllers.sweep.driver.run_sweep(serial=True)` in this process, one reused FMU instance;
2. distributed: a LocalCluster of 2 single-threaded worker processes is started (timed
   separately), then the same sweep is run on it (`run_sweep(scheduler=...)`).
The speed-up is serial wall time / distributed sweep wall time, the cluster start-up excluded
(it is paid once per command, not per run; the total including it is reported too). Both
include the first run's imports and instantiation (this process imports no NGSolve before the
serial sweep, and fresh workers import it in their first run). Every row of the two result
files must agree in every column except worker, wall time and instantiation count, which
includes the θ trajectory digest (bit-identical θ-derived metrics).

The load average is recorded before and after: the machine is shared, other processes running
at the same time lower the parallel speed-up.
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))
from common import RESULTS, machine, parse, result_header, seal, write_csv, write_md  # noqa: E402

OUTPUTS = ("sweep_speedup.csv", "sweep_speedup.md")

IGNORED = ("worker", "wall_time", "cpu_time", "instantiations")
ARGS = ["--controller", "pid,lqr", "--sweep", "gain_scale=0.75,1,1.25,1.5",
        "--sweep", "r_head=0.055,0.06", "--fidelity", "reduced", "--t-end", "5", "--dt", "0.01"]


def versions() -> dict:
    import control
    import dask
    import distributed
    import fmpy
    import ngsolve
    import numpy
    import platform
    from importlib import metadata

    return {"python": platform.python_version(), "dask": dask.__version__,
            "distributed": distributed.__version__, "ngsolve": ngsolve.__version__,
            "numpy": numpy.__version__, "fmpy": fmpy.__version__, "control": control.__version__,
            "pythonfmu": metadata.version("pythonfmu")}


def autogroup() -> str:
    """Linux autogroup scheduling: with it on, the CPU is shared fairly between sessions
    (terminals, jobs) first and between the processes of a session second, so while other
    sessions are busy this benchmark's session gets about one share, however many workers it
    runs. 'on, N other busy sessions' (processes of other sessions using > 20 % CPU now)."""
    try:
        on = Path("/proc/sys/kernel/sched_autogroup_enabled").read_text().strip() == "1"
        mine = Path("/proc/self/autogroup").read_text().split()[0]
    except OSError:
        return "unknown"
    if not on:
        return "off"
    import subprocess

    busy = set()
    ps = subprocess.run(["ps", "-eo", "pid=,pcpu="], capture_output=True, text=True).stdout
    for line in ps.splitlines():
        pid, cpu = line.split()
        try:
            group = (Path(f"/proc/{pid}/autogroup").read_text().split() or ["?"])[0]
        except OSError:
            continue
        if float(cpu) > 20 and group != mine:
            busy.add(group)
    return f"on, {len(busy)} other busy sessions"


def compare(a: dict, b: dict) -> list[str]:
    """Differences between two sweeps' rows (key -> row), ignoring IGNORED columns."""
    diffs = []
    if set(a) != set(b):
        diffs.append(f"different keys: {sorted(set(a) ^ set(b))}")
    for k in sorted(set(a) & set(b)):
        for col, v in a[k].items():
            if col not in IGNORED and b[k].get(col) != v:
                diffs.append(f"{k} {col}: {v} != {b[k].get(col)}")
    return diffs


def run_pair(spec, fmu, workers: int, tmp: Path, i: int) -> dict:
    """One serial sweep, then one on a fresh LocalCluster of `workers` processes."""
    from controllers.sweep.cluster import local_cluster
    from controllers.sweep.driver import run_sweep

    quiet = dict(progress=False, plot=False, log=lambda m: None)
    load = os.getloadavg()[0]
    serial = run_sweep(spec, fmu, tmp / f"serial{i}", serial=True, **quiet)
    t0 = time.perf_counter()
    cluster = local_cluster(workers)
    startup = time.perf_counter() - t0
    try:
        dist = run_sweep(spec, fmu, tmp / f"dask{i}", scheduler=cluster.scheduler_address,
                         **quiet)
    finally:
        cluster.close()
    total = lambda res, col: sum(float(r[col]) for r in res.rows.values())
    return {"serial": serial, "dist": dist, "startup": startup, "load_1min": load,
            "serial_run_sum": total(serial, "wall_time"), "dist_run_sum": total(dist, "wall_time"),
            "serial_cpu_sum": total(serial, "cpu_time"), "dist_cpu_sum": total(dist, "cpu_time")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3,
                    help="serial/distributed pairs, alternating; the best of each is reported")
    ap.add_argument("--out", type=Path, default=RESULTS / "sweep_speedup.csv")
    args = parse(ap, argv)
    start = result_header("sweep_speedup", info={})  # the machine and versions at the end

    from controllers.cosim.build import DEFAULT_FMU, ensure_fmu
    from controllers.sweep.cli import build_parser, spec_from_args

    fmu = ensure_fmu(DEFAULT_FMU, rebuild=True)  # the FMU of this tree, not an older build
    spec = spec_from_args(build_parser().parse_args(ARGS), fmu)
    assert len(spec.runs()) == 16
    load_before, sessions_before = os.getloadavg(), autogroup()
    with tempfile.TemporaryDirectory(prefix="sweep_bench_") as tmp:
        pairs = [run_pair(spec, fmu, args.workers, Path(tmp), i) for i in range(args.repeat)]
    load_after = os.getloadavg()
    diffs = [d for p in pairs for d in compare(pairs[0]["serial"].rows, p["serial"].rows)
             + compare(pairs[0]["serial"].rows, p["dist"].rows)]
    completed = all(sum(r["status"] == "completed" for r in p[m].rows.values()) == 16
                    for p in pairs for m in ("serial", "dist"))
    best_s = min(p["serial"].wall_time for p in pairs)
    best_d = min(p["dist"].wall_time for p in pairs)
    header = {**start, **machine(),
              "load_avg_before": " ".join(f"{x:.2f}" for x in load_before),
              "load_avg_after": " ".join(f"{x:.2f}" for x in load_after),
              "autogroup_before": sessions_before, "autogroup_after": autogroup(),
              **versions(), "sweep": " ".join(ARGS),
              "speedup_best": f"{best_s / best_d:.3f}", "rows_identical": not diffs,
              "note": ("HIGH LOAD: load average above 2 on 2 cores, other processes shared the "
                       "cores; re-run on a quiet machine"
                       if max(load_before[0], load_after[0]) > 2 else "quiet machine"),
              "all_completed": completed}
    rows = [{"pair": i, "load_1min_at_start": p["load_1min"],
             "serial_wall_s": p["serial"].wall_time, "dask_wall_s": p["dist"].wall_time,
             "cluster_start_s": p["startup"],
             "speedup": p["serial"].wall_time / p["dist"].wall_time,
             "speedup_with_start": p["serial"].wall_time / (p["dist"].wall_time + p["startup"]),
             "serial_sum_run_wall_s": p["serial_run_sum"], "dask_sum_run_wall_s": p["dist_run_sum"],
             "serial_sum_run_cpu_s": p["serial_cpu_sum"], "dask_sum_run_cpu_s": p["dist_cpu_sum"],
             "identical_rows": not diffs} for i, p in enumerate(pairs)]
    header["speedup_bound_from_cpu"] = f"{workers_bound(rows, args.workers):.3f}"
    header = seal(header)
    write_csv(args.out, rows, header)
    write_markdown(args.out.with_suffix(".md"), rows, header, diffs, best_s, best_d)
    print(f"best serial {best_s:.2f} s, best {args.workers} workers {best_d:.2f} s: speed-up "
          f"{best_s / best_d:.2f}x; rows identical: {not diffs}; all completed: {completed}; "
          f"load {load_before[0]:.2f} -> {load_after[0]:.2f}")
    for d in diffs[:10]:
        print("  DIFF", d)
    return 0 if not diffs and completed else 1


def workers_bound(rows, workers: int = 2) -> float:
    """Speed-up the CPU times allow on idle cores: workers × Σ CPU serial / Σ CPU distributed."""
    return max(workers * r["serial_sum_run_cpu_s"] / r["dask_sum_run_cpu_s"] for r in rows)


def write_markdown(path: Path, rows, header, diffs, best_s, best_d):
    lines = ["# Sweep speed-up: serial vs LocalCluster", "",
             "`python benchmarks/sweep_speedup.py` (issue 13): the same 16-run sweep serially in "
             "one process and on a 2-worker LocalCluster, alternating, in one invocation.", "",
             "| pair | load (1 min) at start | serial [s] | 2 workers [s] | cluster start [s] | "
             "speed-up | with start-up | Σ run wall serial [s] | Σ run wall 2 workers [s] | "
             "Σ run CPU serial [s] | Σ run CPU 2 workers [s] |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['pair']} | {r['load_1min_at_start']:.2f} | {r['serial_wall_s']:.2f} | "
                     f"{r['dask_wall_s']:.2f} | {r['cluster_start_s']:.2f} | {r['speedup']:.2f} | "
                     f"{r['speedup_with_start']:.2f} | {r['serial_sum_run_wall_s']:.2f} | "
                     f"{r['dask_sum_run_wall_s']:.2f} | {r['serial_sum_run_cpu_s']:.2f} | "
                     f"{r['dask_sum_run_cpu_s']:.2f} |")
    lines += ["", f"- Best of each: serial {best_s:.2f} s, 2 workers {best_d:.2f} s, speed-up "
              f"**{best_s / best_d:.2f}×** (target ≥ 1.7× on 2 cores; cluster start-up, paid once "
              "per command, excluded; with it in the column above).",
              "- Result rows: " + ("identical in every column but worker, wall time and "
                                   "instantiation count, in every repetition (metrics and the θ "
                                   "digest bit for bit)." if not diffs
                                   else f"{len(diffs)} differences: {diffs[:5]}"),
              "- Σ run wall / Σ run CPU: the runs' own wall and thread CPU times. CPU equal in "
              "both modes but wall well above CPU means the runs waited for a core held by "
              "other processes (the machine is shared): the measured speed-up is then "
              "understated. With idle cores it is bounded by "
              f"{header['speedup_bound_from_cpu']}× (2 × Σ CPU serial / Σ CPU 2 workers, best "
              "pair), "
              "the Dask path's own CPU overhead included.",
              "- Autogroup (see the header): with Linux autogroup scheduling on and other "
              "sessions busy, the kernel shares the CPU between sessions first, so this "
              "benchmark's session gets about one session's share whether it runs one process "
              "or three; the serial run can get a whole core while the two workers split about "
              "one. The wall-time speed-up then measures the other sessions, not the sweep.",
              "", "Machine and versions:", ""]
    lines += [f"- {k}: {v}" for k, v in header.items()]
    write_md(path, header, "\n".join(lines))


if __name__ == "__main__":
    sys.exit(main())
