"""Model fidelities behind the FMU: one registry, one protocol, one state codec.

`make_model(fidelity, params, theta0, omega0, options)` returns an object with the protocol the
FMU slave relies on (and nothing else):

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
    modal                    `modes.ModalProperties` (f1 [Hz], tip_compliance [m/(N m)])
    get_state(), set_state() a copy of everything the integrator needs; restoring it reproduces
                             the continuation bit for bit
    reset()                  back to (θ0, ω0) at t = 0
    rigid                    `RigidProperties` (mass [kg], inertia [kg m²], l_com [m], g) of the
                             model's mesh

Fidelities: "full" is `FullPendulum` (nonlinear FEM, `fmu_pendulum.fem`); "reduced" is
`ReducedPendulum` (floating frame + a few elastic shapes on the same mesh, `fmu_pendulum.reduced`);
"rigid" is `RigidFidelity` (`fmu_pendulum.rigid`), the rigid ODE with the mass properties of the
same mesh; "auto" (`fmu_pendulum.auto`) runs the cheapest of them that is accurate enough and
hands over during the run. All three share `stepping.SteppedModel`. A new fidelity registers a factory with
`@register("name")`.

States travel through the FMI serialization as JSON (`encode_state`/`decode_state`): dataclasses
defined in this package, numpy arrays as base64 of their raw bytes (bit-exact), floats by repr.
"""
from __future__ import annotations

import base64
import dataclasses
import importlib
from typing import Callable

import numpy as np

from .params import PendulumParams

# Chosen from benchmarks/work_precision.py (figures in the README, "Benchmarks"): the cheapest
# setting with θ error ≤ 1e-4 rad on every scene is the reduced model, which "auto" runs where it
# is valid and hands over to the full model where it is not (auto.py); for fidelity "full" the
# cheapest such setting on the default mesh is suzuki4 with internal steps of 0.04 s, and when a
# shorter communication step forces shorter internal steps yoshida4 is the cheaper one ("auto").
DEFAULT_FIDELITY = "auto"
DEFAULT_DT_MAX = 0.04        # [s] largest internal step
DEFAULT_SCHEME = "auto"      # suzuki4 for internal steps > 0.015 s, yoshida4 below (fem.py)

FIDELITIES: dict[str, Callable] = {}


def register(name: str):
    """Decorator: register factory(params, theta0, omega0, options) -> model under `name`."""
    def deco(factory):
        FIDELITIES[name] = factory
        return factory
    return deco


def make_model(fidelity: str, params: PendulumParams, theta0: float = 0.0,
               omega0: float = 0.0, options=None, **settings):
    """Build the model of the given fidelity; ValueError for an unknown name or bad values.
    `settings` are the fidelity's own (auto: theta_tol [rad], Mz_max [N m])."""
    try:
        factory = FIDELITIES[fidelity]
    except KeyError:
        raise ValueError(f"unknown fidelity {fidelity!r}, choose from {sorted(FIDELITIES)}") from None
    return factory(params, theta0, omega0, options, **settings)


@register("full")
def _full(params, theta0, omega0, options, **_):
    from .fem import FullPendulum
    return FullPendulum(params, theta0, omega0, options)


@register("reduced")
def _reduced(params, theta0, omega0, options, **_):
    from .reduced import ReducedPendulum
    return ReducedPendulum(params, theta0, omega0)


@register("rigid")
def _rigid(params, theta0, omega0, options, **_):
    from .rigid import RigidFidelity
    return RigidFidelity(params, theta0, omega0)


@register("auto")
def _auto(params, theta0, omega0, options, theta_tol=1e-4, Mz_max=0.0, **_):
    from .auto import AutoPendulum
    return AutoPendulum(params, theta0, omega0, options, theta_tol=theta_tol, Mz_max=Mz_max)


# ---------------------------------------------------------------------- state codec
def encode_state(obj):
    """JSON-able form of a model state (nested dataclasses, arrays, tuples, numbers)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        cls = type(obj)
        return {"__dataclass__": f"{cls.__module__}:{cls.__qualname__}",
                "fields": {f.name: encode_state(getattr(obj, f.name))
                           for f in dataclasses.fields(obj)}}
    if isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        return {"__ndarray__": base64.b64encode(a.tobytes()).decode("ascii"),
                "dtype": a.dtype.str, "shape": list(a.shape)}
    if isinstance(obj, tuple):
        return {"__tuple__": [encode_state(v) for v in obj]}
    if isinstance(obj, list):
        return [encode_state(v) for v in obj]
    if isinstance(obj, dict):
        return {str(k): encode_state(v) for k, v in obj.items()}
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    raise TypeError(f"cannot serialize state component of type {type(obj).__name__}")


def decode_state(data):
    """Inverse of `encode_state`; only dataclasses of this package are reconstructed."""
    if isinstance(data, list):
        return [decode_state(v) for v in data]
    if not isinstance(data, dict):
        return data
    if "__ndarray__" in data:
        raw = base64.b64decode(data["__ndarray__"])
        return np.frombuffer(raw, dtype=np.dtype(data["dtype"])).reshape(data["shape"]).copy()
    if "__tuple__" in data:
        return tuple(decode_state(v) for v in data["__tuple__"])
    if "__dataclass__" in data:
        module, _, qualname = data["__dataclass__"].partition(":")
        if module.split(".")[0] != __name__.split(".")[0]:
            raise ValueError(f"state type {data['__dataclass__']!r} is not part of this package")
        cls = importlib.import_module(module)
        for part in qualname.split("."):
            cls = getattr(cls, part)
        if not dataclasses.is_dataclass(cls):
            raise ValueError(f"state type {data['__dataclass__']!r} is not a dataclass")
        return cls(**{k: decode_state(v) for k, v in data["fields"].items()})
    return {k: decode_state(v) for k, v in data.items()}
