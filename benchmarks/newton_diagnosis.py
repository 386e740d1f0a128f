"""Why the full model's Newton needs 7–18 iterations per stage on the flexible bodies under torque.

Issue 10 asks for ≤ 3 iterations per stage on every flexible scene; the torque-driven soft and
slender bodies need 7–18 (benchmarks/results/flex_cost.md). This benchmark measures, on the
first `--t-end` seconds of each torque scene (full model, defaults, H = 0.01):

* `default`: the quasi-Newton as shipped (co-rotated reference tangent, Anderson mixing);
* `refresh`: the same with the tangent rebuilt at the start of every stage at the body's
  current co-rotated deformation (what a "current geometric stiffness" tangent can do at best
  when it is refreshed once per stage);
* `newton`: full Newton from the second iteration on (the exact, non-symmetric tangent at every
  iterate: what a tangent that follows the iterate can do);
* `dt/4`: the default solver with internal steps of 0.0025 s;

with iterations per stage, rejected steps, wall time, and the cost of one quasi-Newton iteration
against one full-Newton iteration at the first stage. It also reports the elastic energy (strain
plus the kinetic energy beyond the rigid proxy's L²/2I) the torque's square wave has put into
the body, as a fraction of m g ℓ: undamped, it rings on for the rest of the run.

    python benchmarks/newton_diagnosis.py [--t-end 0.1] [--scenes soft_torque ...]

Writes benchmarks/results/newton_diagnosis.md.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import RESULTS, parse, result_header, seal, write_md  # noqa: E402
from fmu_pendulum.body.corotation import rotate_by  # noqa: E402
from fmu_pendulum import FullPendulum, SolverOptions  # noqa: E402
from fmu_pendulum.params import G_EARTH, PendulumParams  # noqa: E402
from pendulum_lab.scenes import FLEXIBLE, H  # noqa: E402

OUTPUTS = ("newton_diagnosis.md",)
DEFAULT_SCENES = ("steel_torque", "soft_torque", "slender_torque", "slender_2mm_torque")
VARIANTS = ("default", "refresh", "newton", "dt/4")


class _StageRefresh(FullPendulum):
    """The tangent rebuilt at the current co-rotated deformation before every stage."""

    def _solve_step(self, Mz, dt):
        st = self._state
        st.u_tan = rotate_by(self._X + st.u[: self.nV], -st.theta) - self._X
        super()._solve_step(Mz, dt)


def elastic_energy(m: FullPendulum) -> float:
    """Strain energy plus the kinetic energy beyond the rigid proxy's L²/2I [J]."""
    e = m.energy()
    xc = m._X + m._state.u[: m.nV]
    inertia = float(xc @ (m._M @ xc))
    return e["strain"] + e["kinetic"] - m.angular_momentum() ** 2 / (2 * inertia)


def run(scene: str, variant: str, t_end: float) -> dict:
    sc = FLEXIBLE[scene]
    cls = _StageRefresh if variant == "refresh" else FullPendulum
    opt = SolverOptions(full_after=2) if variant == "newton" else SolverOptions()
    dt_max = 0.0025 if variant == "dt/4" else 0.04
    m = cls(PendulumParams(**sc.params), theta0=sc.theta0, options=opt)
    law = sc.law(m.rigid)
    scale = m.rigid.mass * G_EARTH * m.rigid.l_com
    peak = 0.0
    t0 = time.perf_counter()
    for k in range(int(round(t_end / H))):
        t = k * H
        m.advance(law(m.theta, m.omega, t), H, dt_max)
        peak = max(peak, elastic_energy(m) / scale)
    wall = time.perf_counter() - t0
    s = m.stats
    return {"scene": scene, "variant": variant, "dofs": m.ndof, "wall_per_s": wall / t_end,
            "it_per_stage": s["newton_iterations"] / s["stages"], "rejections": s["rejections"],
            "factorizations": s["factorizations"], "elastic_peak": peak, "theta": m.theta}


def iteration_costs(scene: str) -> tuple[float, float]:
    """Wall time of one quasi-Newton iteration (residual, solve, update) and of one full-Newton
    update (assembly + UMFPACK) at the first stage of the scene [s]."""
    sc = FLEXIBLE[scene]
    m = FullPendulum(PendulumParams(**sc.params), theta0=sc.theta0)
    dt, Mz = 0.0135, 2.0
    st = m._state
    m._u_old[:] = st.u
    m._p0.Set(Mz / m.ops.D)
    m._u_tan = m._zero_tan
    m._predict(st, Mz, dt)
    m.elastic.begin_step(m._u_old[: m.nV])
    c, f = 2 / dt ** 2, m._constant_loads(Mz)
    Mv = m._M @ m._u_old[: m.nV]
    m._quasi_newton_update(st, dt, 1.0)  # factorize once, outside the timing

    def qn():
        m._residual(c, Mv, f, True)
        du, sigma, _ = m._quasi_newton_update(st, dt, 1.0)
        m._apply_update(m._u.copy(), du, sigma)

    def newton():
        m._residual(c, Mv, f, True)
        m._full_newton_update(c)

    out = []
    for fn, n in ((qn, 40), (newton, 5)):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        out.append((time.perf_counter() - t0) / n)
    return out[0], out[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--t-end", type=float, default=0.1)
    ap.add_argument("--scenes", nargs="+", default=list(DEFAULT_SCENES))
    args = parse(ap, argv)
    info, rows = result_header("newton_diagnosis"), []
    for scene in args.scenes:
        for variant in VARIANTS:
            r = run(scene, variant, args.t_end)
            rows.append(r)
            print(f"{scene:20s} {variant:8s} {r['it_per_stage']:6.2f} it/stage "
                  f"{r['rejections']:3d} rejections {r['wall_per_s']:7.2f} s/s "
                  f"elastic peak {r['elastic_peak']:.2e} m g l", flush=True)
    costs = {s: iteration_costs(s) for s in args.scenes}
    header = seal(dict(info, settings=f"first {args.t_end} s of each scene, full model, H 0.01, "
                                      "scheme auto, one thread"))
    lines = [
        "# Newton diagnosis: iterations per stage on the torque-driven scenes",
        "",
        f"`{header['command']}` on {header['cpu']} ({header['cores']} cores); first "
        f"{args.t_end} s of each scene, full model, H 0.01, scheme auto, one thread.",
        "",
        "| scene | dofs | variant | it / stage | rejected steps | factorizations | wall s / s |"
        " elastic energy peak / m g l |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['scene']} | {r['dofs']:,} | {r['variant']} | {r['it_per_stage']:.2f} |"
                     f" {r['rejections']} | {r['factorizations']} | {r['wall_per_s']:.2f} |"
                     f" {r['elastic_peak']:.2e} |")
    lines += ["", "| scene | one quasi-Newton iteration [ms] | one full-Newton update [ms] | ratio |",
              "|---|---|---|---|"]
    for s, (q, n) in costs.items():
        lines.append(f"| {s} | {1e3 * q:.2f} | {1e3 * n:.1f} | {n / q:.0f} |")
    write_md(RESULTS / "newton_diagnosis.md", header, "\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    sys.exit(main())
