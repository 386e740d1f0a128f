"""Run the README's example commands and record what they print, for the numbers the README
and the user guide quote.

    python benchmarks/examples.py [--only main_job,flexible_link,sweep_example,test_suite]

Writes, per example, benchmarks/results/<name>.txt (machine and versions, then each command with
its wall time and its output) and copies the figure the command draws to docs/figures/:

- main_job:       python -m controllers.experiment --rebuild (the steel PID and LQR, full FEM in
                  the loop; the FMU built first, as on a fresh clone)
                  -> docs/figures/closed_loop.png
- flexible_link:  python -m controllers.experiment --scene soft (the damped soft link), the same
                  on the rigid fidelity and undamped, and the rejected tip-feedback design
                  (examples/tip_feedback.py) for 2 s; the three CSVs to
                  benchmarks/results/flexible_link/ -> docs/figures/flexible_link.png
- sweep_example:  the README's 84-run sweep on a 2-worker LocalCluster
                  -> docs/figures/sweep.png
- test_suite:     python -m pytest -q, the README's second command without the install

About 3-4 minutes on 2 idle cores; the test suite, run only when named in --only, about 8 more.
The outputs go to a temporary folder; the main job builds dist/FEMPendulum.fmu first, as the
README's first command does on a fresh clone.
"""
from __future__ import annotations

import argparse
import csv
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import ROOT, RESULTS, header_lines, parse, result_header, seal  # noqa: E402

OUTPUTS = ("main_job.txt", "flexible_link.txt", "flexible_link/*.csv", "sweep_example.txt",
           "test_suite.txt")

FIGURES = ROOT / "docs" / "figures"
PY = [sys.executable]
# the figure each example draws (in its temporary output) -> its name in docs/figures/
FIGURE = {"main_job": ("steel/closed_loop.png", "closed_loop.png"),
          "flexible_link": ("soft_full/closed_loop.png", "flexible_link.png"),
          "sweep_example": ("sweep/sweep.png", "sweep.png")}


def examples(tmp: Path) -> dict[str, list[tuple[list[str], Path | None]]]:
    """name -> [(command, output folder or None)]: the README's commands with --out in tmp."""
    exp = PY + ["-m", "controllers.experiment", "--no-progress"]
    return {
        "main_job": [(exp + ["--rebuild", "--out", str(tmp / "steel")], tmp / "steel")],
        "flexible_link": [
            (exp + ["--scene", "soft", "--out", str(tmp / "soft_full")], tmp / "soft_full"),
            (exp + ["--scene", "soft", "--fidelity", "rigid", "--out", str(tmp / "soft_rigid")],
             tmp / "soft_rigid"),
            (exp + ["--scene", "soft", "--param", "damping_ratio=0", "--out",
                    str(tmp / "soft_undamped")], tmp / "soft_undamped"),
            (PY + ["examples/tip_feedback.py", "--no-progress", "--scene", "soft",
                   "--controller", "tipfb", "--duration", "2", "--no-replay", "--no-plot",
                   "--out", str(tmp / "soft_tipfb")], tmp / "soft_tipfb"),
        ],
        "sweep_example": [(PY + ["-m", "controllers.sweep", "--controller", "pid,lqr",
                                 "--sweep", "gain_scale=0.5:2:7", "--sweep", "sat_factor=1.5:4:6",
                                 "--fidelity", "reduced", "--t-end", "5", "--workers", "2",
                                 "--no-progress", "--out", str(tmp / "sweep")], tmp / "sweep")],
        "test_suite": [(PY + ["-m", "pytest", "-q", "-p", "no:cacheprovider"], None)],
    }


def shown(cmd: list[str], tmp: Path) -> str:
    """The command as a user types it (python -m ..., without the temporary --out)."""
    words = ["python"] + cmd[1:]
    if "--out" in words:
        i = words.index("--out")
        del words[i:i + 2]
    return " ".join(w for w in words if w != "--no-progress")


def sweep_summary(out: Path) -> str:
    """Rows by status and the runs' summed wall time, from the sweep's runs.csv."""
    with open(out / "runs.csv", newline="") as f:
        rows = list(csv.DictReader(ln for ln in f if not ln.startswith("#")))
    status = {}
    for r in rows:
        status[r["status"]] = status.get(r["status"], 0) + 1
    busy = sum(float(r["wall_time"] or 0) for r in rows)
    return (f"runs.csv: {len(rows)} rows, {status}; the runs' own wall times sum to "
            f"{busy:.1f} s")


def tip_growth(out: Path) -> str:
    """Peak-to-peak tip deflection per 0.1 s and the spectrum's peak after 0.5 s of the
    tip-feedback run: whether the higher modes grow (spillover)."""
    import numpy as np
    from controllers.cosim.master import read_csv
    data = read_csv(out / "closed_loop.csv")
    t, tip = data["time"], data["tipfb_fem_tip_deflection"]
    spans = [f"{a:.1f} s {np.ptp(tip[(t >= a - 1e-9) & (t < a + 0.1 - 1e-9)]):.2e}"
             for a in np.arange(0.0, t[-1] - 1e-9, 0.1)]
    late = t > 0.5
    x = tip[late] - tip[late].mean()
    f = np.fft.rfftfreq(len(x), t[1] - t[0])
    return ("tip peak-to-peak [m] per 0.1 s from: " + "; ".join(spans) +
            f"\nlargest line of the tip spectrum after 0.5 s: {f[np.argmax(abs(np.fft.rfft(x)))]:.1f} Hz")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", default="main_job,flexible_link,sweep_example",
                    help="comma-separated subset of main_job, flexible_link, sweep_example, "
                         "test_suite (default: all but test_suite)")
    args = parse(ap, argv)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    with tempfile.TemporaryDirectory(prefix="examples_") as tmpdir:
        tmp = Path(tmpdir)
        todo = examples(tmp)
        names = [n for n in todo if n in args.only.split(",")]
        for name in names:
            info = result_header("examples", example=name)
            lines = [f"{name}: recorded by python -m benchmarks examples"]
            for cmd, out in todo[name]:
                load0 = os.getloadavg()[0]
                t0 = time.perf_counter()
                proc = subprocess.run(cmd, cwd=ROOT, env=env, text=True, capture_output=True)
                wall = time.perf_counter() - t0
                if proc.returncode != 0 and name != "test_suite":
                    raise SystemExit(f"{shown(cmd, tmp)} failed:\n{proc.stdout}\n{proc.stderr}")
                output = proc.stdout
                if name == "test_suite":  # the summary: failed tests by name, and the counts
                    output = output[output.find("=== short test summary"):] \
                        if "=== short test summary" in output else output.splitlines()[-1]
                lines += ["", f"## {shown(cmd, tmp)}", "",
                          f"exit status {proc.returncode}, wall {wall:.1f} s, load average (1 min) {load0:.2f} before and "
                          f"{os.getloadavg()[0]:.2f} after", "", "```",
                          output.replace(str(tmp), "<out>").replace(f"{ROOT}/", "").rstrip(),
                          "```"]
                if name == "sweep_example":
                    lines += ["", sweep_summary(out)]
                elif "tipfb" in cmd:
                    lines += ["", tip_growth(out)]
            info = seal(info)
            (RESULTS / f"{name}.txt").write_text("\n".join(header_lines(info)) + "\n\n"
                                                 + "\n".join(lines) + "\n")
            print(f"wrote {RESULTS / (name + '.txt')}")
            if name in FIGURE:
                source, dest = FIGURE[name]
                shutil.copyfile(tmp / source, FIGURES / dest)
            if name == "flexible_link":
                for run in ("soft_full", "soft_rigid", "soft_undamped"):
                    dest = RESULTS / "flexible_link" / f"{run}.csv"
                    dest.parent.mkdir(parents=True, exist_ok=True)
                    dest.write_text("\n".join(header_lines(info)) + "\n"
                                    + (tmp / run / "closed_loop.csv").read_text())


if __name__ == "__main__":
    main()
