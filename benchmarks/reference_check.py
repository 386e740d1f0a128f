"""Are flex_cost's references converged in time? Their scheme against a 16× finer Suzuki run.

`benchmarks/flex_cost.py` judges every fidelity against a reference on the twice-finer mesh with
yoshida4 at internal steps of 0.0025 s, and the issues' tolerance is 1e-4 rad. A reference is
only a reference if its own time error is well below that. Yoshida's error constant is ~25×
Suzuki's, and on the soft body spinning at 0.45 Ω₁ yoshida4 at 0.0025 s is 6e-3 rad off
(benchmarks/reduced_spin.py), so this checks every scene: on the body's default mesh (the time
error hardly depends on the mesh), max |θ| difference over the scene between

* `yoshida4 0.0025`: the references' time discretization, and
* `suzuki4 0.000625`: four times smaller steps with the 25× more accurate composition.

    python benchmarks/reference_check.py [--only soft_torque,...] [--t-end T]

Writes benchmarks/results/reference_check.md.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import RESULTS, parse, result_header, seal, write_md  # noqa: E402

from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions  # noqa: E402
from fmu_pendulum.errors import StepFailure  # noqa: E402
from pendulum_lab.scenes import FLEXIBLE, H  # noqa: E402

RUNS = (("yoshida4", 0.0025), ("suzuki4", 0.000625))
OUTPUTS = ("reference_check.md",)


def theta_trajectory(scene: str, scheme: str, dt_max: float, t_end: float) -> np.ndarray:
    sc = FLEXIBLE[scene]
    m = FullPendulum(PendulumParams(**sc.params), sc.theta0, 0.0, SolverOptions(scheme=scheme))
    law = sc.law(m.rigid)
    th = [m.theta]
    for k in range(int(round(t_end / H))):
        m.advance(law(m.theta, m.omega, k * H), H, dt_max)
        th.append(m.theta)
    return np.array(th)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", help="comma-separated scenes (default: all)")
    ap.add_argument("--t-end", type=float, help="horizon [s] (default: the scene's)")
    args = parse(ap, argv)
    info = result_header("reference_check")
    names = args.only.split(",") if args.only else list(FLEXIBLE)
    lines = ["# Time convergence of flex_cost's references (benchmarks/reference_check.py)", "",
             "Default mesh of each body, H = 0.01; max |θ(yoshida4, dt_max 0.0025) − "
             "θ(suzuki4, dt_max 0.000625)| over the scene.", "",
             "| scene | horizon [s] | max θ difference [rad] | wall [s] | verdict |",
             "|---|---|---|---|---|"]
    for scene in names:
        t_end = args.t_end or FLEXIBLE[scene].t_end
        t0 = time.perf_counter()
        try:
            a, b = (theta_trajectory(scene, s, dt, t_end) for s, dt in RUNS)
        except StepFailure as e:
            lines.append(f"| {scene} | {t_end} | | {time.perf_counter() - t0:.0f} | "
                         f"fails: {e.kind} |")
            print(lines[-1], flush=True)
            continue
        d = float(np.abs(a - b).max())
        verdict = "converged (< 1e-5)" if d < 1e-5 else "**not converged to 1e-5**"
        lines.append(f"| {scene} | {t_end} | {d:.2e} | {time.perf_counter() - t0:.0f} | {verdict} |")
        print(lines[-1], flush=True)
    write_md(RESULTS / "reference_check.md", seal(info), "\n".join(lines))


if __name__ == "__main__":
    sys.exit(main())
