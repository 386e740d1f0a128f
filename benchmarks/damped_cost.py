"""Full model on the damped bodies: accuracy against converged references, cost against undamped.

    python -m benchmarks damped_cost                    # every damped scene, ~3 h on 2 shared cores
    python -m benchmarks damped_cost --only soft_damped,soft_damped_torque
    python -m benchmarks damped_cost --reuse-references # the runs stored in damped_references.json
    python -m benchmarks damped_cost --cost-only steel_damped,steel_damped_torque  # no reference

Scenes: the damped variants of pendulum_lab.scenes (group flexible, ``<body>_damped``,
``<body>_damped_torque``, ``<body>_damped_hold``), H = 0.01 s. Per scene, each in a fresh
subprocess of one invocation:

* ``default``: the full model as the FMU runs it at its defaults from 0 to the scene's end
  (`fidelity.make_model` with scheme auto, dt_max 0.04, the body's default mesh, and theta_tol
  1e-4 rad over the scene's length, the accuracy an experiment with that stop time asks for):
  wall and CPU seconds per simulated second, Newton iterations per stage, stages and internal
  steps per communication step, excited steps, tangent refreshes, full-Newton iterations and
  the error-estimate rule's refinements per simulated second, and the model's error estimate;
* ``undamped``: the same scene with damping_ratio = 0, run right after it (the cost ratio);
* the converged damped reference on the twice-finer mesh (maxh / 2) and its convergence check,
  by the body's recipe (`REFERENCE`, `reference_runs`), with the Newton tolerance at REF_TOL_U;
* the reference's time discretization on the default mesh: it splits the default's error into
  the time error (default against it) and the mesh error (it against the reference).

The accuracy criterion (issue 24): max |θ − θ_ref| ≤ THETA_TOL and max |tip − tip_ref| ≤ TIP_TOL
times the reference's peak |tip| (at least TIP_FLOOR) over the communication points.

Results: benchmarks/results/damped_cost.{csv,md}; every reference run's θ and tip in
benchmarks/references/damped_references.json (data: `common`'s references rule; reused with
--reuse-references when the settings match, replayed where computed on other model sources).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import (RESULTS, parse_or_work, peak_rss_mb, read_references,  # noqa: E402
                    references_dir, result_header, run_worker, seal, source_hash,
                    take_reference, write_csv, write_md, write_references)
from pendulum_lab.scenes import FLEXIBLE, H  # noqa: E402

OUTPUTS = ("damped_cost.csv", "damped_cost.md")
CACHE = references_dir() / "damped_references.json"

DT_MAX = 0.04  # the FMU's default
THETA_TOL = 1e-4  # [rad]: the FMU's default theta_tol, and the accuracy criterion
# The reference recipe per body: (scheme, k). On a damped body the compositions with a backward
# stage are stable only at internal steps above β / (2 · 0.8 · bound) (fmu_pendulum/full/
# schemes.py: steel 1.0e-5 s for yoshida4 / 2.6e-5 s for suzuki4, slender 5.3e-5 / 1.3e-4,
# slender_2mm 1.4e-4 / 3.5e-4, soft 1.2e-3 / 2.9e-3, very_soft 7.3e-3 / 1.9e-2), so a small
# step needs either Suzuki's composition on the stiff bodies or the midpoint rule:
# * ("suzuki4", k): Suzuki's composition at H/k is the reference, at 2H/k its check. k is the
#   least power of two with Ω₁ H/k ≤ 0.5 on the first elastic mode (Ω₁ = 5,940, 1,137 and
#   437 rad/s): the tip's error is that of the decaying first-mode transient's phase, ~15 times
#   the composition's relative phase error at Ω₁ dt for ζ₁ = 2 % (4e-5 at 0.46), and the steel
#   release on the default mesh measured 1.6e-4 of the peak between H/128 and H/256 and 2.7e-3
#   between H/64 and H/128 (fourth order).
# * ("em2", k): the midpoint rule (symmetric: error in even powers of dt) at H/k, H/2k, H/4k;
#   the reference is the Richardson extrapolation (4 y(dt/2) − y(dt)) / 3 of the two finest runs,
#   pointwise in θ and the tip, its check that of the two coarsest. Ω₁ H/k ≤ 0.2 keeps the first
#   mode's accumulated phase error in the asymptotic range (soft Ω₁ = 130, very soft 41 rad/s);
#   the soft release on the default mesh: 1.3e-6 rad and 9e-5 of the tip peak between the two.
REFERENCE = {"steel": ("suzuki4", 128), "slender": ("suzuki4", 32),
             "slender_2mm": ("suzuki4", 16), "soft": ("em2", 8), "very_soft": ("em2", 8)}
# The references' Newton tolerance [m]: the floor of the default rule (newton.TOL_FLOOR, the
# steel default). The default, 5e-7 of the static deflection (5.7e-9 m on the soft body), leaves
# 3e-6 rad in θ of the soft release after 3,200 midpoint stages: more than a Richardson reference
# may carry.
REF_TOL_U = 1e-10
REPEATS = 3          # the default runs are repeated (best wall) while the total is below
REPEAT_BUDGET = 20.0  # ... this many seconds


def body_of(scene: str) -> str:
    return scene.split("_damped")[0]


def damped_scenes(only: str | None = None) -> list[str]:
    names = [n for n, sc in FLEXIBLE.items() if sc.params.get("damping_ratio", 0.0) > 0.0]
    return [n for n in names if n in only.split(",")] if only else names


def reference_runs(scene: str) -> dict:
    """Role -> [scheme, internal step [s], mesh] of the runs the scene's reference takes: "ref"
    and "check" on the fine mesh (lists of runs that `combine` merges), "split" on the default
    mesh (the reference's time discretization)."""
    scheme, k = REFERENCE[body_of(scene)]
    if scheme == "suzuki4":
        return {"ref": [[scheme, H / k, "fine"]], "check": [[scheme, 2 * H / k, "fine"]],
                "split": [[scheme, H / k, "default"]]}
    fine = [[scheme, H / (k * 2 ** i), "fine"] for i in range(3)]
    return {"ref": fine[1:], "check": fine[:2],
            "split": [[scheme, dt, "default"] for _, dt, _ in fine[1:]]}


def combine(runs: list[dict]) -> dict:
    """θ and tip of one run, or the Richardson extrapolation of two midpoint runs at dt and dt/2
    (pointwise on the communication points)."""
    if len(runs) == 1:
        return {k: np.asarray(runs[0][k]) for k in ("theta", "tip")}
    coarse, fine = runs
    return {k: (4.0 * np.asarray(fine[k]) - np.asarray(coarse[k])) / 3.0 for k in ("theta", "tip")}


def run_key(scene: str, run: list) -> str:
    return f"{scene}|{run[0]}|{run[1]:.10g}|{run[2]}"


def _model(c: dict):
    from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions
    from fmu_pendulum.accuracy import Accuracy
    from fmu_pendulum.fidelity import make_model
    sc = FLEXIBLE[c["scene"]]
    p = PendulumParams(**sc.params)
    if c["kind"] == "undamped":
        p = p.with_(damping_ratio=0.0)
    if c["kind"] in ("default", "undamped"):
        return make_model("full", p, sc.theta0, 0.0, SolverOptions(),
                          accuracy=Accuracy(THETA_TOL, sc.t_end))
    if c.get("mesh") == "fine":  # the twice-finer mesh is beyond the FMU's default size cap
        p = p.with_(maxh=p.maxh / 2, max_dofs=200_000)
    return FullPendulum(p, sc.theta0, options=SolverOptions(scheme=c["scheme"], tol_u=REF_TOL_U))


def _run(m, sc, dt_max: float, steps: int = 10 ** 9):
    """θ and tip deflection at every communication point (of the first `steps` communication
    steps), wall and CPU time of the loop [s]."""
    law = sc.law(m.rigid)
    th, tip = [m.theta], [m.tip_deflection()]
    wall, cpu = time.perf_counter(), time.process_time()
    for k in range(min(int(round(sc.t_end / H)), steps)):
        m.advance(law(m.theta, m.omega, k * H), H, dt_max)
        th.append(m.theta)
        tip.append(m.tip_deflection())
    return th, tip, time.perf_counter() - wall, time.process_time() - cpu


def _check_grid(c: dict, st: dict, n_comm: int):
    """A reference run must take exactly H/dt internal steps per communication step, none
    halved: the Richardson extrapolation and the convergence order assume the uniform grid."""
    per = int(round(H / c["dt"]))
    if st["steps"] != per * n_comm or st["rejections"]:
        raise RuntimeError(f"{c}: {st['steps']} internal steps, {st['rejections']} rejections; "
                           f"the grid of {per} per communication step was not kept")


def worker(c: dict) -> dict:
    """One run: c["kind"] "default" / "undamped" (FMU defaults, repeated for the best wall) or
    "level" (c["scheme"] at internal steps c["dt"] on c["mesh"])."""
    sc = FLEXIBLE[c["scene"]]
    t0 = time.perf_counter()
    m = _model(c)
    setup = time.perf_counter() - t0
    dt_max = c["dt"] if c["kind"] == "level" else DT_MAX
    th, tip, wall, cpu = _run(m, sc, dt_max, c.get("steps", 10 ** 9))
    st, total = dict(m.stats), wall
    for _ in range(REPEATS - 1 if c["kind"] != "level" else 0):
        if total > REPEAT_BUDGET:
            break
        again = _run(_model(c), sc, dt_max)
        if again[0] != th:
            raise RuntimeError(f"{c}: a repeated run differs")
        total += again[2]
        wall, cpu = min(wall, again[2]), min(cpu, again[3])
    n_comm = len(th) - 1
    if c["kind"] == "level":
        _check_grid(c, st, n_comm)
    t_end = sc.t_end
    return {"theta": th, "tip": tip, "setup_s": setup, "wall_per_sim_s": wall / t_end,
            "cpu_per_sim_s": cpu / t_end, "ndof": int(m.ndof), "beta": float(m.beta),
            "f1": float(m.modal.f1), "stats": st,
            "newton_per_stage": st["newton_iterations"] / max(1, st["stages"]),
            "stages_per_comm": st["stages"] / n_comm, "steps_per_comm": st["steps"] / n_comm,
            "excited_per_sim_s": st["excited_steps"] / t_end,
            "refreshes_per_sim_s": st["tangent_refreshes"] / t_end,
            "full_newton_per_sim_s": st["full_newton_steps"] / t_end,
            "refinements_per_sim_s": st["accuracy_refinements"] / t_end,
            "error_estimate": float(m.error_estimate),
            "rejections": st["rejections"], "peak_rss_mb": peak_rss_mb(),
            "source_hash": source_hash()}


def configurations(names: list[str], cost_only: frozenset = frozenset()) -> list[dict]:
    """The defaults first (each damped run next to its undamped one), then the reference runs of
    the cheapest recipes first (none for the scenes in cost_only)."""
    cfgs = [dict(scene=n, kind=k) for n in names for k in ("default", "undamped")]
    runs = {}
    for n in names:
        if n in cost_only:
            continue
        for role in ("ref", "check", "split"):
            for r in reference_runs(n)[role]:
                runs[run_key(n, r)] = dict(scene=n, kind="level", scheme=r[0], dt=r[1],
                                           mesh=r[2])

    def cost(c):  # stages per simulated second × horizon, the fine mesh ~3× the default's
        stages = {"suzuki4": 5, "em2": 1}[c["scheme"]] / c["dt"]
        return stages * FLEXIBLE[c["scene"]].t_end * (3.0 if c["mesh"] == "fine" else 1.0)
    return cfgs + sorted(runs.values(), key=cost)


def load_cache(header: dict | None = None) -> dict:
    """run key -> stored reference run of CACHE that solves the present problem with the present
    Newton tolerance (`common.read_references`; one computed on other model sources is replayed
    before use, `_execute`)."""
    return {k: r for k, r in read_references(CACHE, "runs").items()
            if r.get("ref_tol_u") == REF_TOL_U}


def _execute(cfgs: list[dict], cache: dict, reuse: bool):
    """Run (or take from the cache) every configuration: (scene, kind) or run key -> result, the
    failures, reference run key -> how it was had (`references_summary`), and the model sources
    of the runs made."""
    results, failed, done, hashes = {}, [], {}, []
    for i, c in enumerate(cfgs):
        key = run_key(c["scene"], [c["scheme"], c["dt"], c["mesh"]]) if c["kind"] == "level" \
            else (c["scene"], c["kind"])
        label = key if isinstance(key, str) else " ".join(key)
        if reuse and isinstance(key, str) and key in cache:
            how = take_reference(cache[key], Path(__file__), c)
            if how is not None:
                results[key] = cache[key]
                done[key] = how
                print(f"[{i + 1}/{len(cfgs)}] {label}: {how} ({CACHE.name})", flush=True)
                continue
            print(f"[{i + 1}/{len(cfgs)}] {label}: its replay disagrees, recomputed", flush=True)
        try:
            r = run_worker(Path(__file__), c, timeout=4 * 3600.0)
        except RuntimeError as e:  # a step failure: recorded, the benchmark goes on
            failed.append({"scene": c["scene"], "run": label,
                           "failure": str(e).strip().splitlines()[-1][:200]})
            print(f"[{i + 1}/{len(cfgs)}] {label}: FAILED {failed[-1]['failure']}", flush=True)
            continue
        results[key] = r
        hashes.append(r["source_hash"])
        if isinstance(key, str):
            done[key] = "computed"
            cache[key] = {k: r[k] for k in ("theta", "tip", "wall_per_sim_s", "newton_per_stage",
                                            "ndof", "beta", "f1", "source_hash")}
            cache[key]["ref_tol_u"] = REF_TOL_U
            write_references(CACHE, "damped_cost", "runs",
                             {**read_references(CACHE, "runs"), **cache})
        print(f"[{i + 1}/{len(cfgs)}] {label}: {r['wall_per_sim_s']:.2f} s/s, "
              f"{r['newton_per_stage']:.2f} it/stage, {r['stages_per_comm']:.1f} stages/step, "
              f"dofs {r['ndof']}", flush=True)
    return results, failed, done, hashes


TIP_TOL = 0.02    # of the reference's peak |tip|
TIP_FLOOR = 1e-8  # [m]: the least tip scale
COST = ("wall_per_sim_s", "cpu_per_sim_s", "newton_per_stage", "stages_per_comm",
        "steps_per_comm", "excited_per_sim_s", "refreshes_per_sim_s", "full_newton_per_sim_s",
        "refinements_per_sim_s", "error_estimate", "rejections")


def _combined(scene: str, results: dict, role: str):
    runs = [results.get(run_key(scene, r)) for r in reference_runs(scene)[role]]
    return None if any(r is None for r in runs) else combine(runs)


def _errors(a: dict, b: dict, scale: float) -> tuple:
    """max |θ_a − θ_b| [rad], max |tip_a − tip_b| / scale and the time of the latter [s]."""
    dtip = np.abs(np.asarray(a["tip"]) - np.asarray(b["tip"]))
    return (float(np.max(np.abs(np.asarray(a["theta"]) - np.asarray(b["theta"])))),
            float(np.max(dtip)) / scale, float(np.argmax(dtip)) * H)


def analyse(scene: str, results: dict) -> dict:
    """One row: the default's errors against the reference and their split into time and mesh
    error, the reference's check, and the costs damped and undamped with their ratio."""
    row = {"scene": scene, "damping_ratio": FLEXIBLE[scene].params["damping_ratio"]}
    d, u = results.get((scene, "default")), results.get((scene, "undamped"))
    for prefix, r in (("", d), ("undamped_", u)):
        if r is not None:
            row.update({prefix + k: r[k] for k in COST})
    if d is not None and u is not None:
        row["wall_ratio"] = d["wall_per_sim_s"] / u["wall_per_sim_s"]
        row["cpu_ratio"] = d["cpu_per_sim_s"] / u["cpu_per_sim_s"]
    ref, check, split = (_combined(scene, results, k) for k in ("ref", "check", "split"))
    if ref is None:
        row["meets"] = "no reference (--cost-only)"
        return row
    first = results[run_key(scene, reference_runs(scene)["ref"][0])]
    row.update(ref_ndof=first["ndof"], ref_beta_s=first["beta"], ref_f1_hz=first["f1"])
    peak = float(np.max(np.abs(ref["tip"])))
    scale = max(peak, TIP_FLOOR)
    row["tip_peak_m"] = peak
    if check is not None:
        row["check_theta"], row["check_tip"], _ = _errors(check, ref, scale)
    if split is not None:
        row["mesh_theta"], row["mesh_tip"], _ = _errors(split, ref, scale)
    if d is None:
        return row
    row["theta_err"], row["tip_err"], row["tip_err_at_s"] = _errors(d, ref, scale)
    row["meets"] = "yes" if row["theta_err"] <= THETA_TOL and row["tip_err"] <= TIP_TOL else \
        "no: " + ", ".join(w for w, bad in (("θ", row["theta_err"] > THETA_TOL),
                                            ("tip", row["tip_err"] > TIP_TOL)) if bad)
    if split is not None:
        row["time_theta"], row["time_tip"], _ = _errors(d, split, scale)
    return row


def _table(rows, cols, heads) -> list[str]:
    out = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    return out + ["| " + " | ".join(_fmt(r.get(c, "")) for c in cols) + " |" for r in rows]


def _fmt(v):
    return f"{v:.3g}" if isinstance(v, float) else str(v)


def _pairs(rows, *keys):
    """Rows with "a / b" columns for the damped and undamped value of each key."""
    out = []
    for r in rows:
        r = dict(r)
        for k in keys:
            r[k + "_pair"] = f"{_fmt(r.get(k, ''))} / {_fmt(r.get('undamped_' + k, ''))}"
        out.append(r)
    return out


def report(rows, failed, info, total, hashes):
    header = seal(dict(info, total_wall_s=total), hashes)
    write_csv(RESULTS / "damped_cost.csv", rows, header)
    md = [f"Accuracy of the full model at the FMU's defaults (theta_tol {THETA_TOL} rad over the "
          "scene's length) against the converged damped reference "
          f"(θ within {THETA_TOL} rad, tip within {TIP_TOL:.0%} of the reference's peak |tip|, "
          f"at least {TIP_FLOOR} m); time error: against the reference's time discretization on "
          "the default mesh; mesh error: that run against the reference; check: the reference "
          "against the next coarser setting of its recipe.", ""]
    md += _table(rows, ["scene", "damping_ratio", "theta_err", "error_estimate", "tip_peak_m",
                        "tip_err", "tip_err_at_s", "meets", "time_theta", "time_tip",
                        "mesh_theta", "mesh_tip", "check_theta", "check_tip"],
                 ["scene", "ζ₁", "θ error [rad]", "estimate [rad]", "peak tip [m]",
                  "tip error / peak", "at [s]", "meets", "time error θ", "time error tip",
                  "mesh error θ", "mesh error tip", "check θ", "check tip"])
    md += ["", "Cost, damped / the same scene undamped (damping_ratio 0), same run:", ""]
    keys = ("wall_per_sim_s", "newton_per_stage", "stages_per_comm", "steps_per_comm",
            "excited_per_sim_s", "refreshes_per_sim_s", "full_newton_per_sim_s",
            "refinements_per_sim_s", "rejections")
    md += _table(_pairs(rows, *keys), ["scene", "wall_ratio", "cpu_ratio"]
                 + [k + "_pair" for k in keys],
                 ["scene", "wall ratio", "CPU ratio", "wall s / sim s", "Newton it. / stage",
                  "stages / step", "internal steps / step", "excited steps / sim s",
                  "tangent refreshes / sim s", "full-Newton it. / sim s",
                  "estimate refinements / sim s", "rejected steps"])
    cheaper = sorted((r for r in rows if "wall_ratio" in r), key=lambda r: r["wall_ratio"])
    md += ["", "Cheaper damped (wall ratio < 1): " + (", ".join(
        f"{r['scene']} {r['wall_ratio']:.2f}" for r in cheaper if r["wall_ratio"] < 1) or "none")
        + "; dearer: " + (", ".join(f"{r['scene']} {r['wall_ratio']:.2f}" for r in cheaper
                                    if r["wall_ratio"] >= 1) or "none") + "."]
    md += ["", "References (fine mesh, maxh / 2):", ""]
    md += _table([dict(r, recipe=settings_of(r["scene"])) for r in rows if "ref_ndof" in r],
                 ["scene", "recipe", "ref_ndof", "ref_f1_hz", "ref_beta_s"],
                 ["scene", "recipe", "dofs", "f₁ [Hz]", "β [s]"])
    if failed:
        md += ["", "Failed runs:", ""] + [f"- {f['run']}: {f['failure']}" for f in failed]
    write_md(RESULTS / "damped_cost.md", header, "\n".join(md))
    print("\n".join(md))


def settings_of(scene: str) -> str:
    scheme, k = REFERENCE[body_of(scene)]
    if scheme == "suzuki4":
        return f"suzuki4 at H/{k}, check at H/{k // 2}"
    return (f"em2 Richardson of H/{2 * k}, H/{4 * k}; check: of H/{k}, H/{2 * k}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", help="comma-separated damped scene names (default: all)")
    ap.add_argument("--cost-only", default="",
                    help="comma-separated scenes whose cost alone is measured, without the "
                    "converged reference (the steel one at H/128 takes hours)")
    ap.add_argument("--reuse-references", action="store_true",
                    help=f"take the reference runs stored in {CACHE.name} instead of "
                    "recomputing them (replayed where computed on other model sources)")
    a = parse_or_work(ap, worker, argv)
    if a is None:
        return
    names = damped_scenes(a.only)
    if not names:
        raise SystemExit(f"no damped scene in {a.only!r}: {', '.join(damped_scenes())}")
    info = result_header("damped_cost", settings=settings_text())
    t_start = time.perf_counter()
    cost_only = frozenset(filter(None, a.cost_only.split(",")))
    results, failed, done, hashes = _execute(configurations(names, cost_only), load_cache(),
                                             a.reuse_references)
    rows = [analyse(n, results) for n in names]
    info["references"] = references_summary(done)
    report(rows, failed, info, round(time.perf_counter() - t_start, 1), hashes)


def references_summary(done: dict) -> str:
    """How the table's reference runs were had: counts of "computed", "stored" and replayed."""
    counts = {}
    for how in done.values():
        counts[how] = counts.get(how, 0) + 1
    return "; ".join(f"{n} {how}" for how, n in sorted(counts.items())) or "none"


def settings_text() -> str:
    recipes = "; ".join(f"{b}: {settings_of(b + '_damped')}" for b in REFERENCE)
    return (f"H {H} s; default: fidelity full, scheme auto, dt_max {DT_MAX}, theta_tol "
            f"{THETA_TOL} rad over the scene's length, the body's default mesh; "
            f"undamped: the same with damping_ratio 0; reference: maxh/2, tol_u {REF_TOL_U} m, "
            f"{recipes}")


if __name__ == "__main__":
    main()
