"""Error control: every run ends within theta_tol of its converged reference or is refused.

    python -m benchmarks error_control                      # every scene, hours
    python -m benchmarks error_control --only steel,steel_torque,steel_hold
    python -m benchmarks error_control --references-only   # the missing references, then stop
    python -m benchmarks error_control --jobs 2             # two runs at a time

The brute-force table of the accuracy issue: the flexible scenes (pendulum_lab.scenes group
"flexible": the steel default and the flexible bodies, released / under torque / held, undamped
and damped) and the perturbed set (group "perturbed"), at theta_tol 1e-4 and 1e-5, for fidelity
auto and full at the FMU's defaults (H = 0.01 s, dt_max 0.04, scheme auto, the horizon the
scene's length). Per run, in a fresh process: whether it completed or was refused (and why), the
largest |θ − θ_ref| against the converged reference over the steps it took, its final
error_estimate, and the wall time. The reference: the twice-finer mesh with small internal
steps and small rotations per step (`reference_settings`), no error control; on a damped scene,
damped_cost's converged reference (`damped_reference`). Verdicts: "ok" when
every step it returned OK (all of a completed run, those before a refusal) is within theta_tol;
"bounds" when the estimate is at least the true error; "within 10x" when it bounds it and is at
most ten times it (the true error floored at 1e-9 rad), as issue 22 asks. Writes
benchmarks/results/error_control.{md,csv} and the references to
benchmarks/references/error_control_references.json (data: `common`'s references rule).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import (RESULTS, needs_replay, parse_or_work, read_references,  # noqa: E402
                    references_dir, result_header, run_worker, seal, source_hash,
                    take_reference, write_csv, write_md, write_references)
from pendulum_lab.scenes import FLEXIBLE, PERTURBED, H  # noqa: E402

OUTPUTS = ("error_control.md", "error_control.csv")
TOLS = (1e-4, 1e-5)
KINDS = ("auto", "full")
REF_CACHE = references_dir() / "error_control_references.json"
FLOOR = 1e-9   # [rad] the true error below which the estimate's ratio is taken against this


def scene(name: str):
    return FLEXIBLE[name] if name in FLEXIBLE else PERTURBED[name]


# The references' largest rotation per internal step [rad]. The model's own limit
# (stepping.DTHETA_MAX, 0.2) binds on the slender rod's spin-up to 180 rad/s: there the reference
# at 0.2 is 2.0e-4 rad off the same run at 0.05, but the runs at 0.05, 0.025 and 0.0125 still
# differ by up to 4.6e-5 without converging (not the Newton tolerance: 1e-12 m changes the 0.025
# run by 9e-8), so the spin-up's reference is good to about 5e-5 rad, not to its 1e-5 rows. It
# binds only above REF_DTHETA / dt_max (20 rad/s at suzuki4's 0.00125 s).
REF_DTHETA = 0.025


def reference_settings(name: str) -> list:
    """[scheme, dt_max [s], dtheta_max [rad]] of the scene's reference on the twice-finer mesh:
    the midpoint rule at small steps on a heavily damped body (the compositions are unstable
    there), else suzuki4."""
    sc = scene(name)
    if sc.params.get("damping_ratio", 0.0) >= 0.1:
        return ["em2", 0.0002, REF_DTHETA]
    return ["suzuki4", 0.00125, REF_DTHETA]


def _computed_with(ref: dict, settings: list) -> bool:
    """Whether a stored reference is one `settings` would compute. A reference stored without
    its settings was computed at the model's DTHETA_MAX; it is the same computation where the
    rotation limit would never have bound: where its fastest rate, the largest mean rate of a
    communication step plus twice the largest |Δ²θ| / H of its θ (the rate inside a step
    differs from the step's mean by at most |α| H), never turned by more than dtheta_max in an
    internal step of dt_max."""
    if "settings" in ref:
        return ref["settings"] == settings
    theta = np.asarray(ref.get("theta", []))
    if len(theta) < 3:
        return False
    fastest = (float(np.max(np.abs(np.diff(theta))))
               + 2.0 * float(np.max(np.abs(np.diff(theta, 2))))) / H  # [rad/s]
    return fastest * settings[1] <= settings[2]


def worker(c: dict) -> dict:
    """One run (c["kind"] a fidelity, c["tol"]) or the reference of scene c["scene"]."""
    from fmu_pendulum import PendulumParams, SolverOptions, StepFailure
    from fmu_pendulum.accuracy import Accuracy
    from fmu_pendulum.fidelity import make_model
    sc = scene(c["scene"])
    p = PendulumParams(**sc.params)
    if c["kind"] == "reference":
        scheme, dt_max, dtheta_max = reference_settings(c["scene"])
        p = p.with_(maxh=p.maxh / 2, max_dofs=10 ** 6)
        m = make_model("full", p, sc.theta0, sc.omega0,
                       SolverOptions(scheme=scheme, dtheta_max=dtheta_max),
                       accuracy=Accuracy(1.0, sc.t_end))
    else:
        dt_max = 0.04
        try:
            m = make_model(c["kind"], p, sc.theta0, sc.omega0, SolverOptions(),
                           accuracy=Accuracy(c["tol"], sc.t_end))
        except ValueError as e:
            return {"theta": [], "status": "refused at init", "reason": str(e)[:300],
                    "estimate": math.nan, "wall": 0.0}
    law, theta, status, reason = sc.law(m.rigid), [m.theta], "completed", ""
    t0 = time.perf_counter()
    for k in range(min(int(round(sc.t_end / H)), c.get("steps", 10 ** 9))):
        try:
            m.advance(law(m.theta, m.omega, k * H), H, dt_max)
        except StepFailure as e:
            status, reason = f"refused at {k * H:.2f} s", f"{e.kind}: {str(e)[:240]}"
            break
        theta.append(m.theta)
    return {"theta": theta, "status": status, "reason": reason, "wall": time.perf_counter() - t0,
            "estimate": float(getattr(m, "error_estimate", math.nan)),
            "source_hash": source_hash()}


def configurations(names, references: dict):
    """The missing references of the undamped scenes (a damped one is damped_cost's), then every
    run."""
    cfgs = [dict(scene=n, kind="reference") for n in names if n not in references]
    return cfgs + [dict(scene=n, kind=k, tol=tol) for n in names for tol in TOLS for k in KINDS]


def verdict(run: dict, ref, tol: float) -> dict:
    """The row of one run against its reference (None: no reference)."""
    th = np.asarray(run["theta"])
    row = {"status": run["status"], "estimate": run["estimate"],
           "wall_per_sim_s": run["wall"] / max((len(th) - 1) * H, 1e-12), "reason": run["reason"]}
    if ref is None or not len(ref["theta"]) or not len(th):
        return dict(row, ok="no reference" if ref is None or not len(ref["theta"]) else "refused")
    n = min(len(th), len(ref["theta"]))
    err = float(np.max(np.abs(th[:n] - np.asarray(ref["theta"][:n]))))
    est = run["estimate"]
    return dict(row, theta_err=err,
                ok="ok" if err <= tol else "WRONG OK" if run["status"] == "completed"
                else "WRONG OK before the refusal",
                bounds="yes" if est >= err else "no",
                within_10x="yes" if err <= est <= 10 * max(err, FLOOR) else "no",
                ratio=est / max(err, FLOOR))


def damped_reference(name: str) -> tuple[dict | None, str]:
    """The converged reference of a damped scene: damped_cost's (its recipe per body, checked
    against the next coarser setting; `damped_cost.reference_runs`), each run replayed where it
    was computed on other model sources; (None, why) when it is not stored or does not
    replay."""
    import damped_cost
    cache, runs = damped_cost.load_cache(), []
    for r in damped_cost.reference_runs(name)["ref"]:
        entry = cache.get(damped_cost.run_key(name, r))
        if entry is None:
            return None, "no damped_cost reference"
        c = dict(scene=name, kind="level", scheme=r[0], dt=r[1], mesh=r[2])
        if take_reference(entry, Path(damped_cost.__file__), c) is None:
            return None, "damped_cost's reference does not replay"
        runs.append(entry)
    theta = [float(x) for x in damped_cost.combine(runs)["theta"]]
    return ({"theta": theta, "status": "completed", "source_hash": runs[0]["source_hash"]},
            f"damped_cost's ({damped_cost.settings_of(name)})")


def load_references(names) -> tuple[dict, dict]:
    """(scene -> stored reference of REF_CACHE of the present problem with the scene's present
    `reference_settings`, replayed on the present code where it was computed on other model
    sources (`common.replays`); scene -> what was done) for the scenes `names`."""
    refs, how = {}, {}
    stored = read_references(REF_CACHE, "references")
    for n in names:
        if scene(n).params.get("damping_ratio", 0.0):
            refs[n], how[n] = damped_reference(n)
            continue
        r = stored.get(n)
        if r is None or not _computed_with(r, reference_settings(n)):
            continue
        if not needs_replay(r):
            refs[n], how[n] = r, "stored"
            continue
        if not len(r.get("theta", [])):  # nothing to replay: the problem's reference run failed
            refs[n], how[n] = r, f"failed on {r['source_hash']}: {r.get('reason', '')[:80]}"
            continue
        taken = take_reference(r, Path(__file__), dict(scene=n, kind="reference"), ("theta",))
        if taken is None:
            how[n] = "its replay disagrees: recomputed"
        else:
            refs[n], how[n] = r, taken
    return refs, how


def table(rows: list[dict]) -> str:
    cols = ["scene", "theta_tol", "fidelity", "status", "theta_err", "estimate", "ratio", "ok",
            "bounds", "within_10x", "wall_per_sim_s"]
    out = ["| " + " | ".join(cols) + " | reason |", "|" + "---|" * (len(cols) + 1)]
    for r in rows:
        cells = [f"{r[c]:.3g}" if isinstance(r.get(c), float) else str(r.get(c, "")) for c in cols]
        out.append("| " + " | ".join(cells) + f" | {r.get('reason', '')[:160]} |")
    return "\n".join(out)


def _in_parallel(cfgs: list[dict], jobs: int):
    """(index in cfgs, worker result) of every run, `jobs` worker processes at a time, as they
    finish. Each run's wall time is its own process's; two at a time on a 2-core machine leave
    each its core."""
    from concurrent.futures import ThreadPoolExecutor, as_completed
    with ThreadPoolExecutor(max(1, jobs)) as pool:
        futures = {pool.submit(run_worker, Path(__file__), c): i for i, c in enumerate(cfgs)}
        for f in as_completed(futures):
            yield futures[f], f.result()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="comma-separated scene names")
    ap.add_argument("--references-only", action="store_true",
                    help=f"compute the missing references into {REF_CACHE.name} and stop")
    ap.add_argument("--jobs", type=int, default=1,
                    help="runs at a time, each in its own process (references: one at a time)")
    a = parse_or_work(ap, worker, argv)
    if a is None:
        return
    names = a.only.split(",") if a.only else [*FLEXIBLE, *PERTURBED]
    info = result_header("error_control", H=H, tolerances=list(TOLS), fidelities=list(KINDS))
    refs, provenance = load_references(names)
    stored = read_references(REF_CACHE, "references")  # the other scenes' stay in the file
    rows, hashes = [], []
    cfgs = configurations(names, refs)
    for c in [c for c in cfgs if c["kind"] == "reference"]:
        out = run_worker(Path(__file__), c)
        hashes.append(out.pop("source_hash", None))
        refs[c["scene"]] = dict(out if out["status"] == "completed" else
                                {"theta": [], "status": out["status"], "reason": out["reason"]},
                                settings=reference_settings(c["scene"]), source_hash=hashes[-1])
        provenance[c["scene"]] = "computed"
        stored[c["scene"]] = refs[c["scene"]]
        write_references(REF_CACHE, "error_control", "references", stored)
    if a.references_only:
        return
    runs, by_index = [c for c in cfgs if c["kind"] != "reference"], {}
    for i, out in _in_parallel(runs, a.jobs):
        c = runs[i]
        hashes.append(out.pop("source_hash", None))
        by_index[i] = dict(scene=c["scene"], theta_tol=c["tol"], fidelity=c["kind"],
                           **verdict(out, refs.get(c["scene"]), c["tol"]))
        print(table([by_index[i]]).splitlines()[-1], flush=True)
    rows = [by_index[i] for i in sorted(by_index)]
    info["references"] = "; ".join(f"{k}: {v}" for k, v in provenance.items()) or "none"
    info = seal(info, [h for h in hashes if h])
    write_csv(RESULTS / "error_control.csv", rows, info)
    wrong = [r for r in rows if str(r.get("ok", "")).startswith("WRONG OK")]
    summary = [f"- runs: {len(rows)}; wrong OKs (steps returned OK beyond theta_tol, completed "
               f"or before a refusal): {len(wrong)}",
               f"- estimate bounds the error: "
               f"{sum(r.get('bounds') == 'yes' for r in rows)} of "
               f"{sum('bounds' in r for r in rows)}; within 10x: "
               f"{sum(r.get('within_10x') == 'yes' for r in rows)}"]
    write_md(RESULTS / "error_control.md", info,
             "# Error control against converged references\n\n" + "\n".join(summary) + "\n\n"
             + table(rows) + "\n")


if __name__ == "__main__":
    main()
