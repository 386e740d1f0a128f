"""Per-step cost of the reduced model at a 1 ms step, with baselines from the same run;
writes benchmarks/results/reduced_cost.csv.  Run: python benchmarks/reduced_cost.py

Wall per simulated second = 1000 × per-step time. Baselines: an empty Python method call (the
floor of any step loop), the rigid ODE step (DOP853) and the full FEM step (yoshida4, 20 steps).
Times are the minimum of 5 repeats (the machine is shared; the minimum is the least disturbed).
"""
import csv
import os
import platform
import time
import timeit

from fmu_pendulum import FEMPendulum, PendulumParams, RigidPendulum
from fmu_pendulum.reduced import ReducedPendulum

DT = 1e-3
OUT = os.path.join(os.path.dirname(__file__), "results", "reduced_cost.csv")


class _Empty:
    def step(self, Mz, dt):
        pass


def per_step(fn, n):
    return min(timeit.repeat(fn, number=n, repeat=5)) / n


def main():
    rows = []
    for gravity, theta0 in ((False, 0.0), (True, 1.0)):
        p = PendulumParams(gravity=gravity)
        red = ReducedPendulum(p, theta0=theta0)
        t_red = per_step(lambda: red.step(0.2, DT), 1000)
        rig = RigidPendulum(red.rigid, theta0)
        t_rig = per_step(lambda: rig.step(0.2, DT), 200)
        e = _Empty()
        t_empty = per_step(lambda: e.step(0.2, DT), 10000)
        full = FEMPendulum(p, theta0=theta0, mesh=red.mesh)
        t_full = per_step(lambda: full.step(0.2, DT), 20)
        rows.append(dict(gravity=gravity, n_elastic=red.m, dt=DT,
                         reduced_us=t_red * 1e6, reduced_s_per_sim_s=t_red / DT,
                         empty_call_us=t_empty * 1e6, rigid_dop853_us=t_rig * 1e6,
                         full_yoshida4_us=t_full * 1e6,
                         full_over_reduced=t_full / t_red, rigid_over_reduced=t_rig / t_red))
        print(rows[-1], flush=True)
    with open(OUT, "w", newline="") as fh:
        fh.write(f"# {platform.node()} {platform.machine()} python {platform.python_version()} "
                 f"{time.strftime('%Y-%m-%d %H:%M')} load {os.getloadavg()[0]:.2f} "
                 f"default mesh maxh=0.03, min of 5 repeats\n")
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in r.items()})


if __name__ == "__main__":
    main()
