"""Reduced model on the flexible scenes against the converged full model; build times.

Per scene (soft E = 1e8, very_soft E = 1e7, slender r_rod = 4 mm, slender_2mm r_rod = 2 mm) and
variant (swing: released from π/2 under gravity, zero torque; torque: ±2 N m square wave at 1 Hz
from rest, gravity on), communication step H = 0.01 s:
- full  = FullPendulum, scheme yoshida4, dt_max 0.00125 (its time error on very_soft: 2.5e-7 rad
  and 0.4 % of the tip peak against dt_max 0.000625);
- reduced = ReducedPendulum at its defaults, advance(H, dt_max = H);
both on the body's default mesh (sizing.py). Measured: max |θ_red − θ_full|,
max |tip_red − tip_full| / max |tip_full| (pendulum_lab/tip.py), the spin fraction max |ω|/Ω₁
reached, the reduced model's failure if any (and the full model's), and the build time of the
reduced model in a fresh process (mesh generation included).
Every job runs in its own subprocess, one at a time.
Run: python benchmarks/reduced_flex.py  (→ benchmarks/results/reduced_flex.csv and .md)
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import (RESULTS, ROOT, parse, result_header, seal, source_hash,  # noqa: E402
                    write_csv, write_md as write_md_file)

OUTPUTS = ("reduced_flex.csv", "reduced_flex.md")

SCENES = {"soft": dict(E=1e8), "very_soft": dict(E=1e7), "slender": dict(r_rod=0.004),
          "slender_2mm": dict(r_rod=0.002)}
H, DT_FULL = 0.01, 0.00125
HORIZON = {("very_soft", "swing"): 2.0}


def torque(variant, t):
    if variant == "swing":
        return 0.0
    return 2.0 if (t % 1.0) < 0.5 - 1e-9 else -2.0


def _env(tree=ROOT):
    return dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1")


def job_build(scene):
    t0 = time.perf_counter()
    from fmu_pendulum import PendulumParams
    from fmu_pendulum.reduced.model import ReducedPendulum
    t1 = time.perf_counter()
    r = ReducedPendulum(PendulumParams(**SCENES[scene]), 1.0)
    t2 = time.perf_counter()
    return dict(import_s=t1 - t0, build_s=t2 - t1, ndof=int(r.ops.X.size),
                f1_Hz=float(r.modes.frequencies[0]), m=int(r.m))


def job_run(scene, variant):
    import numpy as np
    from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions
    from fmu_pendulum.reduced.model import ReducedPendulum
    from pendulum_lab.tip import head_mean_vector, tip_deflection
    p = PendulumParams(**SCENES[scene])
    th0 = math.pi / 2 if variant == "swing" else 0.0
    red = ReducedPendulum(p, th0, guard=False)   # measure the model, not its guard
    full = FullPendulum(p, th0, 0.0, SolverOptions(scheme="yoshida4"), mesh=red.mesh)
    tv = head_mean_vector(red)
    n = int(round(HORIZON.get((scene, variant), 1.0) / H))
    rows, failure, full_failure, t_red, t_full, eps = [], "", "", 0.0, 0.0, 0.0
    for k in range(n):
        Mz = torque(variant, k * H)
        t = time.perf_counter()
        try:
            full.advance(Mz, H, DT_FULL)
        except Exception as e:  # noqa: BLE001 -- recorded: the comparison ends here
            full_failure = f"{type(e).__name__} at t={k * H:.2f}: {e}"
            break
        t_full += time.perf_counter() - t
        if not failure:
            t = time.perf_counter()
            try:
                red.advance(Mz, H, H)
            except Exception as e:  # noqa: BLE001 -- recorded, the full run goes on
                failure = f"{type(e).__name__} at t={k * H:.2f}: {e}"
            t_red += time.perf_counter() - t
        eps = max(eps, red.deflection_ratio(full.omega, Mz))
        rows.append((full.theta, full.omega, tip_deflection(full, tv),
                     red.theta, tip_deflection(red, tv), bool(failure)))
    a = np.array(rows, dtype=float)
    ok = a[:, 5] == 0
    Om1 = 2 * math.pi * red.modes.frequencies[0]
    return dict(ndof=int(red.ops.X.size), f1_Hz=Om1 / (2 * math.pi), horizon_s=len(rows) * H,
                theta_err=float(np.max(np.abs(a[ok, 3] - a[ok, 0]))),
                tip_peak_m=float(np.max(np.abs(a[:, 2]))),
                tip_err_rel=float(np.max(np.abs(a[ok, 4] - a[ok, 2])) / np.max(np.abs(a[:, 2]))),
                spin_fraction=float(np.max(np.abs(a[:, 1])) / Om1),
                static_deflection_ratio=float(red.static_deflection_ratio),
                deflection_ratio_max=eps, failure=failure, full_failure=full_failure,
                wall_full_s=t_full, wall_reduced_s=t_red)


def run_job(args):
    r = subprocess.run([sys.executable, __file__, "--job", json.dumps(args)], env=_env(),
                       text=True, capture_output=True)
    if r.returncode:
        raise RuntimeError(r.stderr[-2000:])
    return json.loads(r.stdout.strip().splitlines()[-1])


def main(argv=None):
    parse(argparse.ArgumentParser(description=__doc__.splitlines()[0]), argv)
    info, rows, hashes = result_header("reduced_flex"), [], []
    for scene in SCENES:
        b = run_job(["build", scene])
        hashes.append(b.pop("source_hash"))
        rows.append(dict(kind="build", scene=scene, **b, uptime_load=os.getloadavg()[0]))
        print(rows[-1], flush=True)
        for variant in ("swing", "torque"):
            r = run_job(["run", scene, variant])
            hashes.append(r.pop("source_hash"))
            rows.append(dict(kind="run", scene=scene, variant=variant, **r,
                             uptime_load=os.getloadavg()[0]))
            print(rows[-1], flush=True)
    header = seal(info, hashes)
    write_csv(RESULTS / "reduced_flex.csv", rows, header)
    write_md(rows, header)


def write_md(rows, header):
    lines = ["# Reduced model on the flexible scenes (benchmarks/reduced_flex.py)", "",
             "| scene | variant | dofs | f1 [Hz] | horizon [s] | max θ err [rad] | tip err [% of peak] "
             "| tip peak [m] | spin fraction | static defl./length | failure | full model's failure |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["kind"] == "run":
            lines.append(f"| {r['scene']} | {r['variant']} | {r['ndof']} | "
                         f"{r['f1_Hz']:.2f} | {r['horizon_s']:.0f} | {r['theta_err']:.2e} | "
                         f"{100 * r['tip_err_rel']:.2f} | {r['tip_peak_m']:.2e} | "
                         f"{r['spin_fraction']:.3f} | {r['static_deflection_ratio']:.2e} | "
                         f"{r['failure'] or 'none'} | {r['full_failure'] or 'none'} |")
    lines += ["", "| scene | dofs | build [s] (fresh process, mesh included) | import [s] | load |",
              "|---|---|---|---|---|"]
    for r in rows:
        if r["kind"] == "build":
            lines.append(f"| {r['scene']} | {r['ndof']} | {r['build_s']:.2f} | "
                         f"{r['import_s']:.2f} | {r['uptime_load']:.2f} |")
    write_md_file(RESULTS / "reduced_flex.md", header, "\n".join(lines))


if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[1] == "--job":
        a = json.loads(sys.argv[2])
        out = job_build(a[1]) if a[0] == "build" else job_run(a[1], a[2])
        out["source_hash"] = source_hash()
        print(json.dumps(out))
    else:
        main()
