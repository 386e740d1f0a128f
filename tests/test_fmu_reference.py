"""Golden outputs (as Reference-FMUs / fmi-cross-check do): the built FMU reproduces, per
fidelity, the trajectory stored in tests/resources/<fidelity>_ref.csv.

Each reference is produced by tests/resources/make_references.py from <fidelity>_in.csv (steps
of 0.5, −1 and 0 N m, then a 2 Hz sine; gravity on, θ0 0.5 rad, ω0 −0.3 rad/s, maxh 0.06, 1 s,
H 0.01) through the same driver (drivers/reference.py: fmpy.simulate_fmu in a fresh process).
Every column must agree within the atol in <fidelity>_settings.json: the larger of 100× the
round-off sensitivity and 50× the spread over OpenBLAS kernels, both measured by
`make_references.py --sensitivity` (θ0 + 1e-15 rad, Mz × (1 + 2^-52), OPENBLAS_CORETYPE;
reruns are bit-identical), e.g. θ 3e-12 rad for full (sensitivity 2.1e-14), 2e-13 reduced,
1e-13 rigid, 3e-13 auto (the default: this input stays in the reduced model's range, so auto
gives the reduced numbers bit for bit; its fidelity_active column, exact, pins that). The kernel spread is what another CPU changes: the reduced energy written on the
reference machine is 7.6e-13 J off on an AMD EPYC, within its 9e-12 J. A 1e-3 change of ρ or
g moves θ by 7e-4 and 2e-3 rad; a 1e-3 change of E moves the full model's θ by 1.0e-9 rad (330×
its tolerance) and its energy by 4.5e-8 J (2.2×), the reduced model's θ by 4.6e-8 rad; the
rigid ODE has no E.

A failure here means the numbers changed. If the change is intended (a new Newton rule, mesh,
scheme), regenerate deliberately and say why in the commit:
    python tests/resources/make_references.py --fidelity full --force --reason "..."
"""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from fmu_helpers import FIDELITIES

RESOURCES = Path(__file__).resolve().parent / "resources"


def read_table(path):
    lines = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    names = lines[0].split(",")
    data = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])
    return {n: data[:, i] for i, n in enumerate(names)}


def _settings(fidelity):
    return json.loads((RESOURCES / f"{fidelity}_settings.json").read_text())


@pytest.mark.fmu_check("reference.simulate", timeout=300,
                       input_csv=lambda f: str(RESOURCES / f"{f}_in.csv"),
                       start_values=lambda f: _settings(f)["start_values"],
                       stop_time=lambda f: _settings(f)["stop_time"],
                       H=lambda f: _settings(f)["H"], outputs=lambda f: _settings(f)["outputs"])
@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_fmu_reproduces_the_reference_trajectory(fmu_check, fidelity):
    settings = _settings(fidelity)
    ref = read_table(RESOURCES / f"{fidelity}_ref.csv")
    assert settings["start_values"]["fidelity"] == fidelity
    n = round(settings["stop_time"] / settings["H"]) + 1
    assert len(ref["time"]) == n  # one row per communication step
    assert set(settings["tolerance"]) == {"time", *settings["outputs"]} == set(ref)
    out = fmu_check
    assert len(out["time"]) == n, "fmpy inserted or dropped communication points"
    failures = []
    for name, tol in settings["tolerance"].items():
        y, r = np.asarray(out[name], dtype=float), ref[name]
        assert np.all(np.isfinite(r)), name
        err = np.abs(y - r)
        worst = int(np.nanargmax(err)) if np.any(np.isfinite(err)) else 0
        print(f"{fidelity} {name}: max |Δ| {err.max():.3e} at t = {ref['time'][worst]:.2f}"
              f" (atol {tol['atol']:g})")
        if not (np.all(np.isfinite(y)) and err.max() <= tol["atol"]):
            failures.append(f"{name}: max |FMU − ref| {err.max():.3e} > atol {tol['atol']:g} "
                            f"at t = {ref['time'][worst]:.2f} ({tol['justification']})")
    assert not failures, f"{fidelity} differs from its golden output:\n" + "\n".join(failures)


def test_reference_inputs_exercise_steps_and_a_sine():
    """The stored input has torque steps on the H grid (a repeated time) and a smooth part, and
    is the same for every fidelity, so the three references are comparable."""
    inputs = [read_table(RESOURCES / f"{f}_in.csv") for f in FIDELITIES]
    for d in inputs[1:]:
        np.testing.assert_array_equal(d["Mz"], inputs[0]["Mz"])
    t, mz = inputs[0]["time"], inputs[0]["Mz"]
    steps = t[1:][np.diff(t) == 0]
    assert len(steps) >= 2 and np.allclose(steps / 0.01, np.round(steps / 0.01), atol=1e-9)
    assert len(np.unique(np.round(mz, 12))) > 10
    assert math.isclose(t[-1], 1.0)
