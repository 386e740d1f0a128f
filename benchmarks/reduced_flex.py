"""Reduced model on the flexible scenes against the converged full model; build times.

Per scene (soft E = 1e8, very_soft E = 1e7, slender r_rod = 4 mm, slender_2mm r_rod = 2 mm) and
variant (swing: released from π/2 under gravity, zero torque; torque: ±2 N m square wave at 1 Hz
from rest, gravity on), communication step H = 0.01 s:
- full  = FullPendulum, scheme yoshida4, dt_max 0.00125 (its time error on very_soft: 2.5e-7 rad
  and 0.4 % of the tip peak against dt_max 0.000625);
- reduced = ReducedPendulum at its defaults, advance(H, dt_max = H);
both on the same mesh: the new graded mesh of the `mesh` branch (/work/wt-mesh, pickled in a
subprocess that imports that worktree) when it is there, else this branch's mesh at maxh 0.06.
Measured: max |θ_red − θ_full|, max |tip_red − tip_full| / max |tip_full| (pendulum_lab/tip.py),
the spin fraction max |ω|/Ω₁ reached, the reduced model's failure if any, and the build time of
the reduced model in a fresh process (mesh generation included; old mesh and new mesh).
Every job runs in its own subprocess, one at a time.
Run: python benchmarks/reduced_flex.py  (→ benchmarks/results/reduced_flex.csv and .md)
"""
from __future__ import annotations

import json
import math
import os
import pickle
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import RESULTS, ROOT, machine_info, write_csv  # noqa: E402

MESH_TREE = Path(os.environ.get("MESH_TREE", "/work/wt-mesh"))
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


def new_mesh(scene) -> str | None:
    """Pickled mesh of the mesh branch for the scene's geometry, or None if that tree is absent."""
    if not (MESH_TREE / "fmu_pendulum" / "sizing.py").exists():
        return None
    out = f"/tmp/reduced_flex_mesh_{scene}.pkl"
    code = ("import pickle,sys,time; from fmu_pendulum.params import PendulumParams as P; "
            "from fmu_pendulum.geometry import make_mesh; t=time.perf_counter(); "
            f"m=make_mesh(P(max_dofs=10**7, **{SCENES[scene]!r})); "
            f"pickle.dump(m, open({out!r},'wb')); print(time.perf_counter()-t)")
    r = subprocess.run([sys.executable, "-c", code], env=_env(MESH_TREE), cwd=str(MESH_TREE), text=True,
                       capture_output=True, check=True)
    return out + "|" + r.stdout.strip()


def job_build(scene, mesh_file):
    t0 = time.perf_counter()
    from fmu_pendulum import PendulumParams
    from fmu_pendulum.reduced import ReducedPendulum
    t1 = time.perf_counter()
    mesh = pickle.load(open(mesh_file, "rb")) if mesh_file else None
    t2 = time.perf_counter()
    r = ReducedPendulum(PendulumParams(**SCENES[scene]), 1.0, mesh=mesh)
    t3 = time.perf_counter()
    return dict(import_s=t1 - t0, build_s=t3 - t2, ndof=int(r.ops.X.size),
                f1_Hz=float(r.modes.frequencies[0]), m=int(r.m))


def job_run(scene, variant, mesh_file):
    import numpy as np
    from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions
    from fmu_pendulum.reduced import ReducedPendulum
    from pendulum_lab.tip import head_mean_vector, tip_deflection
    p = PendulumParams(maxh=0.06 if mesh_file is None else 0.03, **SCENES[scene])
    mesh = pickle.load(open(mesh_file, "rb")) if mesh_file else None
    th0 = math.pi / 2 if variant == "swing" else 0.0
    ReducedPendulum.deflection_limit = math.inf   # measure the model, not its guard
    red = ReducedPendulum(p, th0, mesh=mesh)
    full = FullPendulum(p, th0, 0.0, SolverOptions(scheme="yoshida4"), mesh=red.mesh)
    tv = head_mean_vector(red)
    n = int(round(HORIZON.get((scene, variant), 1.0) / H))
    rows, failure, t_red, t_full, eps = [], "", 0.0, 0.0, 0.0
    for k in range(n):
        Mz = torque(variant, k * H)
        t = time.perf_counter()
        full.advance(Mz, H, DT_FULL)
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
    return dict(ndof=int(red.ops.X.size), f1_Hz=Om1 / (2 * math.pi), horizon_s=n * H,
                theta_err=float(np.max(np.abs(a[ok, 3] - a[ok, 0]))),
                tip_peak_m=float(np.max(np.abs(a[:, 2]))),
                tip_err_rel=float(np.max(np.abs(a[ok, 4] - a[ok, 2])) / np.max(np.abs(a[:, 2]))),
                spin_fraction=float(np.max(np.abs(a[:, 1])) / Om1),
                static_deflection_ratio=float(red.static_deflection_ratio),
                deflection_ratio_max=eps, failure=failure, wall_full_s=t_full, wall_reduced_s=t_red)


def run_job(args):
    r = subprocess.run([sys.executable, __file__, "--job", json.dumps(args)], env=_env(),
                       text=True, capture_output=True)
    if r.returncode:
        raise RuntimeError(r.stderr[-2000:])
    return json.loads(r.stdout.strip().splitlines()[-1])


def main():
    rows = []
    for scene in SCENES:
        nm = new_mesh(scene)
        mesh_file, mesh_s = (nm.split("|") if nm else (None, "nan"))
        for label, mf in (("old mesh maxh 0.03", None), ("new mesh", mesh_file)):
            if label == "new mesh" and mf is None:
                continue
            b = run_job(["build", scene, mf])
            rows.append(dict(kind="build", scene=scene, mesh=label, **b,
                             mesh_s=float(mesh_s) if mf else float("nan"), uptime_load=os.getloadavg()[0]))
            print(rows[-1], flush=True)
        for variant in ("swing", "torque"):
            r = run_job(["run", scene, variant, mesh_file])
            rows.append(dict(kind="run", scene=scene, variant=variant,
                             mesh="new mesh" if mesh_file else "maxh 0.06", **r,
                             uptime_load=os.getloadavg()[0]))
            print(rows[-1], flush=True)
    info = machine_info()
    write_csv(RESULTS / "reduced_flex.csv", rows, info)
    write_md(rows, info)


def write_md(rows, info):
    lines = ["# Reduced model on the flexible scenes (benchmarks/reduced_flex.py)", "",
             ", ".join(f"{k}: {v}" for k, v in info.items()), "",
             "| scene | variant | mesh | dofs | f1 [Hz] | horizon [s] | max θ err [rad] | tip err [% of peak] "
             "| tip peak [m] | spin fraction | static defl./length | failure |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["kind"] == "run":
            lines.append(f"| {r['scene']} | {r['variant']} | {r['mesh']} | {r['ndof']} | "
                         f"{r['f1_Hz']:.2f} | {r['horizon_s']:.0f} | {r['theta_err']:.2e} | "
                         f"{100 * r['tip_err_rel']:.2f} | {r['tip_peak_m']:.2e} | "
                         f"{r['spin_fraction']:.3f} | {r['static_deflection_ratio']:.2e} | "
                         f"{r['failure'] or 'none'} |")
    lines += ["", "| scene | mesh | dofs | build [s] (fresh process) | mesh [s] | import [s] | load |",
              "|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["kind"] == "build":
            lines.append(f"| {r['scene']} | {r['mesh']} | {r['ndof']} | {r['build_s']:.2f} | "
                         f"{r['mesh_s']:.2f} | {r['import_s']:.2f} | {r['uptime_load']:.2f} |")
    (RESULTS / "reduced_flex.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[1] == "--job":
        a = json.loads(sys.argv[2])
        out = job_build(a[1], a[2]) if a[0] == "build" else job_run(a[1], a[2], a[3])
        print(json.dumps(out))
        os._exit(0)
    main()
