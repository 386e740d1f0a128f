"""What a sweep runs: parsing of `--sweep` / `--sample`, the list of run configurations, their keys.

A *run* is one closed-loop experiment (one controller against the FMU, plus its rigid-ODE
reference). Its configuration is a plain JSON-able dict

    {"controller": "pid", "fmu_params": {"fidelity": "reduced", "E": 2.1e11, ...},
     "settings": {"gain_scale": 1.0, "u_max": None, "sat_factor": 3.0, "setpoint": 1.5707...},
     "t_end": 5.0, "dt": 0.01, "model": "<digest of the FMU's contents>",
     "values": {name: value of every set, swept or sampled name}, "sample": i or None,
     "seed": S or None}

and its key is a hash of everything that changes the result (not of `values`, which only
repeats what is already in it), so re-running the same command finds the runs it already did.

Names that can be set, swept or sampled:
* any FMU parameter of the modelDescription (E [Pa], rho [kg/m3], r_head [m], maxh [m],
  fidelity, dt_max [s], ...), converted to the FMU variable's type;
* the controller settings in CONTROLLER_SETTINGS: `controller` (pid or lqr), `gain_scale` (all
  gains of the default design multiplied by it, 1 = the design), `u_max` (torque saturation
  [N m]; overrides `sat_factor`), `sat_factor` (saturation as a multiple of m g ℓ, default 3),
  `setpoint` (θ_ref [rad]).
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
import zipfile
import zlib
from dataclasses import dataclass, field

import numpy as np

CONTROLLERS = ("pid", "lqr")
# name -> (type, default, check, description); u_max None means sat_factor · m g ℓ
CONTROLLER_SETTINGS = {
    "controller": (str, "pid", lambda v: v in CONTROLLERS, "pid or lqr"),
    "gain_scale": (float, 1.0, lambda v: math.isfinite(v) and v > 0,
                   "factor on every gain of the default design, > 0"),
    "u_max": (float, None, lambda v: math.isfinite(v) and v > 0, "torque saturation [N m], > 0"),
    "sat_factor": (float, 3.0, lambda v: math.isfinite(v) and v > 0,
                   "saturation as a multiple of m g l, > 0 (default 3)"),
    "setpoint": (float, math.pi / 2, math.isfinite, "theta_ref [rad]"),
}
DISTRIBUTIONS = {"normal": 2, "uniform": 2, "lognormal": 2}
_RANGE = re.compile(r"^\s*([^:]+):([^:]+):([^:]+)\s*$")
_DIST = re.compile(r"^\s*([a-z]+)\s*\(\s*([^,()]+)\s*,\s*([^,()]+)\s*\)\s*$")


class SpecError(ValueError):
    """A sweep/sample specification that cannot be run (reported as a command-line error)."""


# -- command-line syntax -----------------------------------------------------------------------
def split_assignment(text: str) -> tuple[str, str]:
    """'NAME=rest' -> (NAME, rest); SpecError without '='."""
    if "=" not in text:
        raise SpecError(f"expected NAME=VALUES, got {text!r}")
    name, rest = text.split("=", 1)
    name, rest = name.strip(), rest.strip()
    if not name or not rest:
        raise SpecError(f"expected NAME=VALUES, got {text!r}")
    return name, rest


def parse_values(text: str) -> list[str] | tuple[float, float, int]:
    """'a,b,c' -> ['a', 'b', 'c'] (raw strings); 'lo:hi:n' -> (lo, hi, n), n evenly spaced points
    from lo to hi inclusive (n >= 1; n = 1 needs lo == hi)."""
    m = _RANGE.match(text)
    if m:
        try:
            lo, hi, n = float(m[1]), float(m[2]), float(m[3])
        except ValueError:
            raise SpecError(f"range must be lo:hi:n with numbers, got {text!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi)) or n != int(n) or n < 1:
            raise SpecError(f"range lo:hi:n needs finite lo, hi and an integer n >= 1, "
                            f"got {text!r}")
        if n == 1 and lo != hi:
            raise SpecError(f"range {text!r} has one point but lo != hi")
        return lo, hi, int(n)
    if ":" in text:
        raise SpecError(f"range must be lo:hi:n, got {text!r}")
    values = [v.strip() for v in text.split(",")]
    if any(not v for v in values):
        raise SpecError(f"empty value in list {text!r}")
    return values


def parse_distribution(text: str) -> tuple[str, float, float]:
    """'normal(mu,sigma)', 'uniform(a,b)' or 'lognormal(mu,sigma)' (of ln x) -> (kind, p1, p2)."""
    m = _DIST.match(text)
    if not m or m[1] not in DISTRIBUTIONS:
        raise SpecError(f"expected normal(mu,sigma), uniform(a,b) or lognormal(mu,sigma), "
                        f"got {text!r}")
    try:
        p1, p2 = float(m[2]), float(m[3])
    except ValueError:
        raise SpecError(f"distribution parameters must be numbers, got {text!r}") from None
    if not (math.isfinite(p1) and math.isfinite(p2)):
        raise SpecError(f"distribution parameters must be finite, got {text!r}")
    if m[1] in ("normal", "lognormal") and p2 < 0:
        raise SpecError(f"sigma must be >= 0, got {text!r}")
    if m[1] == "uniform" and not p1 <= p2:
        raise SpecError(f"uniform(a,b) needs a <= b, got {text!r}")
    return m[1], p1, p2


# -- names and types ---------------------------------------------------------------------------
@dataclass
class NameTable:
    """Which names exist and how their values convert: FMU parameters (fmpy variables of the
    modelDescription, causality parameter) and the controller settings."""

    fmu_vars: dict  # name -> fmpy ScalarVariable

    def kind(self, name: str) -> str:
        if name in CONTROLLER_SETTINGS:
            return "setting"
        if name in self.fmu_vars:
            return "fmu"
        raise SpecError(f"unknown name {name!r}; controller settings: "
                        f"{', '.join(CONTROLLER_SETTINGS)}; FMU parameters: "
                        f"{', '.join(sorted(self.fmu_vars))}")

    def numeric(self, name: str) -> bool:
        if self.kind(name) == "setting":
            return CONTROLLER_SETTINGS[name][0] is float
        return self.fmu_vars[name].type in ("Real", "Integer")

    def convert(self, name: str, raw):
        """raw (string from the command line or number) as the value the run uses."""
        if self.kind(name) == "setting":
            typ, _, ok, desc = CONTROLLER_SETTINGS[name]
            try:
                value = typ(raw)
            except (TypeError, ValueError):
                raise SpecError(f"{name} must be {desc}, got {raw!r}") from None
            if not ok(value):
                raise SpecError(f"{name} must be {desc}, got {raw!r}")
            return value
        from ..cosim.fmi import convert_value

        try:
            return convert_value(self.fmu_vars[name], raw)
        except (TypeError, ValueError) as exc:
            raise SpecError(f"FMU parameter {name} ({self.fmu_vars[name].type}): {exc}") from None


def fmu_name_table(fmu_path) -> NameTable:
    from fmpy import read_model_description

    md = read_model_description(str(fmu_path))
    return NameTable({v.name: v for v in md.modelVariables if v.causality == "parameter"})


def model_digest(fmu_path) -> str:
    """sha256 of the FMU's contents without what changes on every build (the modelDescription's
    guid and generation time, zip timestamps): the same sources give the same digest."""
    h = hashlib.sha256()
    with zipfile.ZipFile(fmu_path) as z:
        for name in sorted(z.namelist()):
            data = z.read(name)
            if name == "modelDescription.xml":
                data = re.sub(rb'(guid|generationDateAndTime)="[^"]*"', rb'\1=""', data)
            h.update(name.encode() + b"\0" + len(data).to_bytes(8, "little") + data)
    return h.hexdigest()


# -- the sweep ---------------------------------------------------------------------------------
@dataclass
class SweepSpec:
    """Everything a sweep runs. `fixed`: name -> value set for every run; `grid`: name -> list of
    values (full factorial, in the order given); `samples`: name -> (kind, p1, p2) drawn
    `n_samples` times with `seed`. t_end: experiment duration [s]; dt: communication step [s]."""

    names: NameTable
    model: str
    t_end: float = 5.0
    dt: float = 0.01
    fixed: dict = field(default_factory=dict)
    grid: dict = field(default_factory=dict)
    samples: dict = field(default_factory=dict)
    n_samples: int = 0
    seed: int | None = None

    def add_grid(self, name: str, text: str):
        self._check_new(name)
        parsed = parse_values(text)
        if isinstance(parsed, tuple):
            if not self.names.numeric(name):
                raise SpecError(f"{name} is not numeric: give a list a,b,c instead of lo:hi:n")
            lo, hi, n = parsed
            raw = [float(v) for v in np.linspace(lo, hi, n)]
        else:
            raw = parsed
        values = [self.names.convert(name, v) for v in raw]
        if len(set(map(repr, values))) != len(values):
            raise SpecError(f"--sweep {name} has repeated values {values}")
        self.grid[name] = values

    def add_sample(self, name: str, text: str):
        self._check_new(name)
        if not self.names.numeric(name) or (self.names.kind(name) == "fmu"
                                            and self.names.fmu_vars[name].type != "Real"):
            raise SpecError(f"{name} cannot be sampled: only real-valued names can")
        self.samples[name] = parse_distribution(text)

    def set_fixed(self, name: str, raw):
        self.names.kind(name)
        if name in self.grid or name in self.samples:
            raise SpecError(f"{name} is swept or sampled and cannot also be fixed")
        self.fixed[name] = self.names.convert(name, raw)

    def _check_new(self, name: str):
        self.names.kind(name)
        if name in self.grid or name in self.samples:
            raise SpecError(f"{name} is given twice (--sweep/--sample)")
        self.fixed.pop(name, None)  # a sweep of a name overrides a fixed value of it

    def draws(self) -> dict[str, np.ndarray]:
        """The Monte Carlo values: per name its own stream default_rng([seed, crc32(name)]), so
        a name's draws do not depend on the other names, and the first N draws stay the same
        when --samples grows (resuming a larger study reuses the runs already made)."""
        out = {}
        for name, (kind, p1, p2) in self.samples.items():
            rng = np.random.default_rng([int(self.seed), zlib.crc32(name.encode())])
            if kind == "normal":
                out[name] = rng.normal(p1, p2, self.n_samples)
            elif kind == "lognormal":
                out[name] = rng.lognormal(p1, p2, self.n_samples)
            else:
                out[name] = rng.uniform(p1, p2, self.n_samples)
        return out

    def value_names(self) -> list[str]:
        """Every name a row records, in a stable order: controller, fidelity, fixed, swept,
        sampled."""
        names = ["controller", "fidelity"]
        for group in (self.fixed, self.grid, self.samples):
            names += [n for n in group if n not in names]
        return names

    def runs(self) -> list[dict]:
        """All run configurations: the grid's full factorial (× the samples if any)."""
        if self.samples and (self.n_samples < 1 or self.seed is None):
            raise SpecError("--sample needs --samples N >= 1 and --seed S")
        if self.n_samples and not self.samples:
            raise SpecError("--samples given without any --sample NAME=DIST")
        draws = self.draws()
        grid_names = list(self.grid)
        out = []
        for combo in itertools.product(*(self.grid[n] for n in grid_names)):
            point = dict(zip(grid_names, combo))
            for i in (range(self.n_samples) if self.samples else [None]):
                values = dict(self.fixed)
                values.update(point)
                if i is not None:
                    values.update({n: float(draws[n][i]) for n in self.samples})
                out.append(self._config(values, i))
        return out

    def _config(self, values: dict, sample: int | None) -> dict:
        settings = {n: spec[1] for n, spec in CONTROLLER_SETTINGS.items() if n != "controller"}
        fmu = {}
        for name, value in values.items():
            if name == "controller":
                continue
            (settings if self.names.kind(name) == "setting" else fmu)[name] = value
        fmu.setdefault("fidelity", self.names.convert("fidelity", "reduced"))
        cfg = {"controller": values.get("controller", CONTROLLER_SETTINGS["controller"][1]),
               "fmu_params": dict(sorted(fmu.items())), "settings": settings,
               "t_end": float(self.t_end), "dt": float(self.dt), "model": self.model}
        cfg["key"] = config_key(cfg)
        recorded = {n: values.get(n) for n in self.value_names()}
        recorded["controller"], recorded["fidelity"] = cfg["controller"], fmu["fidelity"]
        cfg.update(values=recorded, sample=sample,
                   seed=None if sample is None else int(self.seed))
        return cfg


def config_key(cfg: dict) -> str:
    """16 hex digits of the sha256 of the canonical JSON of what determines a run's result
    (floats as repr, which round-trips them exactly)."""
    core = {k: cfg[k] for k in ("controller", "fmu_params", "settings", "t_end", "dt", "model")}
    text = json.dumps(core, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
