"""The command line of ``python -m controllers.sweep`` (see `controllers.sweep`)."""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ..cosim.build import DEFAULT_FMU, REPO, ensure_fmu
from .driver import run_sweep
from .grid import SweepSpec
from .names import SpecError, fmu_name_table, model_digest, split_assignment
from .run import COMPLETED, release_process_fmu


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m controllers.sweep``.

    Returns
    -------
    argparse.ArgumentParser
    """
    ap = argparse.ArgumentParser(
        prog="python -m controllers.sweep",
        description="Many closed-loop experiments (controller + FEM pendulum FMU, rigid ODE as "
                    "reference) over a grid or Monte Carlo samples of FMU parameters and "
                    "controller settings, on Dask. Writes OUT/runs.csv (one row per run), "
                    "OUT/sweep.png and OUT/sweep.json.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--controller", default="pid",
                    help="controller(s): pid, lqr, or a list pid,lqr (swept)")
    ap.add_argument("--sweep", action="append", default=[], metavar="NAME=VALUES",
                    help="sweep NAME over a list a,b,c or lo:hi:n (n points); any FMU parameter "
                         "(E, rho, r_head, maxh, dt_max, ...) or controller setting (gain_scale, "
                         "u_max [N m], sat_factor, setpoint [rad]); repeatable, full factorial")
    ap.add_argument("--sample", action="append", default=[], metavar="NAME=DIST",
                    help="Monte Carlo: NAME drawn from normal(mu,sigma), uniform(a,b) or "
                         "lognormal(mu,sigma); repeatable; needs --samples and --seed")
    ap.add_argument("--samples", type=int, default=0, help="number of Monte Carlo samples")
    ap.add_argument("--seed", type=int, default=None, help="seed of the Monte Carlo draws")
    ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                    help="a fixed FMU parameter or controller setting for every run")
    ap.add_argument("--fidelity", default="reduced", help="FMU fidelity: reduced, full, rigid")
    ap.add_argument("--t-end", type=float, default=5.0, help="experiment duration [s]")
    ap.add_argument("--dt", type=float, default=0.01, help="communication step [s]")
    ap.add_argument("--workers", type=int, default=None,
                    help="LocalCluster worker processes (default: one per core)")
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="attach to an existing Dask scheduler (tcp://host:8786) instead")
    ap.add_argument("--serial", action="store_true", help="no Dask: run in this process")
    ap.add_argument("--fmu", type=Path, default=DEFAULT_FMU,
                    help="FMU path; built with build_fmu.py if missing or stale")
    ap.add_argument("--out", type=Path, default=REPO / "results" / "sweep", help="output folder")
    ap.add_argument("--retry-failed", action="store_true",
                    help="also re-run configurations recorded as failed")
    ap.add_argument("--no-plot", action="store_true", help="skip sweep.png")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    return ap


def spec_from_args(args, fmu: Path) -> SweepSpec:
    """The sweep of the parsed arguments.

    Parameters
    ----------
    args : argparse.Namespace
        From `build_parser`.
    fmu : pathlib.Path
        The .fmu file (its parameters are the names that can be set).

    Returns
    -------
    controllers.sweep.grid.SweepSpec

    Raises
    ------
    controllers.sweep.grid.SpecError
        For anything that cannot run.
    """

    if not (math.isfinite(args.t_end) and args.t_end > 0):
        raise SpecError(f"--t-end must be finite and > 0, got {args.t_end!r}")
    if not (math.isfinite(args.dt) and 0 < args.dt <= args.t_end):
        raise SpecError(f"--dt must be finite, > 0 and <= --t-end, got {args.dt!r}")
    n = round(args.t_end / args.dt)
    if not math.isclose(n * args.dt, args.t_end, rel_tol=1e-9):
        raise SpecError(f"--t-end {args.t_end!r} is not a whole number of steps --dt {args.dt!r}")
    if args.workers is not None and args.workers < 1:
        raise SpecError(f"--workers must be >= 1, got {args.workers}")
    if args.samples < 0:
        raise SpecError(f"--samples must be >= 0, got {args.samples}")
    spec = SweepSpec(names=fmu_name_table(fmu), model=model_digest(fmu), t_end=args.t_end,
                     dt=args.dt, n_samples=args.samples, seed=args.seed)
    spec.set_fixed("fidelity", args.fidelity)
    ctrls = [c.strip() for c in args.controller.split(",")]
    if len(ctrls) > 1:
        spec.add_grid("controller", args.controller)
    else:
        spec.set_fixed("controller", ctrls[0])
    for text in args.param:
        spec.set_fixed(*split_assignment(text))
    for text in args.sweep:
        spec.add_grid(*split_assignment(text))
    for text in args.sample:
        spec.add_sample(*split_assignment(text))
    spec.runs()  # checks --samples/--seed consistency now, as a command-line error
    return spec


def main(argv=None) -> int:
    """Run the sweep of the command line.

    Parameters
    ----------
    argv : list of str, optional
        Default sys.argv[1:].

    Returns
    -------
    int
        Exit status: 0 all recorded runs completed, 1 some failed, 2 bad input, 130 Ctrl-C.
    """
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        fmu = ensure_fmu(args.fmu, log=lambda m: print(m, file=sys.stderr))
        spec = spec_from_args(args, fmu)
    except SpecError as exc:
        ap.error(str(exc))  # exits with status 2
    except (FileNotFoundError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "sweep.json").write_text(json.dumps(
        {"argv": sys.argv[1:] if argv is None else list(argv), "fmu": str(fmu),
         "model": spec.model, "fixed": spec.fixed, "grid": spec.grid, "samples": spec.samples,
         "n_samples": spec.n_samples, "seed": spec.seed, "t_end": spec.t_end, "dt": spec.dt},
        indent=1, default=str) + "\n")
    try:
        res = run_sweep(spec, fmu, args.out, workers=args.workers, scheduler=args.scheduler,
                        serial=args.serial, retry_failed=args.retry_failed,
                        progress=not args.no_progress, plot=not args.no_plot)
    except ValueError as exc:  # e.g. --out holds another sweep
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        if args.serial:
            release_process_fmu(fmu)
    failed = sum(r["status"] != COMPLETED for r in res.rows.values())
    print(f"sweep: ran {res.ran} in {res.wall_time:.1f} s, skipped {res.skipped}; "
          f"{len(res.rows)} recorded, {failed} failed; wrote {res.csv}"
          + (f" and {res.plot}" if res.plot else ""))
    if res.interrupted:
        print("interrupted by Ctrl-C: finished runs are kept; re-run to continue",
              file=sys.stderr)
        return 130
    return 1 if failed else 0
