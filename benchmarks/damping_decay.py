"""The first mode's free vibration in the full and the reduced model at 1, 5 and 20 % damping.

    python -m benchmarks damping_decay

The soft body (E = 1e8 Pa) on its default mesh, gravity off, released from its first mode
(0.2 mm at the largest dof, the linear regime) at rest, communication steps of 0.0025 s for five
periods; the damping ratio is read from the logarithmic decrement of the tip deflection's peaks
(parabola-interpolated) against ζ₁, and the energy balance E + D − W against m g₀ ℓ. The same
measurement is tests/test_damping.py's on the coarse mesh. Writes
benchmarks/results/damping_decay.md.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from common import RESULTS, parse, result_header, seal, write_md  # noqa: E402

OUTPUTS = ("damping_decay.md",)
RATIOS = (0.01, 0.05, 0.2)


def main(argv=None):
    from fmu_pendulum import FullPendulum, PendulumParams
    from fmu_pendulum.reduced.model import ReducedPendulum
    from test_damping import H, decay_ratio

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parse(ap, argv)
    info = result_header("damping_decay", body="E = 1e8, gravity off, default mesh", H=H)
    rows = ["| model | ζ₁ | measured ζ | relative error | max abs(E + D − W − E₀) / m g₀ ℓ | "
            "wall [s] | Newton iterations per stage |", "|---|---|---|---|---|---|---|"]
    for kind in ("full", "reduced"):
        for zeta in RATIOS:
            p = PendulumParams(E=1e8, gravity=False, damping_ratio=zeta)
            t0 = time.perf_counter()
            m = FullPendulum(p) if kind == "full" else ReducedPendulum(p)
            measured, balance = decay_ratio(m)
            wall = time.perf_counter() - t0
            st = getattr(m, "stats", {})
            per_stage = (f"{st['newton_iterations'] / max(st['stages'], 1):.2f}"
                         if "stages" in st else "—")
            rows.append(f"| {kind} | {zeta} | {measured:.5f} | {measured / zeta - 1:+.2%} | "
                        f"{balance:.2e} | {wall:.1f} | {per_stage} |")
            print(rows[-1], flush=True)
    body = "\n".join(["# The first mode's free vibration, damped", "",
                      "Soft body (E = 1e8 Pa, default mesh), gravity off, released from its first "
                      "mode at 0.2 mm, H = 0.0025 s, five periods, at the full model's defaults "
                      "(its damped-transient rule chooses the internal steps and the composition; "
                      "full/transient.py).", ""] + rows)
    write_md(RESULTS / "damping_decay.md", seal(info), body)


if __name__ == "__main__":
    main()
