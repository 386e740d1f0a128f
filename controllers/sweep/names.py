"""The names a sweep can set, sweep or sample, their types and the command-line syntax of their
values: FMU parameters of the modelDescription and the controller settings
(`CONTROLLER_SETTINGS`); see `controllers.sweep.grid` for what they mean in a run."""
from __future__ import annotations

import hashlib
import math
import re
import zipfile
from dataclasses import dataclass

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
    """Split a command-line assignment.

    Parameters
    ----------
    text : str
        'NAME=rest'.

    Returns
    -------
    tuple of str
        (NAME, rest), stripped; SpecError without '=' or with an empty side.
    """
    if "=" not in text:
        raise SpecError(f"expected NAME=VALUES, got {text!r}")
    name, rest = text.split("=", 1)
    name, rest = name.strip(), rest.strip()
    if not name or not rest:
        raise SpecError(f"expected NAME=VALUES, got {text!r}")
    return name, rest


def parse_values(text: str) -> list[str] | tuple[float, float, int]:
    """Parse the values of a ``--sweep``.

    Parameters
    ----------
    text : str
        'a,b,c' (a list) or 'lo:hi:n' (n evenly spaced points from lo to hi inclusive; n >= 1,
        n = 1 needs lo == hi).

    Returns
    -------
    list of str or tuple
        ['a', 'b', 'c'] (raw strings), or (lo, hi, n) as (float, float, int).
    """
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
    """Parse the distribution of a ``--sample``.

    Parameters
    ----------
    text : str
        'normal(mu,sigma)', 'uniform(a,b)' or 'lognormal(mu,sigma)' (of ln x).

    Returns
    -------
    tuple
        (kind, p1, p2) as (str, float, float).
    """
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
    """Which names exist and how their values convert: FMU parameters and the controller
    settings (`CONTROLLER_SETTINGS`).

    Parameters
    ----------
    fmu_vars : dict
        name -> fmpy ScalarVariable of the modelDescription's parameters (causality parameter).
    """

    fmu_vars: dict

    def kind(self, name: str) -> str:
        """What a name is.

        Parameters
        ----------
        name : str
            A controller setting or an FMU parameter (else SpecError listing both).

        Returns
        -------
        str
            "setting" or "fmu".
        """
        if name in CONTROLLER_SETTINGS:
            return "setting"
        if name in self.fmu_vars:
            return "fmu"
        raise SpecError(f"unknown name {name!r}; controller settings: "
                        f"{', '.join(CONTROLLER_SETTINGS)}; FMU parameters: "
                        f"{', '.join(sorted(self.fmu_vars))}")

    def numeric(self, name: str) -> bool:
        """Whether a name takes numbers (and so a lo:hi:n range).

        Parameters
        ----------
        name : str
            A known name.

        Returns
        -------
        bool
        """
        if self.kind(name) == "setting":
            return CONTROLLER_SETTINGS[name][0] is float
        return self.fmu_vars[name].type in ("Real", "Integer")

    def convert(self, name: str, raw):
        """A value as the run uses it.

        Parameters
        ----------
        name : str
            A known name.
        raw : str or number
            From the command line, or a number.

        Returns
        -------
        object
            In the setting's or the FMU variable's type; SpecError if it is not admissible.
        """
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
    """The names of an FMU's parameters and the controller settings.

    Parameters
    ----------
    fmu_path : str or path
        The FMU whose modelDescription lists the parameters.

    Returns
    -------
    NameTable
    """
    from fmpy import read_model_description

    md = read_model_description(str(fmu_path))
    return NameTable({v.name: v for v in md.modelVariables if v.causality == "parameter"})


def model_digest(fmu_path) -> str:
    """Digest of an FMU's contents without what changes on every build (the modelDescription's
    guid and generation time, zip timestamps): the same sources give the same digest.

    Parameters
    ----------
    fmu_path : str or path
        The .fmu file.

    Returns
    -------
    str
        sha256, hex.
    """
    h = hashlib.sha256()
    with zipfile.ZipFile(fmu_path) as z:
        for name in sorted(z.namelist()):
            data = z.read(name)
            if name == "modelDescription.xml":
                data = re.sub(rb'(guid|generationDateAndTime)="[^"]*"', rb'\1=""', data)
            h.update(name.encode() + b"\0" + len(data).to_bytes(8, "little") + data)
    return h.hexdigest()
