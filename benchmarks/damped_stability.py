"""The compositions of the full model on a damped body: amplification over the mesh's spectrum.

    python -m benchmarks damped_stability

The linearized energy–momentum step on a stiffness-proportionally damped body decouples into
modes q̈ + 2ζω q̇ + ω² q = 0 with ζ = β ω / 2 (`fmu_pendulum.body.damping`), so on a step dt every
mode lies on the line ζ = c · (ω dt), c = β / (2 dt). For each composition this scans c and
Ω dt over 1e-3 ... 1e8 (every mode any mesh can have) with `fmu_pendulum.full.schemes
.amplification` and reports the largest c whose whole line stays stable, the amplification
found above it, and the damped scene bodies' c at the FMU's steps (the steps `schemes
.composition` gives them and the compositions it takes there). Writes
benchmarks/results/damped_stability.md.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import RESULTS, parse, result_header, seal, write_md  # noqa: E402

OUTPUTS = ("damped_stability.md",)
X = np.logspace(-3, 8, 6000)       # Ω dt: every mode a mesh can have (the highest tend to ∞)


def worst_on_line(gammas, c):
    """(largest amplification, its Ω dt) on the line ζ = c Ω dt."""
    from fmu_pendulum.full.schemes import amplification
    r = np.array([amplification(gammas, x, c * x) for x in X])
    i = int(np.argmax(r))
    return float(r[i]), float(X[i])


def scan(name):
    """The largest c below which the composition is stable on every mode (bisection between
    half the backward stage's pole |γ|/4 and the pole), and what is found past it."""
    from fmu_pendulum.stepping import COMPOSITIONS
    gammas = COMPOSITIONS[name]
    negative = [abs(g) for g in gammas if g < 0]
    if not negative:   # the midpoint rule: check a wide range of c instead
        worst = max(worst_on_line(gammas, c)[0] for c in np.logspace(-3, 3, 61))
        return {"scheme": name, "pole": math.inf, "stable_up_to": math.inf, "worst": worst,
                "past": None}
    pole = min(negative) / 4.0
    lo, hi = 0.5 * pole, pole
    assert worst_on_line(gammas, lo)[0] <= 1.0 + 1e-12
    for _ in range(25):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if worst_on_line(gammas, mid)[0] <= 1.0 + 1e-12 else (lo, mid)
    below = max(worst_on_line(gammas, c)[0] for c in np.linspace(1e-3, lo, 40))
    return {"scheme": name, "pole": pole, "stable_up_to": lo, "worst": below,
            "past": (1.01 * pole, *worst_on_line(gammas, 1.01 * pole))}


def scene_rows():
    """The damped scene bodies: β, and the composition `composition` takes at typical steps."""
    from fmu_pendulum import FullPendulum, PendulumParams
    from fmu_pendulum.full.schemes import DAMPED_BOUND, DAMPED_MARGIN, stable_on_damped_body
    from pendulum_lab.scenes import DAMPED_BODIES
    out = []
    for body, over in DAMPED_BODIES.items():
        m = FullPendulum(PendulumParams(**over, maxh=0.06))
        for dt in (0.01, 0.0017):
            c = m.beta / (2 * dt)
            ok = [s for s in ("suzuki4", "yoshida4", "em2") if stable_on_damped_body(s, m.beta, dt)]
            out.append((body, over.get("damping_ratio"), m.beta, dt, c, ", ".join(ok)))
    return out, DAMPED_BOUND, DAMPED_MARGIN


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parse(ap, argv)
    info = result_header("damped_stability")
    lines = ["# The compositions on a damped body", "",
             "Per composition: the backward stage's pole c = |γ|/4, the largest c = β/(2 dt) "
             "below which every mode (Ω dt from 1e-3 to 1e8 on the line ζ = c Ω dt) has "
             "amplification ≤ 1 + 1e-12 (bisection), the largest amplification found for c up "
             "to it, and the amplification just past the pole:", "",
             "| scheme | pole |γ|/4 | stable up to c | largest amplification below | at 1.01 × pole "
             "(Ω dt) |", "|---|---|---|---|---|"]
    for name in ("em2", "yoshida4", "suzuki4"):
        r = scan(name)
        past = f"{r['past'][1]:.4g} ({r['past'][2]:.3g})" if r["past"] else "—"
        lines.append(f"| {name} | {r['pole']:.4g} | {r['stable_up_to']:.4g} | "
                     f"{r['worst']:.12f} | {past} |")
    rows, bound, margin = scene_rows()
    lines += ["", f"The model uses a composition only where c ≤ {margin} × its bound "
              f"({', '.join(f'{k} {v:g}' for k, v in bound.items())}); the damped scene bodies "
              "(maxh 0.06):", "",
              "| body | ζ₁ | β [s] | dt [s] | c | stable compositions |", "|---|---|---|---|---|---|"]
    lines += [f"| {b} | {z} | {beta:.3g} | {dt} | {c:.3g} | {ok} |" for b, z, beta, dt, c, ok in rows]
    write_md(RESULTS / "damped_stability.md", seal(info), "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
