"""Mesh convergence of the full model on the flexible scenes (issue 10).

For each flexible scene of pendulum_lab/scenes.py (released and torque-driven, the steel default among them) and each candidate size
setting (elements across the rod width, segments on the hinge edge and the junction arc, rod
width / element size at the rod-head corners, all at maxh 0.03; see fmu_pendulum/sizing.py) the full
model (FullPendulum, yoshida4, advance(Mz, H = 0.01, dt_max) with a small fixed dt_max so that
the time error is negligible) runs in a fresh subprocess, and θ(t) and the tip deflection are
compared against the same setting on a twice-finer mesh (every size halved, i.e. maxh 0.015).

Tip deflection [m]: the mass-weighted mean position of the head annulus (points at distance
r_hole..r_head from the head centre), rotated back by the model's θ, minus its reference
position; its component perpendicular to the body axis.

    python benchmarks/mesh_convergence.py                       # all scenes, default candidates
    python benchmarks/mesh_convergence.py --scenes soft --candidates 2x4x32 --t-scale 0.5

Every finished run is appended to results/mesh_convergence_raw.json, and a rerun skips the runs
already there (same scene, sizes, dt_max, t_end) if they were measured on the same model sources
and machine, so an interrupted study can be continued; other runs are discarded.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))
# one BLAS thread (inherited by the workers): OpenBLAS threads its dot products above 10,000
# entries, and on this shared 2-core machine that made each dot of the model ~3000x slower
# (8 ms instead of 3 µs at 10,622 dofs); NGSolve itself runs on one thread (fem.py)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from common import (RESULTS, add_run_args, compatible, peak_rss_mb, read_json,  # noqa: E402
                    require_committed, restamp, result_header, run_worker, seal, source_hash,
                    write_csv, write_json, write_md)
from pendulum_lab.scenes import FLEXIBLE, H  # noqa: E402

OUTPUTS = ("mesh_convergence.csv", "mesh_convergence.md", "mesh_convergence_raw.json")

RAW = RESULTS / "mesh_convergence_raw.json"
THETA_TOL = 3e-5   # [rad] max |θ − θ_fine| for a setting to pass
TIP_TOL = 0.01     # max |tip − tip_fine| relative to the peak |tip_fine|
BASE_MAXH = 0.03   # [m]
# the steel default (the tutorial's body) as a check that the new default mesh keeps it converged
STUDY_SCENES = {name: sc for name, sc in FLEXIBLE.items() if not name.endswith("_hold")}


def tip_operator(model):
    """(a, m, q0): head-annulus mean position = q0 + (a @ u)/m for the displacement vector u."""
    from ngsolve import CF, IfPos, Integrate, LinearForm, sqrt, x, y, dx
    p = model.p
    d = sqrt(x * x + (y + p.l_center) ** 2)   # the head centre hangs at (0, −l_center)
    ind = IfPos(d - p.r_hole * (1 - 1e-6), 1.0, 0.0) * IfPos(p.r_head * (1 + 1e-6) - d, 1.0, 0.0)
    rows = []
    for e in ((1.0, 0.0), (0.0, 1.0)):
        lf = LinearForm(model.V)
        lf += ind * (CF(e) * model.V.TestFunction()) * dx(bonus_intorder=2)
        lf.Assemble()
        rows.append(lf.vec.FV().NumPy().copy())
    import numpy as np
    m = Integrate(ind, model.mesh, order=2 * model.p.order + 2)
    q0 = np.array([Integrate(ind * c, model.mesh, order=2 * model.p.order + 2)
                   for c in (x, y)]) / m
    return np.vstack(rows), m, q0


def tip_deflection(model, op) -> float:
    """Head deflection normal to the body axis in the body frame [m] (see module docstring)."""
    import math
    a, m, q0 = op
    q = q0 + a @ model.displacement().vec.FV().NumPy() / m
    c, s = math.cos(model.theta), math.sin(model.theta)
    return float(c * q[0] + s * q[1] - q0[0])   # x-component of R(−θ) q − q0


def worker(cfg: dict) -> dict:
    from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions
    from fmu_pendulum.body.geometry import make_mesh
    from fmu_pendulum.sizing import local_sizes
    sc = STUDY_SCENES[cfg["scene"]]
    theta0, torque = sc.theta0, sc.torque
    p = PendulumParams(**dict(sc.params, maxh=cfg["maxh"], max_dofs=10 ** 6))
    sizes = local_sizes(p, cfg["rod_across"], cfg["hinge_across"], cfg["corner_across"])
    if cfg.get("hinge_corner_across"):     # exploration only: graded hinge-edge ends
        sizes = dataclasses.replace(
            sizes, hinge_corner=sizes.corner * cfg["corner_across"] / cfg["hinge_corner_across"])
    if cfg.get("head_scale", 1.0) != 1.0:   # exploration only: a finer or coarser head
        hs = cfg["head_scale"]
        sizes = dataclasses.replace(sizes, head=sizes.head * hs, circles=sizes.circles * hs)
    t0 = time.perf_counter()
    model = FullPendulum(p, theta0=theta0, options=SolverOptions(scheme="yoshida4"),
                        mesh=make_mesh(p, sizes))
    t_init = time.perf_counter() - t0
    op = tip_operator(model)
    n = round(cfg["t_end"] / H)
    ts, th, tip = [0.0], [model.theta], [tip_deflection(model, op)]
    t0 = time.perf_counter()
    for k in range(n):
        model.advance(torque(k * H), H, cfg["dt_max"])
        ts.append(model.t)
        th.append(model.theta)
        tip.append(tip_deflection(model, op))
    wall = time.perf_counter() - t0
    return {**cfg, "dofs": model.ndof, "elements": model.mesh.ne, "t_init": t_init,
            "wall": wall, "peak_rss_mb": peak_rss_mb(), "source": source_hash(),
            "sizes": [sizes.rod, sizes.hinge, sizes.head, sizes.circles, sizes.corner],
            "stats": model.stats, "mass": model.rigid.mass, "inertia": model.rigid.inertia,
            "l_com": model.rigid.l_com, "t": ts, "theta": th, "tip": tip}


def _key(cfg):
    return (cfg["scene"], cfg["rod_across"], cfg["hinge_across"], cfg["corner_across"],
            cfg["maxh"], cfg["dt_max"], cfg["t_end"])


def load_raw() -> tuple[dict | None, list]:
    """(header, runs) of the stored raw results; an unreadable or older file has none."""
    stored = read_json(RAW) if RAW.exists() else None
    if not isinstance(stored, dict):
        return None, []
    return stored.get("header"), stored.get("runs", [])


def run_all(scenes, candidates, dt_max, t_scale, header):
    stored, raw = load_raw()
    if not compatible(stored, header):  # one table: one model-source hash, one machine
        raw = []
    done = {_key(r) for r in raw}
    for scene in scenes:
        t_end = STUDY_SCENES[scene].t_end * t_scale
        for ra, ha, ca in candidates:
            for maxh in (BASE_MAXH, BASE_MAXH / 2):
                cfg = {"scene": scene, "rod_across": ra, "hinge_across": ha, "corner_across": ca,
                       "maxh": maxh, "dt_max": dt_max, "t_end": t_end}
                if _key(cfg) in done:
                    continue
                t0 = time.time()
                try:
                    res = run_worker(Path(__file__), cfg, timeout=3600)
                except Exception as e:  # keep what was measured, say what failed
                    res = {**cfg, "error": str(e)[-500:]}
                print(f"{scene:18s} {ra}x{ha}x{ca} maxh {maxh:.4g}: dofs {res.get('dofs')} "
                      f"{time.time() - t0:.0f} s {res.get('stats', res.get('error', ''))}",
                      flush=True)
                raw.append(res)
                write_json(RAW, header, {"runs": raw})
    return raw


def compare(raw: list) -> list[dict]:
    """One row per (scene, setting, dt_max, t_end) that has both meshes."""
    import numpy as np
    by = {_key(r): r for r in raw if "error" not in r}
    rows = []
    for k, r in by.items():
        if k[4] != BASE_MAXH:
            continue
        f = by.get(k[:4] + (BASE_MAXH / 2,) + k[5:])
        if f is None:
            continue
        dth = float(np.max(np.abs(np.subtract(r["theta"], f["theta"]))))
        peak = float(np.max(np.abs(f["tip"])))
        dev = np.abs(np.subtract(r["tip"], f["tip"]))
        dtip = float(np.max(dev))
        half = float(np.max(dev[: len(dev) // 2 + 1]))   # over the first half of the horizon
        rows.append({"scene": k[0], "setting": f"{k[1]}x{k[2]}x{k[3]}", "dt_max": k[5],
                     "t_end": k[6],
                     "dofs": r["dofs"], "dofs_fine": f["dofs"], "elements": r["elements"],
                     "h_rod": r["sizes"][0], "h_hinge": r["sizes"][1],
                     "dtheta_max": dth, "tip_peak": peak, "dtip_max": dtip,
                     "dtip_rel": dtip / peak if peak > 0 else float("nan"),
                     "dtip_rel_first_half": half / peak if peak > 0 else float("nan"),
                     "pass": dth <= THETA_TOL and dtip <= TIP_TOL * peak,
                     "wall": r["wall"], "wall_fine": f["wall"],
                     "newton_it": r["stats"]["newton_iterations"],
                     "full_newton": r["stats"]["full_newton_steps"],
                     "mass": r["mass"], "inertia": r["inertia"], "l_com": r["l_com"]})
    rows.sort(key=lambda row: (row["scene"], row["dofs"]))
    return rows


# dofs (X.ndof, with the 2 hinge multipliers) with the tutorial's ratios (geometry.py of 0ff86a8)
OLD_DOFS = {"steel": 4900, "soft": 4900, "very_soft": 4900, "slender": 22148,
            "slender_2mm": 81300}
NOTES = [
    "Candidates are ROD_ACROSSxHINGE_ACROSSxCORNER_ACROSS at maxh 0.03 (fmu_pendulum/sizing.py); "
    "'fine' is the same setting at maxh 0.015, i.e. every size halved.",
    "Explored before the study on `slender` (1 s, same criterion): no junction refinement "
    "(2x4, rod ends at w/2) 10.1 % tip deviation at 4,746 dofs; corners at w/16 1.6 % (5,172); "
    "w/32 0.65 % (5,512); w/64 0.39 % (5,814); 3 or 4 across without corner grading 3.3 % / "
    "2.3 % (5,868 / 8,152). The re-entrant rod-head corners, not the elements across, set the "
    "bending compliance.",
    "Explored on `soft` (1 s) after 2x4x32 missed the tip criterion there (2.93 %): 3 across "
    "(3x6x32) 2.02 % at 4,720 dofs; corners w/64 (2x4x64) 2.16 % (4,906); head sizes halved "
    "2.66 % (10,068); 8 hinge segments 2.68 % (4,620). No local refinement brings it under 1 %: "
    "the deviation grows about linearly in time (0.03 um at 0.1 s, 1.45 um at 1 s), a phase "
    "drift of the undamped ~21 Hz elastic oscillation (the tip spectrum peaks at 1 Hz, the "
    "swing, and 20.8 Hz), i.e. a relative frequency difference of about 5e-4 between the mesh "
    "and the twice-finer one; θ stays within 1.4e-6 rad.",
    "Explored on `soft_torque` over 0.3 s after 2x4x32 missed the θ criterion there "
    "(1.96e-4 rad at 0.6 s, the pendulum spinning at ~8 rad/s; 2.07e-5 rad at 0.3 s): grading "
    "the two ends of the hinge edge to w/32 as well (sizing.MeshSizes.hinge_corner) brings it "
    "to 4.5e-6 rad at 0.3 s for 4,778 dofs instead of 4,512 (tip 1.39 % -> 1.23 %): the "
    "traction x/r_rod·n is largest at those corners, and on the soft body the moment it applies "
    "in the deformed configuration depends on their resolution. Not yet the default: the study "
    "was not re-run with it.",
    "Horizons shortened for run time: soft_torque 0.6 s (the first torque reversal is at "
    "0.5 s), very_soft 1 s instead of 2 s. Missing: slender_2mm_torque's twice-finer run (the "
    "coarse 0.6 s run took 1031 s with 576 rejected steps and 2831 full-Newton fallbacks, the "
    "fine one would have taken most of an hour) and very_soft_torque (its coarse 1 s run was "
    "stopped unfinished after ~18 min of wall time outside the pauses). Both depend on the Newton fix (issue 10, lead).",
    "Wall times are not comparable between rows: steel, steel_torque and slender ran with "
    "OpenBLAS threads at their default (its threaded dot products above 10,000 entries were "
    "up to 3000x slower on this loaded machine), the rest with OPENBLAS_NUM_THREADS=1; "
    "other engineers' jobs shared the 2 cores throughout, and some runs (slender_torque, "
    "slender_2mm_torque) were paused with SIGSTOP while the test suite ran; the wall times "
    "include those pauses.",
]


def write_results(rows: list[dict], settings: dict, header: dict):
    head = {**header, **settings,
            "criterion": f"max|θ−θ_fine| <= {THETA_TOL} rad and max|tip−tip_fine| <= "
                         f"{TIP_TOL:.0%} of max|tip_fine|, fine = every size halved"}
    write_csv(RESULTS / "mesh_convergence.csv", rows, head)
    lines = ["# Mesh convergence on the flexible scenes", ""]
    lines += [f"- {n}" for n in NOTES] + [""]
    lines += ["| scene | setting | t_end [s] | dofs (tutorial ratios) | dofs | dofs fine | h_rod [m] | h_hinge [m] | max Δθ [rad] | "
              "tip peak [m] | max Δtip [m] | Δtip/peak | same, 1st half | pass | wall [s] | wall fine [s] | "
              "Newton it. | full Newton |", "|" + "---|" * 18]
    for r in rows:
        old = OLD_DOFS.get(r["scene"].replace("_torque", ""), "")
        lines.append(f"| {r['scene']} | {r['setting']} | {r['t_end']:g} | {old} | {r['dofs']} | "
                     f"{r['dofs_fine']} | "
                     f"{r['h_rod']:.3g} | {r['h_hinge']:.3g} | {r['dtheta_max']:.2e} | "
                     f"{r['tip_peak']:.3e} | {r['dtip_max']:.2e} | {r['dtip_rel']:.2%} | "
                     f"{r['dtip_rel_first_half']:.2%} | "
                     f"{'yes' if r['pass'] else 'NO'} | {r['wall']:.0f} | {r['wall_fine']:.0f} | "
                     f"{r['newton_it']} | {r['full_newton']} |")
    write_md(RESULTS / "mesh_convergence.md", head, "\n".join(lines))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--worker")
    ap.add_argument("--scenes", nargs="*", default=list(STUDY_SCENES))
    ap.add_argument("--candidates", nargs="*", default=["2x4x32", "2x4x16"],
                    help="ROD_ACROSSxHINGE_ACROSSxCORNER_ACROSS at maxh 0.03")
    ap.add_argument("--dt-max", type=float, default=0.005)
    ap.add_argument("--t-scale", type=float, default=1.0, help="fraction of each scene's t_end")
    ap.add_argument("--report-only", action="store_true",
                    help="tabulate the stored raw results instead of running")
    a = add_run_args(ap).parse_args()
    if a.worker:
        print(json.dumps(worker(json.loads(a.worker))))
        return
    require_committed(a.allow_dirty)
    cands = [tuple(int(v) for v in c.split("x")) for c in a.candidates]
    if a.report_only:
        stored, raw = load_raw()
        header = restamp(stored)
    else:
        header = result_header("mesh_convergence")
        raw = run_all(a.scenes, cands, a.dt_max, a.t_scale, header)
        header = seal(header, [r["source"] for r in raw if "source" in r])
    write_results(compare(raw), {"scheme": "yoshida4", "H": H, "dt_max": "per row (0.005)",
                                 "t_end": "per row"}, header)


if __name__ == "__main__":
    main()
