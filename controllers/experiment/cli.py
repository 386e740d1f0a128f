"""The command line of the main job, ``python -m controllers.experiment``.

A scene (`pendulum_lab.scenes.EXPERIMENT`, ``--scene``) fixes the FMU parameters, the move (set
point, duration, step), the controller budget (saturation, LQR design settling time) and which
controllers run; the options override any of them.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pendulum_lab.scenes import EXPERIMENT

from ..cosim.build import DEFAULT_FMU, REPO
from ..cosim.plants import PlantStepError
from ..design.defaults import DESIGNS, SATURATION_FACTOR
from .run import Config, run_experiment

DEFAULT_SCENE = "steel"


def _param(text: str):
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected name=value, got {text!r}")
    name, value = text.split("=", 1)
    return name.strip(), value.strip()


def _run_options(ap: argparse.ArgumentParser, designs):
    ap.add_argument("--scene", choices=tuple(EXPERIMENT), default=DEFAULT_SCENE,
                    help="; ".join(f"{s.name}: {s.description}" for s in EXPERIMENT.values()))
    ap.add_argument("--controller", choices=(*designs, "both", "all"),
                    help="which controller(s) to run: "
                         + ", ".join(f"{d.name} = {d.summary}" for d in designs.values())
                         + "; both = pid and lqr, all = every one (default: the scene's; "
                           "steel: both, soft: lqr and shaped)")
    ap.add_argument("--setpoint", type=float, help="θ_ref [rad] (default: the scene's; steel "
                                                   "π/2, soft 0.2)")
    ap.add_argument("--duration", type=float, help="simulated time [s] (default: the scene's; "
                                                   "steel 5, soft 3)")
    ap.add_argument("--dt", type=float, help="communication step [s] (default: the scene's; "
                                             "steel 0.01, soft 0.0025)")
    ap.add_argument("--substeps", type=int, default=1,
                    help="controller runs every SUBSTEPS communication steps (ZOH in between)")
    ap.add_argument("--u-max", type=float, default=None,
                    help=f"torque saturation [N m] (default: the scene's; steel "
                         f"{SATURATION_FACTOR:g}·m·g·ℓ of the FMU's mesh, about 5.8 N m; soft 1)")
    ap.add_argument("--no-replay", action="store_true",
                    help="flexible scenes: skip the open-loop FMU replay of the torque")


def _fmu_options(ap: argparse.ArgumentParser):
    fmu = ap.add_argument_group("FMU")
    fmu.add_argument("--fmu", type=Path, default=DEFAULT_FMU,
                     help="FMU path; built with build_fmu.py if missing or stale")
    fmu.add_argument("--rebuild", action="store_true", help="rebuild the FMU first")
    fmu.add_argument("--maxh", type=float, help="FMU parameter maxh, mesh size [m]")
    fmu.add_argument("--dt-max", type=float, help="FMU parameter dt_max, largest internal step [s]")
    fmu.add_argument("--fidelity", default="full",
                     help="FMU parameter fidelity: full (nonlinear FEM, the default here: the "
                          "experiment shows the FEM in the loop), reduced (the FMU's default, "
                          "much cheaper: README, Benchmarks), rigid")
    fmu.add_argument("--order", type=int, help="FMU parameter order, polynomial order")
    fmu.add_argument("--scheme",
                     help="FMU parameter scheme (auto, em2, yoshida4, suzuki4); the FMU's "
                          "default auto picks the cheapest composition accurate enough per "
                          "step (README, \"The full model's integrator\")")
    fmu.add_argument("--param", type=_param, action="append", default=[], metavar="NAME=VALUE",
                     help="any FMU parameter, repeatable (e.g. --param theta0=0.1 "
                          "--param gravity=false)")


def build_parser(designs=None) -> argparse.ArgumentParser:
    """The argument parser of ``python -m controllers.experiment``.

    Parameters
    ----------
    designs : dict, optional
        name -> `controllers.design.defaults.Design` offered by ``--controller``; default
        `DESIGNS`.

    Returns
    -------
    argparse.ArgumentParser
    """
    designs = DESIGNS if designs is None else designs
    ap = argparse.ArgumentParser(
        prog="python -m controllers.experiment",
        description="Closed-loop torque control of the FEM pendulum FMU (PID and LQR), compared "
                    "with the same controllers on the rigid ODE. Writes closed_loop.csv and "
                    "closed_loop.png to the output folder and prints the metrics table.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    _run_options(ap, designs)
    _fmu_options(ap)
    ap.add_argument("--out", type=Path, default=REPO / "results", help="output folder")
    ap.add_argument("--no-plot", action="store_true", help="skip the PNG")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    return ap


def config_from_args(args, designs=None) -> Config:
    """The experiment of the parsed arguments: the scene's values, overridden by the options.

    Parameters
    ----------
    args : argparse.Namespace
        From `build_parser`.
    designs : dict, optional
        The designs ``--controller all`` means; default `DESIGNS`.

    Returns
    -------
    Config
    """
    designs = DESIGNS if designs is None else designs
    scene = EXPERIMENT[args.scene]
    params = dict(scene.params)
    for name, flag in (("maxh", args.maxh), ("dt_max", args.dt_max),
                       ("fidelity", args.fidelity), ("order", args.order),
                       ("scheme", args.scheme)):
        if flag is not None:
            params[name] = flag
    params.update(dict(args.param))
    pick = lambda value, default: default if value is None else value
    loop = scene.loop
    names = {None: loop.controllers, "both": ("pid", "lqr"), "all": tuple(designs)}
    return Config(controllers=names.get(args.controller, (args.controller,)),
                  setpoint=pick(args.setpoint, loop.setpoint),
                  duration=pick(args.duration, scene.t_end), h=pick(args.dt, scene.h),
                  substeps=args.substeps, u_max=pick(args.u_max, loop.u_max), fmu=args.fmu,
                  fmu_params=params, out=args.out, rebuild=args.rebuild, plot=not args.no_plot,
                  progress=not args.no_progress, scene=scene.name,
                  settle_time=loop.settle_time, flexible=loop.flexible,
                  replay=not args.no_replay)


def main(argv=None, designs=None) -> int:
    """Run the experiment of the command line.

    Parameters
    ----------
    argv : list of str, optional
        Default sys.argv[1:].
    designs : dict, optional
        name -> `controllers.design.defaults.Design`; default `DESIGNS`.

    Returns
    -------
    int
        Exit status: 0 done, 1 a run failed, 2 bad input, 130 Ctrl-C.
    """
    args = build_parser(designs).parse_args(argv)
    cfg = config_from_args(args, designs)
    try:
        _, code = run_experiment(cfg, designs=designs)
    except (ValueError, PlantStepError, FileNotFoundError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return code
