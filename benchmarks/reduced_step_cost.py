"""Cost of the reduced step (the default fidelity on the steel body), in-process and through fmpy.

    python -m benchmarks reduced_step_cost [--quick]   -> benchmarks/results/reduced_step_cost.md

One run measures, each in a FRESH process:

* in-process (the process imports this checkout's fmu_pendulum): µs per communication step of
  the reduced model and of fidelity auto (which runs it) on the steel default, at H = 1 ms and
  10 ms, as the slave drives them (advance(Mz, H, dt_max), then θ and ω); and the parts of one
  internal step timed alone at H = 1 ms: an elastic half step, the rigid sub-flow, the basis
  lookup, the products of the end of the step, the whole internal step;
* through fmpy (the process loads only the built .fmu, FMU2Slave: setReal(Mz), doStep,
  getReal(θ, ω) per step, as fmu_cost.py): per step and per simulated second, the default
  fidelity on the steel body at H = 1 ms and 10 ms, and the trivial baseline fidelity rigid with
  gravity off at the same H (a closed form: what the FMI, pythonfmu and fmpy calls cost), and
  their ratio: the boundary in units of itself, comparable between a loaded and a quiet machine.

The torque is Mz = 0.2 sin(2π t) N m from rest at θ = 0 (fmu_cost.py's), over 2 s simulated.
Times are CPU seconds of the process (time.process_time: the machine is shared, and slices given
to other processes are not the model's) and wall seconds, the minimum over repeats, the configurations
interleaved (the load drifts), each FMU run a new process and instance (an instance builds its
model and its eigenbases anew).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))
from common import FMU_LOOP_HEAD, RESULTS, run_script, parse, result_header, seal, write_md  # noqa: E402

OUTPUTS = ("reduced_step_cost.md",)
TARGET = 0.05        # s wall per simulated second at H = 1 ms through fmpy (issue 23)
HS = (0.001, 0.01)

FMU_LOOP = FMU_LOOP_HEAD + """
for r in range(repeats):
    f = instance(r)
    f.exitInitializationMode()
    ref_mz, ref_out = [vr["Mz"]], [vr["theta"], vr["omega"]]
    w0, c0 = time.perf_counter(), time.process_time()
    for k in range(n):
        t = k * H
        f.setReal(ref_mz, [0.2 * math.sin(2 * math.pi * t)])
        f.doStep(t, H)
        th, om = f.getReal(ref_out)
    run = dict(wall=time.perf_counter() - w0, cpu=time.process_time() - c0, theta=th)
    f.terminate()
    f.freeInstance()
    if best is None or run["cpu"] < best["cpu"]:
        best = run
print("@@" + json.dumps(best))
"""

MODEL_LOOP = """
import json, math, sys, time
sys.path.insert(0, sys.argv[3])
from fmu_pendulum.fidelity import DEFAULT_DT_MAX, make_model
from fmu_pendulum.params import PendulumParams
T, repeats = float(sys.argv[1]), int(sys.argv[2])
best, bases = {}, []
for r in range(repeats):            # the configurations interleaved: the load drifts
    for H in (0.001, 0.01):
        for fid in ("reduced", "auto"):
            m = make_model(fid, PendulumParams())     # new: its eigenbases computed anew
            n = int(round(T / H))
            w0, c0 = time.perf_counter(), time.process_time()
            for k in range(n):
                m.advance(0.2 * math.sin(2 * math.pi * k * H), H, DEFAULT_DT_MAX)
                th, om = m.theta, m.omega
            run = dict(wall=time.perf_counter() - w0, cpu=time.process_time() - c0, theta=th)
            key = f"{fid} {H!r}"
            if key not in best or run["cpu"] < best[key]["cpu"]:
                best[key] = run
            if fid == "reduced" and H == 0.001:
                bases.append(m._bases.builds)
best["bases"] = max(bases)
print("@@" + json.dumps(best))
"""

# the parts of one internal step at H = 1 ms, each timed alone on a state of the same run
PARTS_LOOP = """
import json, math, sys, time, timeit
sys.path.insert(0, sys.argv[1])
from fmu_pendulum.params import PendulumParams
from fmu_pendulum.reduced.model import ReducedPendulum
m, H = ReducedPendulum(PendulumParams()), 1e-3
for k in range(500):
    m.advance(0.2 * math.sin(2 * math.pi * k * H), H, 0.04)
th, L, qv, P, sc = m._th, m._L, m._qv, m._P, m._scratch
s, c = math.sin(th), math.cos(th)
om = L / (m._I0 + 2.0 * P[1])
cell = m._bases.cell(th, s, c, om * om)
import numpy as np
np.dot(qv, cell.V, out=sc.X0)
x0, u0 = sc.x0.copy(), sc.u0.copy()
parts = {
    "elastic half step": lambda: m._elastic(x0, u0, cell, s, c, om, 0.1, 0.5 * H, sc.x1, sc.u1),
    "rigid sub-flow (its products and the Verlet composition)":
        lambda: m._rigid(th, L, x0, u0.copy(), cell, 0.1, H),
    "basis lookup": lambda: m._bases.cell(th, s, c, om * om),
    "into and out of the basis": lambda: (np.dot(qv, cell.V, out=sc.X0),
                                          np.dot(sc.X2, cell.VT, out=np.empty_like(qv))),
    "products of q at the end of the step": lambda: m._products(qv[0]),
    "validity margin": lambda: m.validity_margin(om, 0.1),
}
out = {}
for name, fn in parts.items():
    t = timeit.Timer(fn, timer=time.process_time)
    out[name] = min(t.repeat(number=2000, repeat=5)) / 2000
state = m.get_state()
def steps():
    m.set_state(state)
    for _ in range(200):
        m._step(0.1, H)
out["internal step (_step)"] = min(timeit.Timer(steps, timer=time.process_time)
                                   .repeat(number=5, repeat=5)) / 1000
print("@@" + json.dumps(out))
"""


def measure(T: float, repeats: int) -> dict:
    """Every measurement of the module docstring: {"model": ..., "fmu": ..., "parts": ...}; the
    FMU configurations in rounds (each a fresh process), the minimum per configuration."""
    import build_fmu
    root = str(HERE.parent)
    out = {"model": {}, "fmu": {}}
    with tempfile.TemporaryDirectory(prefix="reduced_step_cost_") as tmp:
        fmu = str(build_fmu.build(Path(tmp) / "dist"))
        out["parts"] = run_script(PARTS_LOOP, [root], tmp)
        res = run_script(MODEL_LOOP, [repr(T), str(repeats), root], tmp)
        out["bases"] = res.pop("bases")
        for key, r in res.items():
            fid, H = key.split()
            out["model"][fid, float(H)] = r
            print(f"in-process {key}: {1e6 * r['cpu'] * float(H) / T:.1f} µs/step CPU")
        for _ in range(repeats):
            for H in HS:
                for fid, grav in (("rigid", "0"), ("auto", "1")):
                    r = run_script(FMU_LOOP, [fmu, fid, grav, repr(H), repr(T), "1"], tmp)
                    if (fid, H) not in out["fmu"] or r["cpu"] < out["fmu"][fid, H]["cpu"]:
                        out["fmu"][fid, H] = r
        for (fid, H), r in out["fmu"].items():
            print(f"fmpy {fid} H={H:g}: {r['wall'] / T:.4f} s/s wall, {r['cpu'] / T:.4f} s/s CPU")
    return out


def report(res: dict, T: float) -> str:
    """The markdown body of the result."""
    us = 1e6
    lines = ["# The reduced step's cost (issue 23)", "",
             f"Steel default, Mz = 0.2 sin(2π t) N m from rest, {T:g} s simulated; CPU and wall "
             "time of the process, minimum over repeats (new instance each).", "",
             "## In-process, per communication step", "",
             "| model | H [s] | CPU µs/step | wall µs/step |", "|---|---|---|---|"]
    for (fid, H), r in res["model"].items():
        n = T / H
        lines.append(f"| {fid} | {H:g} | {us * r['cpu'] / n:.1f} | {us * r['wall'] / n:.1f} |")
    lines += ["", f"Eigenbases the reduced model computes in a run at H = 1 ms: {res['bases']} "
              f"(one at construction, then one per grid cell visited; the exact basis of every "
              f"half step would be {2 * round(T / 0.001)})."]
    lines += ["", "## Parts of one internal step (H = 1 ms, reduced, timed alone)", "",
              "| part | CPU µs |", "|---|---|"]
    lines += [f"| {k} | {us * v:.2f} |" for k, v in res["parts"].items()]
    lines += ["", "## Through fmpy (FMU2Slave: setReal, doStep, getReal per step)", "",
              "| fidelity | H [s] | CPU s/s | wall s/s | CPU µs/step | ratio to the rigid "
              "baseline (CPU, same H) |", "|---|---|---|---|---|---|"]
    for (fid, H), r in res["fmu"].items():
        base = res["fmu"]["rigid", H]["cpu"]
        name = "auto (default), steel" if fid == "auto" else "rigid, gravity off (baseline)"
        lines.append(f"| {name} | {H:g} | {r['cpu'] / T:.4f} | {r['wall'] / T:.4f} | "
                     f"{us * r['cpu'] * H / T:.1f} | {r['cpu'] / base:.2f} |")
    ratio = res["fmu"]["auto", 0.001]["cpu"] / res["fmu"]["rigid", 0.001]["cpu"]
    cost = res["fmu"]["auto", 0.001]["cpu"] / T
    lines += ["", f"Target: ≤ {TARGET} s per simulated second at H = 1 ms: "
              f"{cost:.4f} measured, {'met' if cost <= TARGET else 'not met'}. The baseline is "
              "the FMI, pythonfmu and fmpy calls alone, with the model's step the cheapest there "
              f"is; the default fidelity costs {ratio:.2f} times it."]
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="0.5 s simulated, 1 repeat")
    ap.add_argument("--repeats", type=int, default=3)
    args = parse(ap, argv)
    T, repeats = (0.5, 1) if args.quick else (2.0, args.repeats)
    info = result_header("reduced_step_cost", body="steel default (maxh 0.03, order 2)",
                         torque="Mz = 0.2 sin(2 pi t) N m held per step", simulated_s=T,
                         repeats=repeats, timer="time.process_time and time.perf_counter")
    res = measure(T, repeats)
    write_md(RESULTS / "reduced_step_cost.md", seal(info), report(res, T))
    print(f"wrote {RESULTS / 'reduced_step_cost.md'}")


if __name__ == "__main__":
    main()
