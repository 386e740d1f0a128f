"""Per-step cost of the reduced model at a 1 ms step, with baselines from the same run.

Writes benchmarks/results/reduced_cost.csv.  Run: python benchmarks/reduced_cost.py

Wall per simulated second = 1000 × per-step time. Baselines: an empty Python method call (the
floor of any step loop), the rigid ODE step (DOP853) and the full FEM step (yoshida4, 20 steps).
Times are the minimum of 5 repeats (the machine is shared; the minimum is the least disturbed).
"""
import argparse
import sys
import timeit
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import RESULTS, parse, result_header, seal, write_csv  # noqa: E402
from fmu_pendulum import FullPendulum, PendulumParams, RigidPendulum  # noqa: E402
from fmu_pendulum.reduced.model import ReducedPendulum  # noqa: E402

DT = 1e-3
OUT = RESULTS / "reduced_cost.csv"
OUTPUTS = ("reduced_cost.csv",)


class _Empty:
    def step(self, Mz, dt):
        pass


def per_step(fn, n):
    return min(timeit.repeat(fn, number=n, repeat=5)) / n


def main(argv=None):
    parse(argparse.ArgumentParser(description=__doc__.splitlines()[0]), argv)
    info, rows = result_header("reduced_cost"), []
    for gravity, theta0 in ((False, 0.0), (True, 1.0)):
        p = PendulumParams(gravity=gravity)
        red = ReducedPendulum(p, theta0=theta0)
        t_red = per_step(lambda: red.step(0.2, DT), 1000)
        rig = RigidPendulum(red.rigid, theta0)
        t_rig = per_step(lambda: rig.step(0.2, DT), 200)
        e = _Empty()
        t_empty = per_step(lambda: e.step(0.2, DT), 10000)
        full = FullPendulum(p, theta0=theta0, mesh=red.mesh)
        t_full = per_step(lambda: full.step(0.2, DT), 20)
        rows.append(dict(gravity=gravity, n_elastic=red.m, dt=DT,
                         reduced_us=t_red * 1e6, reduced_s_per_sim_s=t_red / DT,
                         empty_call_us=t_empty * 1e6, rigid_dop853_us=t_rig * 1e6,
                         full_yoshida4_us=t_full * 1e6,
                         full_over_reduced=t_full / t_red, rigid_over_reduced=t_rig / t_red))
        print(rows[-1], flush=True)
    write_csv(OUT, rows, seal(dict(info, settings="default mesh maxh=0.03, min of 5 repeats")))


if __name__ == "__main__":
    main()
