"""Cost of the FMU per simulated second through fmpy, per fidelity (issue 6, acceptance 2).

    python benchmarks/fmu_cost.py [--quick]   -> benchmarks/results/fmu_cost.csv

Builds dist-like FEMPendulum.fmu into a temporary folder, then runs every configuration in a
FRESH process that loads only the .fmu through fmpy's FMU2Slave (as any master would) and
drives it with a sinusoidal torque Mz = 0.2 sin(2π t) N m held over each communication step H:
per step setReal(Mz), doStep, getReal(θ, ω). Wall time of that loop (min over repeats, each a
new instance) divided by the simulated time is "s wall per sim s".

Baselines in the same run:
- floor: the same loop on fidelity="rigid" with gravity off, whose step is a closed form
  (≈ 0.4 µs): what the FMI/pythonfmu/fmpy call chain alone costs;
- model: the model's own `advance` called directly in a process that imports fmu_pendulum
  (no FMU), so FMU overhead = FMU − model.
The split of the FMU loop into setReal / doStep / getReal is timed per call.
Default mesh (maxh 0.03, what the FMU starts with); full only at H = 0.01 over 0.2 s (slow).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))
from common import FMU_LOOP_HEAD, RESULTS, run_script, parse, result_header, seal, write_csv  # noqa: E402

OUTPUTS = ("fmu_cost.csv",)

# name: (fidelity, gravity, H [s], simulated time [s])
CONFIGS = {
    "floor (rigid, gravity off)": ("rigid", False, 0.001, 2.0),
    "reduced, gravity on": ("reduced", True, 0.001, 2.0),
    "reduced, gravity off": ("reduced", False, 0.001, 2.0),
    "rigid, gravity on (DOP853)": ("rigid", True, 0.001, 2.0),
    "full, gravity on": ("full", True, 0.01, 0.2),
}

FMU_LOOP = FMU_LOOP_HEAD + """
for r in range(repeats):
    f = instance(r)
    t0 = time.perf_counter()
    f.exitInitializationMode()
    t_init = time.perf_counter() - t0
    ref_mz, ref_out = [vr["Mz"]], [vr["theta"], vr["omega"]]
    pc = time.perf_counter
    t_set = t_step = t_get = 0.0
    start = pc()
    t = 0.0
    for k in range(n):
        a = pc()
        f.setReal(ref_mz, [0.2 * math.sin(2 * math.pi * t)])
        b = pc()
        f.doStep(t, H)
        c = pc()
        th, om = f.getReal(ref_out)
        e = pc()
        t_set += b - a; t_step += c - b; t_get += e - c
        t = (k + 1) * H
    wall = pc() - start
    f.terminate(); f.freeInstance()
    run = dict(wall=wall, set=t_set, step=t_step, get=t_get, init=t_init, theta=th)
    if best is None or wall < best["wall"]:
        best = run
print("@@" + json.dumps(best))
"""

MODEL_LOOP = """
import json, math, sys, time
sys.path.insert(0, sys.argv[7])
from fmu_pendulum.fidelity import DEFAULT_DT_MAX, make_model
from fmu_pendulum.full.options import SolverOptions
from fmu_pendulum.params import PendulumParams
_, fidelity, gravity, H, T, repeats = sys.argv[1:7]
gravity, H, T, repeats = gravity == "1", float(H), float(T), int(repeats)
n = int(round(T / H))
best = None
for r in range(repeats):
    m = make_model(fidelity, PendulumParams(gravity=gravity), 0.0, 0.0, SolverOptions())
    pc = time.perf_counter
    start = pc()
    t = 0.0
    for k in range(n):
        m.advance(0.2 * math.sin(2 * math.pi * t), H, DEFAULT_DT_MAX)
        th, om = m.theta, m.omega
        t = (k + 1) * H
    wall = pc() - start
    if best is None or wall < best["wall"]:
        best = dict(wall=wall, theta=th)
print("@@" + json.dumps(best))
"""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="0.5 s simulated, 1 repeat")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(RESULTS / "fmu_cost.csv"))
    args = parse(ap, argv)
    info = result_header("fmu_cost")
    import build_fmu

    repeats = 1 if args.quick else args.repeats
    rows = []
    with tempfile.TemporaryDirectory(prefix="fmu_cost_") as tmp:
        fmu = str(build_fmu.build(Path(tmp) / "dist"))
        for name, (fidelity, gravity, H, T) in CONFIGS.items():
            if args.quick:
                T = min(T, 0.5 if fidelity != "full" else 0.05)
            common = [fidelity, "1" if gravity else "0", repr(H), repr(T), str(repeats)]
            r = run_script(FMU_LOOP, [fmu, *common], tmp)
            m = run_script(MODEL_LOOP, ["-", *common, str(HERE.parent)], tmp)
            n = round(T / H)
            row = dict(case=name, fidelity=fidelity, gravity=gravity, H_s=H, sim_time_s=T,
                       steps=n, fmu_wall_per_sim_s=r["wall"] / T,
                       model_wall_per_sim_s=m["wall"] / T,
                       fmu_overhead_per_sim_s=(r["wall"] - m["wall"]) / T,
                       us_per_step_fmu=1e6 * r["wall"] / n, us_setReal=1e6 * r["set"] / n,
                       us_doStep=1e6 * r["step"] / n, us_getReal=1e6 * r["get"] / n,
                       us_per_step_model=1e6 * m["wall"] / n, init_s=r["init"],
                       theta_end_fmu=r["theta"], theta_end_model=m["theta"])
            rows.append(row)
            print(f"{name:30s} H={H:<6g} FMU {row['fmu_wall_per_sim_s']:.4f} s/s "
                  f"({row['us_per_step_fmu']:.1f} µs/step: set {row['us_setReal']:.1f}, "
                  f"doStep {row['us_doStep']:.1f}, get {row['us_getReal']:.1f}); model alone "
                  f"{row['model_wall_per_sim_s']:.4f} s/s; init {row['init_s']:.2f} s",
                  flush=True)
    floor = rows[0]["fmu_wall_per_sim_s"]
    for row in rows:
        # per-step floor scaled to the row's step count: cost relative to the bare call chain
        row["ratio_to_floor_same_H"] = (row["us_per_step_fmu"] / rows[0]["us_per_step_fmu"])
    header = seal(dict(info, mesh="default (maxh 0.03, order 2)",
                       torque="Mz = 0.2 sin(2 pi t) N m, held per step", repeats=repeats,
                       loop="setReal(Mz), doStep, getReal(theta, omega) per step, fmpy FMU2Slave",
                       floor_s_per_sim_s=f"{floor:.4f}",
                       target="reduced <= 0.1 s wall per simulated second at H = 1 ms (issue 6)"))
    write_csv(Path(args.out), rows, header)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
