"""Write the golden outputs of tests/test_fmu_reference.py, one set per fidelity:

    <fidelity>_in.csv        the input torque Mz(t) (a repeated time is a step)
    <fidelity>_settings.json start values, stop time, H, and the tolerance of every column with
                             its justification
    <fidelity>_ref.csv       time, theta, omega, alpha, energy[, sigma_vm_max], one row per H

    python tests/resources/make_references.py --reason "why"        [--fidelity X ...] [--force]
    python tests/resources/make_references.py --sensitivity          [--fidelity X ...]

It builds the FMU with build_fmu.py (as the test session does) and runs it through the same
driver as the test (tests/drivers/reference.py: fmpy.simulate_fmu in a fresh process). Writing
is a deliberate act: existing references are only replaced with --force, and every run prints
what changed (max |new − old| per column, settings that differ). --reason is written into the
header line of the CSVs with the date and the versions; say it in the commit too.

--sensitivity writes nothing; it measures what the tolerances are made of: the same run twice
(bit-identical?), θ0 moved by 1e-15 rad, the torque by 1 ulp (relative 2^-52), and the run on
other OpenBLAS kernels (OPENBLAS_CORETYPE, which every x86_64 CPU can execute: what another CPU
changes). Rerun it after changing the numerics (Newton, mesh) and update TOLERANCES if the
numbers moved; `--tolerances-only` then rewrites the tolerance block of the settings files
without touching the references.
"""
from __future__ import annotations

import argparse
import datetime
import json
import math
import platform
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # tests/: fmu_helpers
sys.path.insert(0, str(HERE.parent / "drivers"))  # reference.read_table (pure csv, no FMU)

from fmu_helpers import FIDELITIES, build_fmu, run_driver  # noqa: E402
from reference import read_table  # noqa: E402

H = 0.01
STOP_TIME = 1.0
OUTPUTS = {"full": ("theta", "omega", "alpha", "energy", "sigma_vm_max"),
           "reduced": ("theta", "omega", "alpha", "energy", "sigma_vm_max"),
           "rigid": ("theta", "omega", "alpha", "energy"),  # a rigid body has no stress (NaN)
           # auto: which model computed each step too (a hand-over moved is a changed run)
           "auto": ("theta", "omega", "alpha", "energy", "sigma_vm_max", "fidelity_active")}
# coarse mesh: the full run costs ~2–3 s; the default dt_max 0.04 gives one internal step per
# H = 0.01, i.e. scheme "auto" runs Yoshida's composition
START_VALUES = {f: {"fidelity": f, "maxh": 0.06, "dt_max": 0.04, "scheme": "auto",
                    "gravity": True, "theta0": 0.5, "omega0": -0.3} for f in FIDELITIES}

# Tolerances per column: |y − ref| ≤ atol. Each is the larger of 100× the round-off sensitivity
# (θ0 + 1e-15 rad, Mz × (1 + 2^-52); reruns are bit-identical) and 50× the largest change the
# other OpenBLAS kernels make, both measured by `--sensitivity`, rounded up; still far below the
# effect of a 1e-3 change of a physics constant (E, ρ, g through the FMU parameters, measured the
# same way, quoted per column). Measured 2026-12-15 (round-off) and 2026-12-17 (kernels), with
# the versions in the header. The kernel probe exists because 100× round-off alone did not cover
# another CPU: the reduced model's energy written on the reference machine came out 7.6e-13 J
# off on an AMD EPYC (AVX2), above the 4e-13 J it then allowed; its modal basis (ARPACK) carries
# the BLAS kernel's rounding into every output. The kernel spread (1.8e-13 J there) x 50 covers
# that difference 12x; the full and rigid tolerances already did (2.3e-10 of 1e-8 J on full).
_WHY = ("max of 100x the round-off sensitivity {s} (θ0 + 1e-15 rad, Mz x (1 + 2^-52); reruns "
        "bit-identical) and 50x the spread over OpenBLAS kernels {k}; a 1e-3 change of "
        "E / rho / g moves it by {e} / {r} / {g}")


def _tol(atol, s, k, e, r, g):
    return {"atol": atol, "justification": _WHY.format(s=s, k=k, e=e, r=r, g=g)}


TIME_TOL = {"atol": 1e-12, "justification": "fmpy's communication points start + n·H"}
TOLERANCES: dict[str, dict[str, dict]] = {
    "full": {  # sensitivity set by the Newton tolerance (energy, stress: the elastic state)
        "time": TIME_TOL,
        "theta": _tol(3e-12, "2.12e-14 rad", "2.0e-14", "1.0e-9", "7.2e-4", "2.2e-3"),
        "omega": _tol(2e-11, "1.15e-13 rad/s", "1.4e-13", "1.3e-8", "4.7e-3", "1.6e-2"),
        "alpha": _tol(6e-11, "5.33e-13 rad/s2", "7.3e-13", "3.0e-8", "3.9e-2", "1.1e-1"),
        "energy": _tol(2e-8, "1.38e-10 J", "1.9e-10", "4.5e-8", "2.1e-3", "1.9e-3"),
        "sigma_vm_max": _tol(25.0, "0.201 Pa (of 3.6e6)", "0.28", "1.7e3", "2.0e3", "1.9e3"),
    },
    # sigma_vm_max carries the undamped modal vibration: phase-sensitive; measured on the step
    # in shared eigenbases (reduced/bases.py)
    "reduced": {
        "time": TIME_TOL,
        "theta": _tol(4e-13, "3.9e-15 rad", "2.6e-15", "4.6e-8", "7.2e-4", "2.2e-3"),
        "omega": _tol(3e-12, "2.5e-14 rad/s", "1.7e-14", "2.3e-6", "4.7e-3", "1.6e-2"),
        "alpha": _tol(2e-11, "1.0e-13 rad/s2", "3.1e-13", "1.3e-4", "3.9e-2", "1.1e-1"),
        "energy": _tol(2e-11, "7.8e-15 J", "2.7e-13", "5.0e-5", "2.1e-3", "1.9e-3"),
        "sigma_vm_max": _tol(6.0, "4.8e-3 Pa (of 1.2e7)", "0.11", "3.3e6", "4.0e6", "1.4e3"),
    },
    "rigid": {  # E does not enter the rigid ODE: only rho and g can be caught
        "time": TIME_TOL,
        "theta": _tol(1e-13, "1.0e-15 rad", "5.6e-16", "0 (no elasticity)", "7.2e-4", "2.2e-3"),
        "omega": _tol(7e-13, "6.2e-15 rad/s", "3.4e-15", "0 (no elasticity)", "4.7e-3",
                      "1.6e-2"),
        "alpha": _tol(4e-12, "3.9e-14 rad/s2", "2.1e-14", "0 (no elasticity)", "3.9e-2",
                      "1.1e-1"),
        "energy": _tol(2e-13, "1.3e-15 J", "8.9e-16", "0 (no elasticity)", "2.1e-3", "1.9e-3"),
    },
    "auto": {  # the default; this input stays in the reduced model's range: the reduced numbers
        # bit for bit, its own round-off and kernel probe all the same
        "time": TIME_TOL,
        "theta": _tol(3e-13, "2.3e-15 rad", "4.6e-15", "2.9e-8", "7.2e-4", "2.2e-3"),
        "omega": _tol(2e-12, "1.5e-14 rad/s", "2.8e-14", "2.3e-6", "4.7e-3", "1.6e-2"),
        "alpha": _tol(2e-11, "5.7e-14 rad/s2", "3.3e-13", "1.3e-4", "3.9e-2", "1.1e-1"),
        "energy": _tol(2e-11, "5.1e-15 J", "2.8e-13", "4.2e-5", "2.1e-3", "1.9e-3"),
        "sigma_vm_max": _tol(6.0, "4.8e-3 Pa (of 1.2e7)", "0.11", "1.3e7", "8.7e6", "2.4e3"),
        "fidelity_active": {"atol": 0, "justification": "the model computing each step (1 "
                            "reduced throughout; reruns, theta0 + 1e-15 rad, Mz x (1 + 2^-52) and "
                            "the OpenBLAS kernels change nothing): a hand-over at another step "
                            "is another run"},
    },
}
# OpenBLAS kernels the --sensitivity probe runs on (any x86_64 CPU can execute them)
BLAS_KERNELS = ("Sandybridge", "Nehalem", "Prescott")


def input_rows():
    """0.5 N m to 0.2 s, −1 N m to 0.4 s, 0 to 0.5 s, then 0.8 sin(4π(t − 0.5)) N m to 1 s,
    sampled on the H grid (fmpy holds the value at each communication point over the step; every
    step time is a grid point, so fmpy inserts no extra communication points)."""
    rows = [(0.0, 0.5), (0.2, 0.5), (0.2, -1.0), (0.4, -1.0), (0.4, 0.0), (0.5, 0.0)]
    for k in range(1, 51):
        t = round(0.5 + k * H, 12)
        rows.append((t, 0.8 * math.sin(4 * math.pi * (t - 0.5))))
    return rows


def versions() -> str:
    import fmpy
    import ngsolve
    import numpy
    import pythonfmu
    import scipy
    return (f"python {platform.python_version()}, ngsolve {ngsolve.__version__}, numpy "
            f"{numpy.__version__}, scipy {scipy.__version__}, fmpy {fmpy.__version__}, "
            f"pythonfmu {pythonfmu.__version__}, {platform.machine()}")


def write_csv(path: Path, header: str, columns: dict[str, list[float]]):
    names = list(columns)
    lines = [f"# {header}", ",".join(names)]
    lines += [",".join(repr(float(columns[n][i])) for n in names)
              for i in range(len(columns[names[0]]))]
    path.write_text("\n".join(lines) + "\n")


def run(fmu: str, fidelity: str, input_csv: Path, start_values: dict | None = None,
        blas_kernel: str | None = None) -> dict:
    env = None if blas_kernel is None else {"OPENBLAS_CORETYPE": blas_kernel}
    return run_driver(fmu, "reference.simulate", timeout=300, input_csv=str(input_csv),
                      start_values=start_values or START_VALUES[fidelity], stop_time=STOP_TIME,
                      H=H, outputs=list(OUTPUTS[fidelity]), env=env)


def max_diff(a: dict, b: dict) -> dict:
    out = {}
    for name in a:
        x, y = a[name], b.get(name)
        if y is None or len(x) != len(y):
            out[name] = "shape differs"
            continue
        d = [abs(p - q) for p, q in zip(x, y) if not (math.isnan(p) and math.isnan(q))]
        out[name] = max(d) if d else 0.0
    return out


def sensitivity(fmu: str, fidelity: str, tmp: Path):
    rows = input_rows()
    path = tmp / f"{fidelity}_in.csv"
    write_csv(path, "sensitivity", {"time": [t for t, _ in rows], "Mz": [m for _, m in rows]})
    base = run(fmu, fidelity, path)
    again = run(fmu, fidelity, path)
    sv = dict(START_VALUES[fidelity], theta0=START_VALUES[fidelity]["theta0"] + 1e-15)
    theta0 = run(fmu, fidelity, path, sv)
    ulp = tmp / f"{fidelity}_in_ulp.csv"
    write_csv(ulp, "sensitivity", {"time": [t for t, _ in rows],
                                   "Mz": [m * (1 + 2.0 ** -52) for _, m in rows]})
    torque = run(fmu, fidelity, ulp)
    kernels = [(f"OpenBLAS {k}", run(fmu, fidelity, path, blas_kernel=k)) for k in BLAS_KERNELS]
    print(f"{fidelity}: max |Δ| per column")
    for label, other in [("rerun", again), ("theta0 + 1e-15 rad", theta0),
                         ("Mz × (1 + 2^-52)", torque)] + kernels:
        d = max_diff(base, other)
        print(f"  {label:20s} " + "  ".join(f"{k} {v:.2e}" for k, v in d.items() if k != "time"))
    print("  max |ref| per column " + "  ".join(
        f"{k} {max(abs(v) for v in base[k] if not math.isnan(v)):.3e}" for k in base
        if k != "time" and not all(math.isnan(v) for v in base[k])))


def write_reference(fmu: str, fidelity: str, reason: str, force: bool) -> bool:
    paths = {k: HERE / f"{fidelity}_{k}" for k in ("in.csv", "settings.json", "ref.csv")}
    exists = [p.name for p in paths.values() if p.exists()]
    header = (f"written {datetime.date.today().isoformat()} by tests/resources/make_references.py"
              f" ({versions()}); reason: {reason}")
    rows = input_rows()
    with tempfile.TemporaryDirectory() as tmp:
        new_in = Path(tmp) / paths["in.csv"].name
        write_csv(new_in, header, {"time": [t for t, _ in rows], "Mz": [m for _, m in rows]})
        ref = run(fmu, fidelity, new_in)
        settings = {"start_values": START_VALUES[fidelity], "stop_time": STOP_TIME, "H": H,
                    "outputs": list(OUTPUTS[fidelity]),
                    "tolerance": TOLERANCES[fidelity]}
        # what changed against the references in the repository
        if paths["ref.csv"].exists():
            old = read_table(paths["ref.csv"])
            print(f"{fidelity}: max |new − old| per column: " + ", ".join(
                f"{k} {v if isinstance(v, str) else format(v, '.3e')}"
                for k, v in max_diff(ref, old).items()))
        else:
            print(f"{fidelity}: new reference ({len(ref['time'])} rows)")
        if paths["settings.json"].exists():
            old_settings = json.loads(paths["settings.json"].read_text())
            for key in sorted((set(settings) | set(old_settings)) - {"comment"}):
                if settings.get(key) != old_settings.get(key):
                    print(f"  settings.{key}: {old_settings.get(key)!r} -> {settings.get(key)!r}")
        if paths["in.csv"].exists() and read_table(paths["in.csv"]) != read_table(new_in):
            print("  the input signal changed")
        if exists and not force:
            print(f"  not written: {', '.join(exists)} exist (use --force to replace them)")
            return False
        paths["in.csv"].write_text(new_in.read_text())
    write_csv(paths["ref.csv"], header, ref)
    paths["settings.json"].write_text(json.dumps(
        {"comment": header, **settings}, indent=2, ensure_ascii=False) + "\n")
    print(f"  wrote {', '.join(p.name for p in paths.values())}")
    return True


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fidelity", action="append", choices=FIDELITIES,
                    help="only this fidelity (repeatable); default all")
    ap.add_argument("--force", action="store_true", help="replace existing references")
    ap.add_argument("--reason", help="why the references are (re)written; goes in the header")
    ap.add_argument("--sensitivity", action="store_true",
                    help="measure repeatability and round-off sensitivity; write nothing")
    ap.add_argument("--tolerances-only", action="store_true",
                    help="rewrite only the tolerance block of the settings files from TOLERANCES")
    args = ap.parse_args(argv)
    if args.tolerances_only:
        for fidelity in args.fidelity or FIDELITIES:
            path = HERE / f"{fidelity}_settings.json"
            settings = json.loads(path.read_text())
            settings["tolerance"] = TOLERANCES[fidelity]
            path.write_text(json.dumps(settings, indent=2, ensure_ascii=False) + "\n")
            print(f"  rewrote the tolerances of {path.name}")
        return 0
    if not args.sensitivity and not args.reason:
        ap.error("--reason is required when writing references")
    with tempfile.TemporaryDirectory(prefix="make_refs_") as tmp:
        fmu = build_fmu(tmp)
        refused = []
        for fidelity in args.fidelity or FIDELITIES:
            if args.sensitivity:
                sensitivity(fmu, fidelity, Path(tmp))
            elif not write_reference(fmu, fidelity, args.reason, args.force):
                refused.append(fidelity)
    return 1 if refused else 0


if __name__ == "__main__":
    sys.exit(main())
