"""Model fidelities behind the FMU: one registry, one protocol, one state codec.

`make_model(fidelity, params, theta0, omega0, options)` returns an object with the protocol the
FMU slave relies on (and nothing else):

    advance(Mz, H, dt_max)   Mz [N m] held over H [s], split into ⌈H/dt_max⌉ equal internal steps
                             landing on t + H; atomic: raises ValueError (bad input) or
                             NewtonFailure/RuntimeError (unsolvable) with the state unchanged
    t, theta, omega, alpha   [s], [rad] (unwrapped), [rad/s], [rad/s²]
    energy()                 dict with "kinetic", "strain", "gravity", "total", "work" [J]
    max_von_mises()          [Pa]; NaN where the fidelity has no stress (rigid)
    get_state(), set_state() a copy of everything the integrator needs; restoring it reproduces
                             the continuation bit for bit
    reset()                  back to (θ0, ω0) at t = 0
    rigid                    `RigidProperties` (mass [kg], inertia [kg m²], l_com [m], g) of the
                             model's mesh

Fidelities: "full" is `FEMPendulum` itself (nonlinear FEM); "reduced" is `ReducedPendulum`
(floating frame + a few elastic shapes on the same mesh, `fmu_pendulum.reduced`; its step failure
`ReducedStepFailure` is a `NewtonFailure`); "rigid" is `RigidFidelity`, the rigid ODE with the
mass properties of the same mesh. A new fidelity registers a factory with `@register("name")`.

States travel through the FMI serialization as JSON (`encode_state`/`decode_state`): dataclasses
defined in this package, numpy arrays as base64 of their raw bytes (bit-exact), floats by repr.
"""
from __future__ import annotations

import base64
import dataclasses
import importlib
import math
from typing import Callable

import numpy as np

from .params import PendulumParams

# Chosen from benchmarks/work_precision.py (README, "Benchmarks"): the cheapest FEM setting with
# θ error ≤ 1e-4 rad on every scene is the reduced model (1.3e-7 rad from the converged full
# FEM, 77× cheaper than the tutorial's scheme). For fidelity "full" the cheapest such setting on
# the default mesh is suzuki4 with internal steps of 0.04 s (6.6e-5 rad); when a shorter
# communication step forces shorter internal steps, yoshida4 is the cheaper one ("auto").
DEFAULT_FIDELITY = "reduced"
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
               omega0: float = 0.0, options=None):
    """Build the model of the given fidelity; ValueError for an unknown name or bad values."""
    try:
        factory = FIDELITIES[fidelity]
    except KeyError:
        raise ValueError(f"unknown fidelity {fidelity!r}, choose from {sorted(FIDELITIES)}") from None
    return factory(params, theta0, omega0, options)


@register("full")
def _full(params, theta0, omega0, options):
    from .fem import FEMPendulum
    return FEMPendulum(params, theta0, omega0, options)


@register("reduced")
def _reduced(params, theta0, omega0, options):
    from .reduced import ReducedPendulum
    return ReducedPendulum(params, theta0, omega0)


# ---------------------------------------------------------------------- rigid
@dataclasses.dataclass
class RigidState:
    t: float          # [s]
    theta: float      # [rad]
    omega: float      # [rad/s]
    Mz_last: float    # torque of the last step [N m]
    work: float       # work of the drive torque since t = 0 [J]

    def copy(self) -> "RigidState":
        return dataclasses.replace(self)


class RigidFidelity:
    """`RigidPendulum` behind the fidelity protocol: I·θ'' = Mz − m g ℓ sin θ.

    m, I, ℓ are integrated over the same mesh the full model would use, so "rigid" and "full"
    differ only by the elastic correction. There is no stress: `max_von_mises()` is NaN.
    """

    def __init__(self, params: PendulumParams, theta0: float = 0.0, omega0: float = 0.0):
        from .geometry import make_mesh
        from .rigid import RigidPendulum, RigidProperties
        self.p = params.validate()
        for name, val in (("theta0", theta0), ("omega0", omega0)):
            if not math.isfinite(float(val)):
                raise ValueError(f"{name} must be finite, got {val!r}")
        self.rigid = RigidProperties.from_mesh(make_mesh(self.p), self.p)
        self._ode = RigidPendulum(self.rigid, theta0, omega0)
        self.reset()

    def reset(self):
        self._ode.reset()
        self._Mz_last = 0.0
        self._work = 0.0

    @property
    def t(self) -> float:
        return self._ode.t

    @property
    def theta(self) -> float:
        return self._ode.theta

    @property
    def omega(self) -> float:
        return self._ode.omega

    @property
    def alpha(self) -> float:
        return float(self.rigid.alpha(self.theta, self._Mz_last))

    def energy(self) -> dict:
        kin = 0.5 * self.rigid.inertia * self.omega ** 2
        total = float(self.rigid.energy(self.theta, self.omega))
        return {"kinetic": kin, "strain": 0.0, "gravity": total - kin, "total": total,
                "work": self._work}

    def max_von_mises(self) -> float:
        return math.nan

    def get_state(self) -> RigidState:
        t, th, om = self._ode.get_state()
        return RigidState(t, th, om, self._Mz_last, self._work)

    def set_state(self, s: RigidState):
        self._ode.set_state((s.t, s.theta, s.omega))
        self._Mz_last, self._work = s.Mz_last, s.work

    def advance(self, Mz: float, H: float, dt_max: float):
        Mz, H, dt_max = float(Mz), float(H), float(dt_max)
        if not math.isfinite(Mz):
            raise ValueError(f"torque Mz must be finite, got {Mz!r}")
        if not (math.isfinite(H) and H > 0):
            raise ValueError(f"step must be finite and > 0, got {H!r}")
        if not (math.isfinite(dt_max) and dt_max > 0):
            raise ValueError(f"dt_max must be finite and > 0, got {dt_max!r}")
        start = self.get_state()
        n = max(1, math.ceil(H / dt_max - 1e-9))  # same splitting rule as FEMPendulum.advance
        try:
            for _ in range(n):
                th = self._ode.theta
                self._ode.step(Mz, H / n)
                self._work += Mz * (self._ode.theta - th)  # constant torque: W = Mz Δθ
        except BaseException:
            self.set_state(start)
            raise
        self._Mz_last = Mz
        self._ode.t = start.t + H


@register("rigid")
def _rigid(params, theta0, omega0, options):
    return RigidFidelity(params, theta0, omega0)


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
