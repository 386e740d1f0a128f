"""The registry of model fidelities behind the FMU, with their defaults and output codes.

`make_model(fidelity, params, theta0, omega0, options)` returns an object with the protocol the
FMU slave relies on (and nothing else)::

    advance(Mz, H, dt_max)   Mz [N m] held over H [s], split into equal internal steps landing on
                             t + H by the one rule of `stepping.internal_steps` (⌈H/dt_max⌉,
                             more when the pendulum turns fast); atomic: raises ValueError (bad
                             input) or a `StepFailure` (unsolvable, its `kind` names why) with
                             the state unchanged
    t, theta, omega, alpha   [s], [rad] (unwrapped), [rad/s], [rad/s²]
    energy()                 dict with "kinetic", "strain", "gravity", "total", "work" [J]
    max_von_mises()          [Pa]; NaN where the fidelity has no stress (rigid)
    tip_deflection()         [m] the head's elastic displacement normal to the body axis (rigid: 0)
    root_strain()            [-] bending strain of a gauge pair at the rod root (rigid: 0)
    modal                    `body.modes.ModalProperties` (f1 [Hz], tip_compliance [m/(N m)])
    get_state(), set_state() a copy of everything the integrator needs; restoring it reproduces
                             the continuation bit for bit (`state_codec` serializes it)
    reset()                  back to (θ0, ω0) at t = 0
    rigid                    `rigid.RigidProperties` (mass [kg], inertia [kg m²], l_com [m], g) of
                             the model's mesh

A fidelity is registered here with its name, the code of the FMU's ``fidelity_active`` output,
the module that holds it and a one-line summary; nothing else in the package lists fidelities.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Callable

from .accuracy import Accuracy
from .params import PendulumParams

# Chosen from benchmarks/work_precision.py and flex_cost.py (the guide's benchmarks page): the
# cheapest setting with θ error ≤ 1e-4 rad on every scene is the reduced model where it is valid,
# which "auto" runs and hands over from; for "full" the scheme is chosen per internal step
# (`full.schemes.composition`).
DEFAULT_FIDELITY = "auto"
DEFAULT_DT_MAX = 0.04        # [s] largest internal step
DEFAULT_SCHEME = "auto"      # the full model's composition rule (`full.schemes.SCHEMES`)


@dataclass(frozen=True)
class Fidelity:
    """One registered fidelity.

    Attributes
    ----------
    name : str
        The value of the FMU's ``fidelity`` parameter.
    code : int
        The value of the FMU's ``fidelity_active`` output while this model computes.
    module : str
        The module that defines the model (imported by `load_all`).
    summary : str
        What the model computes, for the FMU's parameter description.
    build : callable
        ``build(params, theta0, omega0, options, **settings)`` returns the model.
    """
    name: str
    code: int
    module: str
    summary: str
    build: Callable


FIDELITIES: dict[str, Fidelity] = {}


def register(name: str, code: int, module: str, summary: str):
    """Decorator: register ``build(params, theta0, omega0, options, **settings)`` as `name`."""
    def deco(build):
        FIDELITIES[name] = Fidelity(name, code, module, summary, build)
        return build
    return deco


def active_codes() -> dict[str, int]:
    """{fidelity name: code of the ``fidelity_active`` output}."""
    return {f.name: f.code for f in FIDELITIES.values()}


def load_all() -> None:
    """Import every registered fidelity's module now (the FMU does when it is instantiated: a
    host may delete the extracted copy the package came from before a model is built)."""
    for f in FIDELITIES.values():
        importlib.import_module(f.module)


def make_model(fidelity: str, params: PendulumParams, theta0: float = 0.0,
               omega0: float = 0.0, options=None, accuracy: Accuracy | None = None,
               **settings):
    """Build the model of the given fidelity.

    Parameters
    ----------
    fidelity : str
        A registered name (`FIDELITIES`).
    params : PendulumParams
        The body.
    theta0, omega0 : float
        Initial rigid angle [rad] and rate [rad/s].
    options : full.options.SolverOptions or None
        The full model's settings (also used by auto's full model).
    accuracy : fmu_pendulum.accuracy.Accuracy, optional
        theta_tol [rad] and horizon [s] of the run (default: `accuracy.DEFAULT_THETA_TOL` over
        `accuracy.DEFAULT_HORIZON`); ``theta_tol=`` alone sets its first part.
    **settings
        The fidelity's own settings (auto: ``Mz_max`` [N m]).

    Raises
    ------
    ValueError
        An unknown name or a bad value.
    """
    try:
        entry = FIDELITIES[fidelity]
    except KeyError:
        raise ValueError(f"unknown fidelity {fidelity!r}, choose from {sorted(FIDELITIES)}") from None
    accuracy = accuracy or Accuracy()
    if "theta_tol" in settings:
        accuracy = Accuracy(settings.pop("theta_tol"), accuracy.horizon)
    return entry.build(params, theta0, omega0, options, accuracy=accuracy, **settings)


@register("rigid", 0, "fmu_pendulum.rigid", "rigid ODE with the mass properties of the mesh")
def _rigid(params, theta0, omega0, options, accuracy, elastic_rotation=None, mesh=None, **_):
    from .rigid import RigidFidelity
    return RigidFidelity(params, theta0, omega0, accuracy=accuracy,
                         elastic_rotation=elastic_rotation, mesh=mesh)


@register("reduced", 1, "fmu_pendulum.reduced.model", "floating frame + elastic modes")
def _reduced(params, theta0, omega0, options, accuracy, mesh=None, **_):
    from .reduced.model import ReducedPendulum
    return ReducedPendulum(params, theta0, omega0, mesh=mesh, accuracy=accuracy)


@register("full", 2, "fmu_pendulum.full.model", "nonlinear FEM")
def _full(params, theta0, omega0, options, accuracy, mesh=None, **_):
    from .full.model import FullPendulum
    return FullPendulum(params, theta0, omega0, options, mesh=mesh, accuracy=accuracy)


@register("auto", -1, "fmu_pendulum.auto.model",
          "the cheapest of the others accurate to theta_tol, handed over during the run")
def _auto(params, theta0, omega0, options, accuracy, Mz_max=0.0, **_):
    from .auto.model import AutoPendulum
    return AutoPendulum(params, theta0, omega0, options, accuracy=accuracy, Mz_max=Mz_max,
                        factory=make_model)
