"""The reduced model on a spinning flexible body: accuracy against the spin rate ω/Ω₁.

Issue 11 asks the reduced model to stay accurate up to a spin rate of at least 0.5 Ω₁ (Ω₁ the
first elastic frequency of the pinned body); the flexible scenes reach only 0.26. Here the body
hangs at θ0 = 0 and is launched with ω0 = f·Ω₁ under gravity and no torque, so it goes over the
top for the whole run, gravity modulating the rate and bending the rod once per turn while the
centrifugal preload stiffens it. Per body and f, against the converged full model (the
twice-finer mesh, suzuki4, internal steps of at most 0.000625 s and 0.2 rad):

* the reduced model at its defaults (H = 0.01, dt_max 0.04, its validity guard on): max |θ − θ_ref|
  [rad], the tip deflection's max deviation in % of the reference's peak, the largest |ω|/Ω₁ it
  reached, and the failure if it refused a step;
* the same reduced model with its guard off (`deflection_limit` and `spin_fraction` unbounded):
  what the guard protects against;
* the full model at the FMU defaults (the default mesh, scheme auto), and on the default mesh
  at the reference's time steps: the part of every error that is the default mesh's.

    python benchmarks/reduced_spin.py [--bodies soft] [--fractions 0.1 0.2 0.3 0.4 0.45] [--t-end 1]

Writes benchmarks/results/reduced_spin.{md,csv}.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import RESULTS, parse, result_header, seal, write_csv, write_md  # noqa: E402

from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions  # noqa: E402
from fmu_pendulum.errors import StepFailure  # noqa: E402
from fmu_pendulum.reduced.model import ReducedPendulum  # noqa: E402
from pendulum_lab.scenes import BODIES, H  # noqa: E402

REF_DT = 0.000625
REF_SCHEME = "suzuki4"  # yoshida4 at 0.0025 s is 6e-3 rad off on the soft body at 0.45 Ω₁
KINDS = ("reduced", "reduced_unguarded", "full", "full_fine_dt")
OUTPUTS = ("reduced_spin.csv", "reduced_spin.md", "reduced_spin_time.md")


def build(kind: str, p: PendulumParams, w0: float):
    """(model, dt_max) of one kind of run (module docstring)."""
    if kind.startswith("reduced"):
        m = ReducedPendulum(p, 0.0, w0)
        if kind == "reduced_unguarded":
            m.deflection_limit, m.spin_fraction = float("inf"), float("inf")
        return m, 0.04
    if kind == "full_fine_dt":
        return FullPendulum(p, 0.0, w0, SolverOptions(scheme=REF_SCHEME)), REF_DT
    return FullPendulum(p, 0.0, w0), 0.04


def trajectory(m, t_end: float, dt_max: float, omega1: float):
    """θ, tip deflection and the largest |ω|/Ω₁ at every communication point until t_end or
    the first refused step (its message)."""
    th, tip, spin, failure = [m.theta], [m.tip_deflection()], 0.0, ""
    t0 = time.perf_counter()
    for _ in range(int(round(t_end / H))):
        try:
            m.advance(0.0, H, dt_max)
        except StepFailure as e:
            failure = f"{e.kind} at t = {m.t:.2f}: {str(e)[:90]}"
            break
        except (ArithmeticError, ValueError) as e:  # the unguarded model far beyond its range
            failure = f"{type(e).__name__} at t = {m.t:.2f}: {str(e)[:90]}"
            break
        th.append(m.theta)
        tip.append(m.tip_deflection())
        spin = max(spin, abs(m.omega) / omega1)
    return np.array(th), np.array(tip), spin, failure, time.perf_counter() - t0


def time_error(bodies, fractions, t_end: float, info: dict):
    steps, fine = (0.04, 0.005, 0.0025), 0.0003125
    lines = ["# The reduced model's time error on a launched spin (benchmarks/reduced_spin.py "
             "--time-error)", "",
             f"max |θ(dt_max) − θ(dt_max {fine})| [rad] over {t_end} s, guard off, H = {H}.", "",
             "| body | f = ω0/Ω₁ | " + " | ".join(f"dt_max {d}" for d in steps) + " |",
             "|---|---|" + "---|" * len(steps)]
    for body in bodies:
        p = PendulumParams(**BODIES[body][0])
        omega1 = float(ReducedPendulum(p)._Om[0])
        for f in fractions:
            runs = {}
            for d in steps + (fine,):
                m = ReducedPendulum(p, 0.0, f * omega1)
                m.deflection_limit, m.spin_fraction = float("inf"), float("inf")
                runs[d] = trajectory(m, t_end, d, omega1)[0]
            lines.append(f"| {body} | {f:.2f} | " + " | ".join(
                f"{np.abs(runs[d] - runs[fine]).max():.1e}" for d in steps) + " |")
            print(lines[-1], flush=True)
    write_md(RESULTS / "reduced_spin_time.md", seal(info), "\n".join(lines))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bodies", nargs="+", default=["soft"])
    ap.add_argument("--fractions", nargs="+", type=float, default=[0.1, 0.2, 0.3, 0.4, 0.45])
    ap.add_argument("--t-end", type=float, default=1.0)
    ap.add_argument("--time-error", action="store_true")
    args = parse(ap, argv)
    info = result_header("reduced_spin")
    if args.time_error:
        return time_error(args.bodies, args.fractions, args.t_end, info)
    rows = []
    for body in args.bodies:
        p = PendulumParams(**BODIES[body][0])
        probe = ReducedPendulum(p)
        omega1 = float(probe._Om[0])
        for f in args.fractions:
            w0 = f * omega1
            ref = FullPendulum(p.with_(maxh=p.maxh / 2, max_dofs=200_000), 0.0, w0,
                               SolverOptions(scheme=REF_SCHEME))
            th_r, tip_r, _, fail_r, wall_r = trajectory(ref, args.t_end, REF_DT, omega1)
            if fail_r:
                raise RuntimeError(f"{body} f={f}: the reference failed: {fail_r}")
            peak = float(np.abs(tip_r).max())
            for kind in KINDS:
                m, dt_max = build(kind, p, w0)
                th, tip, spin, failure, wall = trajectory(m, args.t_end, dt_max, omega1)
                n = len(th)
                row = {"body": body, "fraction": f, "omega0": w0, "omega1": omega1,
                       "model": kind, "theta_err": float(np.abs(th - th_r[:n]).max()),
                       "tip_err_pct": 100 * float(np.abs(tip - tip_r[:n]).max()) / peak,
                       "tip_peak": peak, "spin_reached": spin, "wall_per_s": wall / args.t_end,
                       "ref_wall_per_s": wall_r / args.t_end, "failure": failure}
                rows.append(row)
                print(f"{body} f={f:.2f} {kind:18s} θ err {row['theta_err']:.2e} tip "
                      f"{row['tip_err_pct']:.1f} % spin {spin:.3f} {failure}", flush=True)
    header = seal({**info, "settings": f"H {H}, t_end {args.t_end}, "
                                       f"reference maxh/2 {REF_SCHEME} dt_max {REF_DT}"})
    write_csv(RESULTS / "reduced_spin.csv", rows, header)
    lines = ["# Reduced model on a spinning flexible body (benchmarks/reduced_spin.py)", "",
             f"Launched from hanging with ω0 = f Ω₁, gravity, no torque, H = {H}, {args.t_end} s; "
             f"reference: full model on the twice-finer mesh, {REF_SCHEME}, dt_max {REF_DT}; "
             "full_fine_dt: the default mesh at the reference's steps.", "",
             "| body | f = ω0/Ω₁ | Ω₁ [rad/s] | model | max θ err [rad] | tip err [% of peak] |"
             " tip peak [m] | max |ω|/Ω₁ reached | wall s / s | failure |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['body']} | {r['fraction']:.2f} | {r['omega1']:.1f} | {r['model']} |"
                     f" {r['theta_err']:.2e} | {r['tip_err_pct']:.1f} | {r['tip_peak']:.2e} |"
                     f" {r['spin_reached']:.3f} | {r['wall_per_s']:.3f} | {r['failure'] or 'none'} |")
    write_md(RESULTS / "reduced_spin.md", header, "\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    sys.exit(main())
