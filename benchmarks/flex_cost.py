"""Full model on flexible bodies: cost per simulated second against the steel default, and accuracy.

    python benchmarks/flex_cost.py            # every scene, ~15-30 min on 2 shared cores
    python benchmarks/flex_cost.py --quick    # steel, soft and slender_2mm, no references
    python benchmarks/flex_cost.py --only soft,soft_torque
    python benchmarks/flex_cost.py --references soft,slender_2mm   # references for a subset
    python benchmarks/flex_cost.py --reuse-references   # the stored references (replayed)
    python benchmarks/flex_cost.py --references-only    # compute the references and stop

Scenes (pendulum_lab.scenes, group flexible): the steel default and the flexible bodies of issue 10, each
released from θ0 = π/2 under gravity, a torque-driven variant (±2 N m square wave at 1 Hz from
rest) and a closed-loop hold at π/2 (gravity feed-forward + PD, `hold_law`); all at H = 0.01 s.
The damped variants (``<body>_damped...``) are not here: benchmarks/damped_cost.py measures
them against references that are stable on a damped body.
Per scene, in fresh subprocesses of one invocation:

* the full model at the FMU's defaults (scheme auto, dt_max 0.04, the default mesh of the body):
  wall and CPU seconds per simulated second, Newton iterations per stage, tangent refreshes and
  full-Newton fallbacks per simulated second, dofs, peak RSS;
* the converged reference: the same scene on the twice-finer mesh (maxh / 2) with internal
  steps of 0.0025 s (yoshida4), or of 0.000625 s (suzuki4) on the scenes where that time
  discretization is not converged to 1e-5 rad (`REF_FINE`, from benchmarks/reference_check.py);
  max |θ − θ_ref| and the tip deflection's deviation against its peak;
* the ratio of each scene's wall per simulated second to the steel default's of the same run,
  and the steel closed loop (the main job's PID at H = 0.01) against the tutorial's scheme.

Results: benchmarks/results/flex_cost.{csv,md} with machine and settings in the header; the
references in benchmarks/references/flex_references.json (data: `common`'s references rule;
with --reuse-references a stored one is replayed where the model sources changed, and the
header's "references" says per scene what was done).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import (RESULTS, parse_or_work, peak_rss_mb, read_references,  # noqa: E402
                    references_dir, result_header, run_worker, seal, source_hash,
                    take_reference, write_csv, write_md, write_references)
from pendulum_lab.scenes import FLEXIBLE, H  # noqa: E402

OUTPUTS = ("flex_cost.csv", "flex_cost.md", "flex_choice.csv", "flex_cost_quick.csv",
           "flex_cost_quick.md")

REF_DT = 0.0025
# scenes whose yoshida4 0.0025 s run is more than 1e-5 rad off suzuki4 at 0.000625 s on the same
# mesh (benchmarks/results/reference_check.md: soft_torque 4.8e-4, soft_hold 1.2e-5,
# slender_2mm_torque 9.4e-5): their references take suzuki4 at 0.00125 s, which is converged to
# ~6e-6 rad (suzuki4 at 0.0025 s is 7.4e-5 / 9.9e-5 rad off 0.000625 s there, fourth order)
REF_FINE = {"soft_torque", "soft_hold", "slender_2mm_torque"}
REF_FINE_DT = 0.00125
# the mesh rule the references were computed with (sizing.py): stored with each reference, so
# that a changed default mesh does not reuse references of the old one
REF_MESH = "hinge-corner-32"


def reference_settings(scene: str) -> list:
    """[scheme, dt_max, mesh rule] of the scene's converged reference."""
    return ["suzuki4", REF_FINE_DT, REF_MESH] if scene in REF_FINE else \
        ["yoshida4", REF_DT, REF_MESH]
REF_CACHE = references_dir() / "flex_references.json"  # θ and tip of every converged reference


def load_references(header: dict | None = None) -> dict:
    """scene -> stored reference of REF_CACHE that solves the present problem
    (`common.read_references`; one computed on other model sources is replayed before use)."""
    return read_references(REF_CACHE, "references")


def stored_reference(scene: str, cache: dict) -> tuple[dict | None, str]:
    """The stored reference of `scene` with its present settings, replayed on the present code
    where it was computed on other model sources (`common.replays`), and what was done; None when
    there is none or its replay disagrees."""
    ref = cache.get(scene)
    if not ref or ref.get("settings") != reference_settings(scene):
        return None, "none stored"
    how = take_reference(ref, Path(__file__), dict(scene=scene, kind="reference"))
    return (None, "its replay disagrees: recomputed") if how is None else (ref, how)


THETA_TOL = 1e-4  # auto's default theta_tol [rad]
# the other fidelities at their defaults (fidelity.make_model), for the brute-force choice of the
# cheapest one that meets THETA_TOL against the reference; "default" is the full model
FIDELITIES = ("rigid", "reduced", "auto")
REPEATS = 5


def _build(kind: str, p, theta0: float, scene: str = ""):
    from fmu_pendulum import FullPendulum, SolverOptions
    from pendulum_lab.tutorial_scheme import TutorialPendulum
    if kind == "tutorial":
        return TutorialPendulum(p, theta0)
    if kind in FIDELITIES:
        from fmu_pendulum.fidelity import make_model
        return make_model(kind, p, theta0)
    return FullPendulum(p, theta0, options=SolverOptions(
        scheme=reference_settings(scene)[0] if kind == "reference" else "auto"))


def _run(m, kind: str, sc, scene: str = "", steps: int = 10 ** 9):
    """θ and tip deflection at every communication point (the first `steps` communication steps),
    wall and CPU time of the loop [s]."""
    dt_max = reference_settings(scene)[1] if kind == "reference" else 0.04
    law = sc.law(m.rigid)
    n = min(int(round(sc.t_end / H)), steps)
    th, tip = [m.theta], [0.0 if kind == "tutorial" else m.tip_deflection()]
    wall, cpu = time.perf_counter(), time.process_time()
    for k in range(n):
        Mz = law(m.theta, m.omega, k * H)
        if kind == "tutorial":
            for _ in range(max(1, math.ceil(H / 0.01 - 1e-9))):
                m.step(Mz, H)
        else:
            m.advance(Mz, H, dt_max)
        th.append(m.theta)
        tip.append(0.0 if kind == "tutorial" else m.tip_deflection())
    return th, tip, time.perf_counter() - wall, time.process_time() - cpu


def worker(c: dict) -> dict:
    """One run of scene c["scene"] with c["kind"] in ("default", "reference", "tutorial")."""
    from fmu_pendulum import PendulumParams
    sc = FLEXIBLE[c["scene"]]
    theta0, t_end = sc.theta0, sc.t_end
    p = PendulumParams(**sc.params)
    if c["kind"] == "reference":  # the twice-finer mesh is beyond the FMU's default size cap
        p = p.with_(maxh=p.maxh / 2, max_dofs=200_000)
    t0 = time.perf_counter()
    m = _build(c["kind"], p, theta0, c["scene"])
    setup = time.perf_counter() - t0
    th, tip, wall, cpu = _run(m, c["kind"], sc, c["scene"], c.get("steps", 10 ** 9))
    if c["kind"] in FIDELITIES:  # runs of 10-20 ms: the best of repeated runs from the start
        total = wall
        for _ in range(REPEATS - 1):
            if total > 2.0:
                break
            again = _run(_build(c["kind"], p, theta0), c["kind"], sc)
            if again[0] != th:
                raise RuntimeError(f"{c['scene']} {c['kind']}: a repeated run differs")
            total += again[2]
            wall, cpu = min(wall, again[2]), min(cpu, again[3])
    st = dict(m.stats) if c["kind"] not in FIDELITIES else {}
    stages = st.get("stages", st.get("steps", 0))  # the composition's sub-steps (full model)
    extra = {}
    if c["kind"] == "auto":
        extra = {"events": [list(e) for e in m.events], "active_end": m.active}
    return {"theta": th, "tip": tip, "setup_s": setup, "wall_per_sim_s": wall / t_end,
            "cpu_per_sim_s": cpu / t_end, "ndof": int(getattr(m, "ndof", 0)), "stats": st,
            "newton_per_stage": st.get("newton_iterations", 0) / max(1, stages),
            "refreshes_per_sim_s": st.get("tangent_refreshes", 0) / t_end,
            "full_newton_per_sim_s": st.get("full_newton_steps", 0) / t_end,
            "rejections": st.get("rejections", 0), "peak_rss_mb": peak_rss_mb(),
            "source_hash": source_hash(), **extra}


def undamped_scenes() -> list[str]:
    return [n for n, sc in FLEXIBLE.items() if not sc.params.get("damping_ratio", 0.0)]


def configurations(quick: bool, only: str | None, references: str | None = None,
                   references_only: bool = False):
    names = undamped_scenes()
    if quick:
        names = ["steel", "soft", "slender_2mm"]
    if only:
        names = [n for n in names if n in only.split(",")] or names[:0]
    ref_names = names if references is None else [n for n in names if n in references.split(",")]
    if references_only:
        return [dict(scene=n, kind="reference") for n in ref_names]
    cfgs = [dict(scene=n, kind="default") for n in names]
    if not quick:
        cfgs += [dict(scene=n, kind=k) for n in names for k in FIDELITIES]
    if not quick:
        cfgs += [dict(scene=n, kind="reference") for n in ref_names]
    if "steel_hold" in FLEXIBLE and (not only or "steel_hold" in only):
        cfgs.append(dict(scene="steel_hold", kind="tutorial"))
    return cfgs


def analyse(results):
    base = results.get(("steel", "default"), {}).get("wall_per_sim_s")
    rows = []
    for (scene, kind), r in results.items():
        if kind != "default":
            continue
        row = {"scene": scene, **{k: r[k] for k in ("ndof", "setup_s", "wall_per_sim_s",
                                                    "cpu_per_sim_s", "newton_per_stage",
                                                    "refreshes_per_sim_s", "full_newton_per_sim_s",
                                                    "rejections", "peak_rss_mb")}}
        row["wall_over_steel"] = r["wall_per_sim_s"] / base if base else math.nan
        ref = results.get((scene, "reference"))
        if ref is not None:
            a, b = np.array(r["theta"]), np.array(ref["theta"])
            row["theta_err_vs_converged"] = float(np.max(np.abs(a - b)))
            ta, tb = np.array(r["tip"]), np.array(ref["tip"])
            peak = float(np.max(np.abs(tb)))
            row["tip_peak_m"] = peak
            row["tip_err_of_peak"] = float(np.max(np.abs(ta - tb))) / peak if peak > 0 else math.nan
        tut = results.get((scene, "tutorial"))
        if tut is not None:
            row["tutorial_over_this"] = tut["wall_per_sim_s"] / r["wall_per_sim_s"]
        rows.append(row)
    return rows


def choice(results, failed):
    """Per scene with a reference: θ error and cost of full (default), reduced, rigid and auto;
    the cheapest fidelity within THETA_TOL, and auto's cost over it."""
    rows = []
    scenes = sorted({s for s, k in results if k == "reference"}, key=undamped_scenes().index)
    why = {(f["scene"], f["kind"]): f["failure"] for f in failed}
    for scene in scenes:
        ref = np.array(results[(scene, "reference")]["theta"])
        row, ok = {"scene": scene}, {}
        for kind, label in (("default", "full"),) + tuple((k, k) for k in FIDELITIES):
            r = results.get((scene, kind))
            if r is None:
                row[f"{label}_err"] = why.get((scene, kind), "missing")[:60]
                continue
            err = float(np.max(np.abs(np.array(r["theta"]) - ref)))
            row[f"{label}_err"], row[f"{label}_s_per_s"] = err, r["wall_per_sim_s"]
            if label != "auto" and err <= THETA_TOL:
                ok[label] = r["wall_per_sim_s"]
        auto = results.get((scene, "auto"))
        if auto is not None:
            row["auto_events"] = "; ".join(f"{e[0]:.2f} s {e[1]}→{e[2]}" for e in auto["events"])
            row["auto_active_end"] = auto["active_end"]
        if ok:
            best = min(ok, key=ok.get)
            row["cheapest_within_tol"] = best
            if auto is not None:
                row["auto_over_cheapest"] = auto["wall_per_sim_s"] / ok[best]
        else:
            row["cheapest_within_tol"] = "none"
        rows.append(row)
    return rows


def report(rows, info, total, quick, choice_rows=(), hashes=()):
    header = seal(dict(info, settings=f"H {H} s; default: scheme auto, dt_max 0.04, the body's "
                                      f"default mesh; reference: maxh/2, yoshida4, dt_max {REF_DT} "
                                      f"(suzuki4, dt_max {REF_FINE_DT} on "
                                      f"{', '.join(sorted(REF_FINE))})",
                       total_wall_s=total), hashes)
    write_csv(RESULTS / f"flex_cost{'_quick' if quick else ''}.csv", rows, header)
    cols = ["scene", "ndof", "wall_per_sim_s", "wall_over_steel", "newton_per_stage",
            "refreshes_per_sim_s", "full_newton_per_sim_s", "rejections", "theta_err_vs_converged",
            "tip_err_of_peak", "tutorial_over_this", "failure"]
    md = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        md.append("| " + " | ".join(_fmt(r.get(c, "")) for c in cols) + " |")
    if choice_rows:
        cc = ["scene", "full_err", "full_s_per_s", "reduced_err", "reduced_s_per_s", "rigid_err",
              "rigid_s_per_s", "auto_err", "auto_s_per_s", "cheapest_within_tol",
              "auto_over_cheapest", "auto_events", "auto_active_end"]
        md += ["", f"Fidelity choice (θ error against the reference, tolerance {THETA_TOL} rad; "
               "cost in wall s per simulated s):", "",
               "| " + " | ".join(cc) + " |", "|" + "---|" * len(cc)]
        md += ["| " + " | ".join(_fmt(r.get(c, "")) for c in cc) + " |" for r in choice_rows]
        write_csv(RESULTS / "flex_choice.csv", choice_rows, header)
    write_md(RESULTS / f"flex_cost{'_quick' if quick else ''}.md", header, "\n".join(md))
    print("\n".join(md))


def _fmt(v):
    return f"{v:.3g}" if isinstance(v, float) else str(v)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="three scenes, no references")
    ap.add_argument("--only", help="comma-separated scene names")
    ap.add_argument("--references", help="comma-separated scenes that get the converged reference "
                    "(default: all)")
    ap.add_argument("--reuse-references", action="store_true",
                    help=f"take the references stored in {REF_CACHE.name} instead of "
                    "recomputing them (replayed where computed on other model sources)")
    ap.add_argument("--references-only", action="store_true",
                    help=f"compute the references (of --references) into {REF_CACHE.name} and stop")
    a = parse_or_work(ap, worker, argv)
    if a is None:
        return
    info, t_start, results = result_header("flex_cost"), time.perf_counter(), {}
    failed = []
    cache, hashes, provenance = load_references(), [], {}
    for i, c in enumerate(configurations(a.quick, a.only, a.references, a.references_only)):
        if c["kind"] == "reference" and a.reuse_references:
            ref, how = stored_reference(c["scene"], cache)
            provenance[c["scene"]] = how
            if ref is not None:
                results[(c["scene"], c["kind"])] = ref
                print(f"[{i + 1}] {c['scene']} reference: {how} ({REF_CACHE.name})", flush=True)
                continue
        try:
            r = run_worker(Path(__file__), c)
        except RuntimeError as e:  # a step failure of the run: recorded, the benchmark goes on
            failed.append({"scene": c["scene"], "kind": c["kind"],
                           "failure": str(e).strip().splitlines()[-1][:200]})
            print(f"[{i + 1}] {c['scene']} {c['kind']}: FAILED {failed[-1]['failure']}", flush=True)
            continue
        results[(c["scene"], c["kind"])] = r
        hashes.append(r["source_hash"])
        if c["kind"] == "reference":
            provenance[c["scene"]] = "computed"
            cache[c["scene"]] = {k: r[k] for k in ("theta", "tip", "wall_per_sim_s",
                                                  "newton_per_stage", "ndof", "source_hash")}
            cache[c["scene"]]["settings"] = reference_settings(c["scene"])
            write_references(REF_CACHE, "flex_cost", "references", cache)
        print(f"[{i + 1}] {c['scene']} {c['kind']}: {r['wall_per_sim_s']:.2f} s/s, "
              f"{r['newton_per_stage']:.2f} it/stage, dofs {r['ndof']}", flush=True)
    if a.references_only:
        return
    rows = analyse({k: v for k, v in results.items() if k[1] not in FIDELITIES})
    rows += [dict(f, wall_per_sim_s=math.nan) for f in failed if f["kind"] == "default"]
    info["references"] = "; ".join(f"{k}: {v}" for k, v in provenance.items()) or "none"
    report(rows, info, round(time.perf_counter() - t_start, 1), a.quick,
           choice(results, failed), hashes)


if __name__ == "__main__":
    main()
