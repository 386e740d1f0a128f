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
import zlib
from dataclasses import dataclass, field

import numpy as np

from .names import CONTROLLER_SETTINGS, NameTable, SpecError, parse_distribution, parse_values


@dataclass
class SweepSpec:
    """Everything a sweep runs.

    Parameters
    ----------
    names : NameTable
        The names that can be set.
    model : str
        `model_digest` of the FMU.
    t_end, dt : float
        Experiment duration and communication step [s].
    fixed : dict
        name -> value set for every run.
    grid : dict
        name -> list of values (full factorial, in the order given).
    samples : dict
        name -> (kind, p1, p2), drawn `n_samples` times with `seed`.
    n_samples : int
        Number of Monte Carlo samples.
    seed : int or None
        Seed of the draws.
    """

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
        """Sweep a name (``--sweep NAME=VALUES``).

        Parameters
        ----------
        name : str
            A known name, not yet swept or sampled.
        text : str
            Its values, as `parse_values` reads them.
        """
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
        """Sample a real-valued name (``--sample NAME=DIST``).

        Parameters
        ----------
        name, text : str
            As `add_grid`, with a distribution that `parse_distribution` reads for text.
        """
        self._check_new(name)
        if not self.names.numeric(name) or (self.names.kind(name) == "fmu"
                                            and self.names.fmu_vars[name].type != "Real"):
            raise SpecError(f"{name} cannot be sampled: only real-valued names can")
        self.samples[name] = parse_distribution(text)

    def set_fixed(self, name: str, raw):
        """Fix a name for every run (``--param NAME=VALUE``).

        Parameters
        ----------
        name : str
            A known name, not swept or sampled.
        raw : str or number
            Its value.
        """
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
        when --samples grows (resuming a larger study reuses the runs already made).

        Returns
        -------
        dict
            name -> ndarray, shape (n_samples,).
        """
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
        """Every name a row records.

        Returns
        -------
        list of str
            In a stable order: controller, fidelity, fixed, swept, sampled.
        """
        names = ["controller", "fidelity"]
        for group in (self.fixed, self.grid, self.samples):
            names += [n for n in group if n not in names]
        return names

    def runs(self) -> list[dict]:
        """All run configurations: the grid's full factorial (× the samples if any).

        Returns
        -------
        list of dict
            The configurations (see the module doc), each with its key.
        """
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
    """The key of a run: a hash of what determines its result.

    Parameters
    ----------
    cfg : dict
        The configuration.

    Returns
    -------
    str
        16 hex digits of the sha256 of the canonical JSON of controller, fmu_params, settings,
        t_end, dt and model (floats as repr, which round-trips them exactly).
    """
    core = {k: cfg[k] for k in ("controller", "fmu_params", "settings", "t_end", "dt", "model")}
    text = json.dumps(core, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
