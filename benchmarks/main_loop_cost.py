"""The main job's closed loop on the full model: cost against the tutorial's scheme, and accuracy.

    python benchmarks/main_loop_cost.py     # ~3-5 min on 2 shared cores

The loop of `python -m controllers.experiment` (steel default, gravity, the PID and the LQR of
`controllers.design.defaults.make_controller`, θ 0 → π/2 in 5 s, H = 0.01 s) run through the
co-simulation master (`controllers.cosim.master.run_closed_loop`) on the model in-process, so that
what is compared is the plant's integration, not the FMI layer. Per controller, in fresh
subprocesses of one invocation:

* `auto`: the full model at the FMU's defaults (scheme auto: the midpoint rule where its
  rigid-proxy error is within budget, Yoshida's or Suzuki's composition elsewhere; newton.py);
* `yoshida4`: the same with Yoshida's composition on every step (the main job's setting until
  the seventh session);
* `tutorial`: the tutorial's scheme (pendulum_lab.tutorial_scheme: Newmark, full Newton);
* `reference`: the torque sequence the `auto` run recorded, replayed open loop into the full
  model with Yoshida's composition at internal steps of 0.0025 s (same mesh; the time
  discretization error of the others is measured against it).

Reported: wall and CPU per simulated second, stages and Newton iterations, the tutorial's wall
over each, and max |θ − θ_reference| of the replayed auto and yoshida4 torque sequences.
Results: benchmarks/results/main_loop_cost.{csv,md} with machine and settings in the header.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import (RESULTS, parse_or_work, result_header, run_worker, seal,  # noqa: E402
                    source_hash, write_csv, write_md)

OUTPUTS = ("main_loop_cost.csv", "main_loop_cost.md")

H = 0.01
DURATION = 5.0
THETA_REF = math.pi / 2
REF_DT = 0.0025
KINDS = ("auto", "yoshida4", "tutorial")
CONTROLLERS = ("pid", "lqr")


class ModelPlant:
    """A model with `step`/`advance`, `theta`, `omega` and `rigid` behind the master's plant
    interface (controllers.cosim.plants), or a recorded torque sequence replayed into it."""

    def __init__(self, model, kind: str, dt_max: float):
        self.m, self.kind, self.dt_max = model, kind, dt_max
        self.description = kind
        self.torques = []

    def initialize(self, t0: float = 0.0):
        pass

    def outputs(self):
        return self.m.theta, self.m.omega

    def step(self, Mz: float, t: float, h: float):
        self.torques.append(Mz)
        if self.kind == "tutorial":
            self.m.step(Mz, h)
        else:
            self.m.advance(Mz, h, self.dt_max)

    def rigid_properties(self):
        return self.m.rigid

    def close(self):
        pass


def _model(kind: str):
    from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions
    from pendulum_lab.tutorial_scheme import TutorialPendulum
    p = PendulumParams(gravity=True)
    if kind == "tutorial":
        return TutorialPendulum(p, 0.0)
    scheme = "auto" if kind == "auto" else "yoshida4"
    return FullPendulum(p, 0.0, options=SolverOptions(scheme=scheme))


def worker(c: dict) -> dict:
    from controllers.cosim.master import run_closed_loop
    from controllers.design.defaults import make_controller, saturation_limit
    m = _model(c["kind"])
    plant = ModelPlant(m, c["kind"], 0.04)
    cpu = time.process_time()
    if c.get("torques") is None:
        ctrl, _ = make_controller(c["controller"], m.rigid, 0.0, THETA_REF, H,
                                  saturation_limit(m.rigid))
        res = run_closed_loop(plant, ctrl, THETA_REF, DURATION, H)
        theta, wall = [float(x) for x in res.data["theta"]], res.wall_time
    else:  # replay open loop (the reference, and the accuracy check of a closed-loop run)
        plant.dt_max = c["dt_max"]
        theta, w = [m.theta], time.perf_counter()
        for Mz in c["torques"]:
            plant.step(Mz, 0.0, H)
            theta.append(m.theta)
        wall = time.perf_counter() - w
    cpu = time.process_time() - cpu
    st = dict(getattr(m, "stats", {}))
    return {"theta": theta, "torques": plant.torques, "wall_per_sim_s": wall / DURATION,
            "cpu_per_sim_s": cpu / DURATION, "stats": st,
            "stages": st.get("stages", st.get("steps", 0)),
            "newton_iterations": st.get("newton_iterations", 0), "source_hash": source_hash()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    a = parse_or_work(ap, worker, argv)
    if a is None:
        return
    info, t0, rows, hashes = result_header("main_loop_cost"), time.perf_counter(), [], []
    script = Path(__file__)
    for ctrl in CONTROLLERS:
        runs = {k: run_worker(script, dict(controller=ctrl, kind=k)) for k in KINDS}
        for k in ("auto", "yoshida4"):  # replays of the closed loop's own torque sequence
            ref = run_worker(script, dict(controller=ctrl, kind="yoshida4",
                                          torques=runs[k]["torques"], dt_max=REF_DT))
            err = np.max(np.abs(np.array(runs[k]["theta"]) - np.array(ref["theta"])))
            hashes.append(ref["source_hash"])
            runs[k]["theta_err_vs_converged"] = float(err)
        tut = runs["tutorial"]["wall_per_sim_s"]
        for k in KINDS:
            r = runs[k]
            rows.append({"controller": ctrl, "kind": k, "wall_per_sim_s": r["wall_per_sim_s"],
                         "cpu_per_sim_s": r["cpu_per_sim_s"], "stages": r["stages"],
                         "newton_iterations": r["newton_iterations"],
                         "tutorial_over_this": tut / r["wall_per_sim_s"],
                         "theta_err_vs_converged": r.get("theta_err_vs_converged", "")})
            hashes.append(r["source_hash"])
            print(rows[-1], flush=True)
    header = seal(dict(info, settings=f"steel default, gravity, theta 0 -> pi/2, {DURATION} s, "
                                      f"H {H} s, dt_max 0.04; reference: the auto/yoshida4 run's "
                                      f"torques replayed, yoshida4 at {REF_DT} s, same mesh",
                       total_wall_s=round(time.perf_counter() - t0, 1)), hashes)
    cols = ["controller", "kind", "wall_per_sim_s", "cpu_per_sim_s", "stages",
            "newton_iterations", "tutorial_over_this", "theta_err_vs_converged"]
    write_csv(RESULTS / "main_loop_cost.csv", rows, header, cols)
    fmt = lambda v: f"{v:.3g}" if isinstance(v, float) else str(v)  # noqa: E731
    md = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    md += ["| " + " | ".join(fmt(r.get(c, "")) for c in cols) + " |" for r in rows]
    write_md(RESULTS / "main_loop_cost.md", header, "\n".join(md))
    print("\n".join(md))


if __name__ == "__main__":
    main()
