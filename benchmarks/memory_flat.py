"""Clean exit and flat memory of the FMU's instances (issue 24), with the acceptance counts.

    python benchmarks/memory_flat.py [--baseline REV]   -> benchmarks/results/memory_flat.md

Every measurement runs in a FRESH process that sees only the built .fmu through fmpy (the test
drivers' runner, tests/drivers/fmu_exit.py, which ends with a normal interpreter exit):
1. resets: one instance at full fidelity, 100 x (fmi2Terminate, fmi2Reset, setupExperiment,
   initialization, one 0.01 s step); RSS after the first initialization and after each reset;
2. cycles: 20 x (instantiate, initialize at full fidelity, one step, terminate, free); RSS after
   each cycle;
3. fresh processes: 50 processes, each instantiating, stepping and freeing one instance (full,
   reduced, rigid in turn) and exiting normally: exit status, abort messages on stderr, and
   whether the export library still held its PyState when the C exit handlers started (the
   use-after-free behind the aborts, fmu_pendulum/pythonfmu_fixes.py);
4. a sweep: `python -m controllers.sweep --workers 2` (4 runs at full fidelity), exit status and
   abort messages of the command and its two Dask workers.
"Live" is the RSS after gc.collect() and malloc_trim(0) at the end of a process: memory still in
use, without what glibc keeps for reuse.

--baseline REV also builds the FMU of commit REV (git archive, its own build_fmu.py) and runs
1 to 4 on it in the same invocation (4 with that commit's controllers), for the before/after
comparison of one machine state.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(HERE))
from common import RESULTS, git_commit, parse, result_header, seal, write_md  # noqa: E402
from fmu_helpers import MARK, driver_process  # noqa: E402

OUTPUTS = ("memory_flat.md",)
EXIT_MARK = "@@EXIT@@"  # tests/drivers/fmu_exit.py
ABORTS = ("corrupted", "double free", "free(): invalid", "malloc(): ", "Fatal Python error",
          "Segmentation fault", "Aborted")
FIDELITIES = ("full", "reduced", "rigid")


def build(tree: Path, dest: Path) -> str:
    proc = subprocess.run([sys.executable, str(tree / "build_fmu.py"), "--dest", str(dest)],
                          cwd=tree, capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        raise RuntimeError(f"build_fmu.py of {tree} failed:\n{proc.stdout}{proc.stderr}")
    return proc.stdout.strip().splitlines()[-1]


def result(proc, mark=MARK):
    """The driver call's result (MARK lines: {"id", "result" | "error"}) or the exit probe's."""
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith(mark)]
    if not line:
        return None
    out = json.loads(line[-1][len(mark):])
    return out.get("result") if mark == MARK else out


def aborts(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if any(a in ln for a in ABORTS)]


def driver(fmu, name, **kwargs) -> dict:
    proc = driver_process(fmu, name, timeout=3600, **kwargs)
    res = result(proc)
    if res is None:
        raise RuntimeError(f"{name} failed (rc {proc.returncode}):\n{proc.stderr[-3000:]}")
    return dict(res, rc=proc.returncode, aborts=aborts(proc.stderr))


def fresh_runs(fmu, n: int) -> dict:
    rcs, abort_lines, live, failed = [], [], 0, []
    for k in range(n):
        proc = driver_process(fmu, "fmu_exit.exit_state", copies=1, cycles=1,
                              fidelities=[FIDELITIES[k % 3]])
        rcs.append(proc.returncode)
        abort_lines += aborts(proc.stderr)
        at_exit = result(proc, EXIT_MARK)
        if result(proc) is None or at_exit is None:
            failed.append((k, proc.returncode, proc.stderr[-500:]))
        elif at_exit["live_pystate"][0]:
            live += 1
    return {"n": n, "rc_nonzero": sum(rc != 0 for rc in rcs), "rcs": sorted(set(rcs)),
            "abort_lines": abort_lines, "live_pystate_at_exit": live, "incomplete": failed}


def sweep(tree: Path, fmu: str, out: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("CONTROLLERS_SWEEP_EXIT")}
    env["PYTHONPATH"] = str(tree)
    args = [sys.executable, "-m", "controllers.sweep", "--fmu", fmu, "--no-progress",
            "--no-plot", "--sweep", "gain_scale=0.5:2:4", "--fidelity", "full", "--t-end", "0.3",
            "--workers", "2", "--out", str(out)]
    start = time.perf_counter()
    proc = subprocess.run(args, cwd=tree, env=env, capture_output=True, text=True, timeout=1800)
    return {"rc": proc.returncode, "abort_lines": aborts(proc.stdout + proc.stderr),
            "wall": time.perf_counter() - start,
            "summary": (proc.stdout.strip().splitlines() or [""])[-1]}


def measure(label: str, tree: Path, fmu: str, a, tmp: Path) -> dict:
    print(f"[{label}] {a.resets} resets ...", flush=True)
    resets = driver(fmu, "fmu_exit.reset_memory", resets=a.resets, fidelity="full")
    print(f"[{label}] {a.cycles} instantiate/free cycles ...", flush=True)
    cycles = driver(fmu, "fmu_exit.cycle_memory", cycles=a.cycles, fidelity="full")
    print(f"[{label}] {a.runs} fresh processes ...", flush=True)
    runs = fresh_runs(fmu, a.runs)
    print(f"[{label}] 2-worker sweep ...", flush=True)
    sw = sweep(tree, fmu, tmp / f"sweep_{label}")
    return {"label": label, "resets": resets, "cycles": cycles, "runs": runs, "sweep": sw}


def mb(x):
    return f"{x:.1f}"


def report(rows: list[dict], header: dict, a) -> str:
    lines = ["# Clean exit and flat memory of the FMU's instances (issue 24)", "",
             "`python benchmarks/memory_flat.py" + (f" --baseline {a.baseline}" if a.baseline
                                                    else "") + "`; RSS in MB, each part in a "
             "fresh process through fmpy (see the script's docstring). Acceptance: no abort and "
             "exit status 0 in 50 fresh processes and the 2-worker sweep; 100 resets at full "
             "fidelity and 20 instantiate/free cycles each grow the process by < 10 MB.", ""]
    lines += ["| FMU | resets: RSS after init -> after reset 1 -> after reset N | growth "
              "(from init / from reset 1) | live at end | s per reset | cycles: RSS after "
              "cycle 1 -> cycle N | growth | live at end |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        rs, cy = r["resets"], r["cycles"]
        rss, crss = rs["rss"], cy["rss"]
        wall = sorted(rs["wall"])
        lines.append(
            f"| {r['label']} | {mb(rss[0])} -> {mb(rss[1])} -> {mb(rss[-1])} (N = {len(rss) - 1})"
            f" | {rss[-1] - rss[0]:+.1f} / {rss[-1] - rss[1]:+.1f} | {mb(rs['live_end'])} | "
            f"{wall[len(wall) // 2]:.2f} (median) | {mb(crss[0])} -> {mb(crss[-1])} "
            f"(N = {len(crss)}) | {crss[-1] - crss[0]:+.1f} | {mb(cy['live_end'])} |")
    lines += ["", "| FMU | fresh processes | exit status != 0 | abort lines | PyState still "
              "set at C exit | sweep --workers 2: status, abort lines |", "|---|---|---|---|---|---|"]
    for r in rows:
        ru, sw = r["runs"], r["sweep"]
        lines.append(f"| {r['label']} | {ru['n']} | {ru['rc_nonzero']} (statuses {ru['rcs']}) | "
                     f"{len(ru['abort_lines'])} | {ru['live_pystate_at_exit']} of {ru['n']} | "
                     f"{sw['rc']}, {len(sw['abort_lines'])} |")
    for r in rows:
        msgs = sorted(set(r["runs"]["abort_lines"] + r["sweep"]["abort_lines"]))
        if msgs:
            lines += ["", f"{r['label']}: abort messages seen: " + "; ".join(f"`{m}`"
                                                                             for m in msgs)]
        if r["runs"]["incomplete"]:
            lines += ["", f"{r['label']}: processes without both result lines: "
                      f"{r['runs']['incomplete']}"]
    lines += ["", "- Growth from reset 1 leaves out the step of the first reset (the second model "
              "does not fit exactly into the memory the first one freed; see the RSS lists).",
              "- Live at end: resets with the instance still alive, cycles after the last "
              "free (a freed instance's model is collected when the next one is made, so the "
              "RSS after each cycle includes one freed model).",
              "- Without the slave's workarounds the dropped instances wait for Python's own "
              "full collection, whose timing varies: the baseline's cycle figure varies between "
              "runs."]
    lines += ["", "RSS after each reset (every 10th) and after each cycle:", ""]
    for r in rows:
        rss = r["resets"]["rss"]
        lines.append(f"- {r['label']} resets: " + ", ".join(mb(x) for x in rss[::10]) + f", "
                     f"{mb(rss[-1])}")
        lines.append(f"- {r['label']} cycles: " + ", ".join(mb(x) for x in r["cycles"]["rss"]))
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resets", type=int, default=100)
    ap.add_argument("--cycles", type=int, default=20)
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--baseline", help="git revision to compare with (e.g. the commit before "
                                       "the workarounds)")
    ap.add_argument("--out", default=str(RESULTS / "memory_flat.md"))
    a = parse(ap, argv)
    from importlib import metadata

    header = result_header("memory_flat", fmpy=metadata.version("fmpy"),
                           pythonfmu=metadata.version("pythonfmu"),
                           memory_probe="VmRSS of the driver process (/proc/self/status)",
                           resets=a.resets, cycles=a.cycles, runs=a.runs)
    rows = []
    with tempfile.TemporaryDirectory(prefix="memory_flat_") as tmp:
        tmp = Path(tmp)
        fmu = build(ROOT, tmp / "current")
        rows.append(measure(f"this checkout ({git_commit()})", ROOT, fmu, a, tmp))
        if a.baseline:
            tree = tmp / "baseline_tree"
            tree.mkdir()
            archive = subprocess.run(["git", "archive", a.baseline], cwd=ROOT, check=True,
                                     capture_output=True).stdout
            subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
            base = build(tree, tmp / "baseline")
            rows.append(measure(f"baseline {a.baseline}", tree, base, a, tmp))
            header["baseline"] = f"{a.baseline}: its own build_fmu.py and controllers"
    header["load_avg_1min_end"] = round(os.getloadavg()[0], 2)
    write_md(Path(a.out), seal(header), report(rows, header, a))
    print(Path(a.out).read_text())
    bad = [r["label"] for r in rows[:1]
           if r["runs"]["rc_nonzero"] or r["runs"]["abort_lines"] or r["sweep"]["rc"]
           or r["sweep"]["abort_lines"] or r["runs"]["live_pystate_at_exit"]]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
