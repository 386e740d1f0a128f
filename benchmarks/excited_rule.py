"""The full model's excited-body step rule (fmu_pendulum/vibration.py): on against off, per scene.

    python benchmarks/excited_rule.py                      # the flexible scenes, ~10 min
    python benchmarks/excited_rule.py --only soft_torque

Per flexible scene of pendulum_lab.scenes whose body passes the rule's gate (the steel default does
not), in fresh subprocesses: the full model at the FMU defaults with the rule (as shipped) and
with `SolverOptions(excited_dt=None)`; the coupling Q the rule computed at every communication
step (median, 90th percentile, maximum), the steps it refined, θ against the converged reference
of benchmarks/flex_cost.py (`flex_references.json`), wall seconds per simulated second and
rejected steps. A scene whose rule never switches on runs the same bits both ways, so its "off"
run is skipped.

Results: benchmarks/results/excited_rule.{csv,md} with machine and settings in the header.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import (RESULTS, parse_or_work, result_header, run_worker, seal,  # noqa: E402
                    source_hash, write_csv, write_md)
from flex_cost import REF_CACHE, load_references, stored_reference  # noqa: E402
from pendulum_lab.scenes import FLEXIBLE, H  # noqa: E402

OUTPUTS = ("excited_rule.csv", "excited_rule.md")


def worker(c: dict) -> dict:
    from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions
    sc = FLEXIBLE[c["scene"]]
    t_end = sc.t_end
    opt = SolverOptions() if c["rule"] else SolverOptions(excited_dt=None)
    m = FullPendulum(PendulumParams(**sc.params), sc.theta0, options=opt)
    if not m.vibration.active:
        return {"gated": True, "source_hash": source_hash()}
    law = sc.law(m.rigid)
    qs, coupling = [], m.vibration.coupling

    def record(*a):
        q = coupling(*a)
        qs.append(q)
        return q
    m.vibration.coupling = record
    th = [m.theta]
    wall = time.perf_counter()
    for k in range(int(round(t_end / H))):
        m.advance(law(m.theta, m.omega, k * H), H, 0.04)
        th.append(m.theta)
    wall = time.perf_counter() - wall
    return {"theta": th, "q": qs, "wall_per_sim_s": wall / t_end, "stats": dict(m.stats),
            "source_hash": source_hash()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", help="comma-separated scene names")
    a = parse_or_work(ap, worker, argv)
    if a is None:
        return
    info, t0 = result_header("excited_rule"), time.perf_counter()
    refs = load_references()  # replayed where computed on other model sources
    if not refs:
        print(f"no references of this problem in {REF_CACHE.name}: no theta errors "
              "(python -m benchmarks flex_cost --references-only computes them)", flush=True)
    rows, hashes = [], []
    for scene in FLEXIBLE:
        if a.only and scene not in a.only.split(","):
            continue
        row = {"scene": scene}
        ref, _ = stored_reference(scene, refs)
        for rule in (True, False):
            tag = "on" if rule else "off"
            try:
                r = run_worker(Path(__file__), {"scene": scene, "rule": rule})
            except RuntimeError as e:
                row[f"{tag}_failure"] = str(e).strip().splitlines()[-1][:120]
                print(f"{scene} rule {tag}: FAILED {row[f'{tag}_failure']}", flush=True)
                if rule:
                    continue
                break
            hashes.append(r["source_hash"])
            if r.get("gated"):
                row["gated"] = True
                break
            st = r["stats"]
            row[f"{tag}_wall_per_sim_s"] = r["wall_per_sim_s"]
            row[f"{tag}_rejections"] = st["rejections"]
            row[f"{tag}_newton_per_stage"] = st["newton_iterations"] / max(1, st["stages"])
            if ref is not None:
                row[f"{tag}_theta_err"] = float(np.max(np.abs(np.array(r["theta"])
                                                              - np.array(ref["theta"]))))
            if rule:
                q = np.array(r["q"])
                row.update(q_median=float(np.median(q)), q_p90=float(np.percentile(q, 90)),
                           q_max=float(q.max()), excited_steps=st["excited_steps"],
                           comm_steps=len(q))
                print(f"{scene} rule on: {r['wall_per_sim_s']:.2f} s/s, "
                      f"{st['excited_steps']}/{len(q)} refined", flush=True)
                if st["excited_steps"] == 0:
                    break  # the same bits with the rule off
            else:
                print(f"{scene} rule off: {r['wall_per_sim_s']:.2f} s/s", flush=True)
        if "on_wall_per_sim_s" in row and "off_wall_per_sim_s" in row:
            row["cost_on_over_off"] = row["on_wall_per_sim_s"] / row["off_wall_per_sim_s"]
        rows.append(row)
    header = seal(dict(info, settings=f"H {H} s, scheme auto, dt_max 0.04, default meshes; "
                                      f"references of {REF_CACHE.name} (flex_cost.py)"
                                      + ("" if refs else ": none of this problem"),
                       total_wall_s=round(time.perf_counter() - t0, 1)), hashes)
    cols = ["scene", "q_median", "q_p90", "q_max", "excited_steps", "comm_steps",
            "on_theta_err", "off_theta_err", "on_wall_per_sim_s", "off_wall_per_sim_s",
            "cost_on_over_off", "on_rejections", "off_rejections", "on_newton_per_stage",
            "off_newton_per_stage", "gated", "on_failure", "off_failure"]
    write_csv(RESULTS / "excited_rule.csv", rows, header, cols)
    md = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    md += ["| " + " | ".join(_fmt(r.get(c, "")) for c in cols) + " |" for r in rows]
    write_md(RESULTS / "excited_rule.md", header, "\n".join(md))
    print("\n".join(md))


def _fmt(v):
    return f"{v:.3g}" if isinstance(v, float) else str(v)


if __name__ == "__main__":
    main()
