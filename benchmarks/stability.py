"""Numerical-stability stress suite: long runs, fast spins, hard torque steps, any communication step.

    python benchmarks/stability.py             # full suite, ~7 min on 2 shared cores
    python benchmarks/stability.py --quick     # short horizons, coarse mesh, ~1.5 min
    python benchmarks/stability.py --only spin20,swing60    # a subset

The cases, their runner and their bounds live in `pendulum_lab.stress_suite`. Every case runs in
a fresh subprocess through the FMU's path, `advance(Mz, H, dt_max)` with the torque held over
each communication step H, and, for the rigid reference, the exact rigid ODE with
the same zero-order-held torque and m, I, ℓ of the same mesh. Measured per case:

* energy balance: max over the run of |E(t) − E(0) − W(t)| / E_scale, E = kinetic + strain +
  gravity, W the work of the drive torque (FullPendulum tracks it exactly; for the tutorial
  scheme W = Σ Mz·Δθ, its rigid-proxy estimate), E_scale stated per case;
* angular momentum drift |L(t) − L(0)| / |L(0)| (torque-free spins, gravity off);
* Newton failures (a `NewtonFailure` raised, or, for the tutorial scheme, a step whose
  `NewtonMinimization` did not converge and was accepted anyway) and step rejections (halvings);
* max |θ − θ_rigid| where the rigid ODE is the right reference (see each case's note), max |θ|
  for the swings (the energy bounds it by θ0), wall time.

Each case passes when every stated bound holds. Results: benchmarks/results/stability{,_quick}.csv.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import (RESULTS, parse_or_work, peak_rss_mb, read_json, restamp,  # noqa: E402
                    result_header, run_worker, seal, source_hash, write_csv, write_json, write_md)
from pendulum_lab.stress_suite import (DT_MAX, ENERGY_TOL, MOMENTUM_TOL, SCHEME, cases,  # noqa: E402
                                       run_case, verdict)
from fmu_pendulum import fidelity  # noqa: E402

FMU_DEFAULTS = f"{fidelity.DEFAULT_SCHEME}, dt_max {fidelity.DEFAULT_DT_MAX}"
OUTPUTS = ("stability*.csv", "stability*.md", "stability*_raw.json")


def worker(c: dict) -> dict:
    """One case in this (fresh) process, with its peak memory and the model sources' hash."""
    return dict(run_case(c), peak_rss_mb=peak_rss_mb(), source_hash=source_hash())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="10 %% horizons, coarse mesh")
    ap.add_argument("--only", help="comma-separated case names")
    ap.add_argument("--no-tutorial", action="store_true", help="skip the tutorial-scheme cases")
    ap.add_argument("--rejudge", action="store_true",
                    help="re-apply the bounds to the stored raw results instead of running")
    a = parse_or_work(ap, worker, argv)
    if a is None:
        return
    cs = cases(a.quick, tutorial=not a.no_tutorial, reduced=True)
    if a.only:
        keep = set(a.only.split(","))
        cs = [c for c in cs if c["case"] in keep]
    suffix = ("_quick" if a.quick else "") + ("_subset" if a.only else "")
    raw_path = RESULTS / f"stability{suffix}_raw.json"
    if a.rejudge:  # re-apply the bounds to stored results without re-running
        raw = read_json(raw_path)
        info, rows, total = restamp(raw.get("header") or raw.get("machine")), [], raw["total_wall_s"]
        notes = {c["case"]: c["note"] for c in cases(a.quick, reduced=True)}
        for c, r in raw["pairs"]:
            c = dict(c, note=notes.get(c["case"], c.get("note", "")))
            ok, why = verdict(c, r) if "energy_drift_rel" in r else (False, "worker crashed")
            rows.append(dict(c, **r, passed=ok, why=why))
        return report(rows, info, total, suffix, a)
    info = result_header("stability")
    t_start = time.perf_counter()
    rows, pairs = [], []
    for i, c in enumerate(cs):
        try:
            r = run_worker(Path(__file__), c)
        except RuntimeError as e:
            r = {"failure": str(e)[-300:], "newton_failures": 1, "t_sim": 0.0}
            rows.append(dict(c, **r, passed=False, why="worker crashed"))
            pairs.append((c, r))
            print(f"[{i + 1}/{len(cs)}] {c['case']}: CRASHED {e}", flush=True)
            continue
        ok, why = verdict(c, r)
        rows.append(dict(c, **r, passed=ok, why=why))
        pairs.append((c, r))
        print(f"[{i + 1}/{len(cs)}] {c['case']} ({c['model']}, H={c['H']:g}, dt_max={c['dt_max']:g}, "
              f"maxh={c['maxh']:g}): {'PASS' if ok else 'FAIL'} {why} | E {r['energy_drift_rel']:.2e} "
              f"L {r['L_drift_rel'] if r['L_drift_rel'] is None else format(r['L_drift_rel'], '.2e')} "
              f"θerr {r['max_theta_err_rigid']:.2e} rej {r['rejections']} wall {r['wall']:.1f} s",
              flush=True)
    total = round(time.perf_counter() - t_start, 1)
    info = seal(info, [r["source_hash"] for _, r in pairs if "source_hash" in r])
    write_json(raw_path, info, {"pairs": pairs, "total_wall_s": total})
    return report(rows, info, total, suffix, a)


def report(rows, info, total, suffix, a):
    header = dict(info)
    header.update({
        "fem_settings": f"scheme {SCHEME}, dt_max {DT_MAX} unless the case says otherwise",
        "fmu_fidelity_defaults_at_run_time": FMU_DEFAULTS,
        "energy_bound": f"max |E - E0 - W| / E_scale <= {ENERGY_TOL:g}",
        "momentum_bound": f"max |L - L0| / |L0| <= {MOMENTUM_TOL:g} (free spins)",
        "theta_rigid": "exact rigid ODE with the same zero-order-held torque and the same mesh's m, I, l",
        "total_wall_s": total,
    })
    cols = ["case", "model", "passed", "why", "maxh", "order", "H", "dt_max", "t_end", "completed", "t_sim",
            "wall", "cpu", "wall_per_sim_s", "energy_scale_J", "energy_drift_rel", "L_drift_rel",
            "newton_failures", "first_failure_t", "rejections", "full_newton_steps", "steps",
            "newton_per_step", "max_theta_err_rigid", "theta_rigid_tol", "max_abs_theta", "t_theta_exceeds_max",
            "theta_end", "theta_rigid_end", "omega_end", "peak_rss_mb", "failure", "note"]
    write_csv(RESULTS / f"stability{suffix}.csv", rows, header, cols)
    md = ["| case | model | H / dt_max [s] | maxh | t [s] | energy drift | L drift | Newton fail. | "
          "rejections | max abs(θ−θ_rigid) [rad] | wall [s] | result |", "|" + "---|" * 12]
    for r in rows:
        ld = r.get("L_drift_rel")
        md.append(f"| {r['case']} | {r['model']} | {r['H']:g} / {r['dt_max']:g} | {r['maxh']:g} | "
                  f"{r.get('t_sim', 0):.3g} | {r.get('energy_drift_rel', float('nan')):.1e} | "
                  f"{'' if ld is None else format(ld, '.1e')} | {r.get('newton_failures', '')} | "
                  f"{r.get('rejections', '')} | {r.get('max_theta_err_rigid', float('nan')):.1e} | "
                  f"{r.get('wall', float('nan')):.0f} | {'pass' if r['passed'] else 'FAIL: ' + r['why']} |")
    write_md(RESULTS / f"stability{suffix}.md", header, "\n".join(md))
    print("\n".join(md))
    print(f"total {header['total_wall_s']} s")


if __name__ == "__main__":
    main()
