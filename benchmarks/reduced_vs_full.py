"""Reduced model against the converged full FEM on the default mesh.

Writes benchmarks/results/reduced_vs_full.csv.

Per scene: the full model (suzuki4) at dt 0.005 and 0.0025 (their difference is its own time
error), the reduced model at dt 0.005 and 0.001, the rigid ODE on the 0.005 grid; the torque is
held on the 0.005 grid for every run so that all see the same input. Then the
first natural frequency (modes vs resolved full free vibration after a torque step) and the
mean hinge-to-head twist under the held torque.  Run: python benchmarks/reduced_vs_full.py
"""
import argparse
import dataclasses
import math
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import RESULTS, parse, result_header, seal, write_csv  # noqa: E402
from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions  # noqa: E402
from fmu_pendulum.reduced.model import ReducedPendulum  # noqa: E402
from pendulum_lab.scenes import BASIC, rigid_reference, run_scene  # noqa: E402
from pendulum_lab.twist import body_frame, frequency, head_rotation_vector  # noqa: E402

MAXH = float(os.environ.get("MAXH", 0.03))
H = 0.005  # torque hold interval [s]
OUT = RESULTS / "reduced_vs_full.csv"
OUTPUTS = ("reduced_vs_full.csv",)


def main(argv=None):
    parse(argparse.ArgumentParser(description=__doc__.splitlines()[0]), argv)
    info, rows = result_header("reduced_vs_full"), []
    for name, sc0 in BASIC.items():
        sc = dataclasses.replace(sc0, torque=lambda t, f=sc0.torque: f(H * math.floor(t / H + 1e-9)))
        p = PendulumParams(maxh=MAXH, **sc.params)
        th_full = {}
        for dt in (0.0025, 0.005):
            f = FullPendulum(p, sc.theta0, sc.omega0, SolverOptions(scheme="suzuki4"))
            t, th_full[dt], _ = run_scene(f, sc, dt)
        mesh, rigid = f.mesh, f.rigid
        th_rig, _ = rigid_reference(rigid, sc, t)
        ref = th_full[0.005]
        full_conv = np.max(np.abs(th_full[0.0025][::2] - ref))
        for dt in (0.005, 0.001):
            r = ReducedPendulum(p, sc.theta0, sc.omega0, mesh=mesh)
            tr, thr, _ = run_scene(r, sc, dt)
            thr = thr[:: int(round(0.005 / dt))]
            rows.append(dict(
                scene=name, maxh=MAXH, dt_reduced=dt, full_dt=0.005,
                full_time_error=full_conv,
                max_red_minus_full=np.max(np.abs(thr - ref)),
                max_full_minus_rigid=np.max(np.abs(ref - th_rig)),
                max_red_minus_rigid=np.max(np.abs(thr - th_rig))))
            print(rows[-1], flush=True)
    # first frequency and twist under a torque step, resolved in time
    p = PendulumParams(maxh=MAXH, gravity=False)
    red = ReducedPendulum(p)
    full = FullPendulum(p, options=SolverOptions(scheme="em2"), mesh=red.mesh)
    h, X = head_rotation_vector(red), red.ops.X
    N, dt = 300, 2e-5
    a, b = np.empty(N), np.empty(N)
    for k in range(N):
        full.step(0.2, dt)
        red.step(0.2, dt)
        a[k] = h @ body_frame(X, full.get_state().u[: X.size], full.theta)
        b[k] = h @ red.elastic_displacement()
    t = dt * np.arange(1, N + 1)
    q_static = 0.2 * red._tq / red.modes.omega2
    extra = dict(f1_modes_Hz=red.modes.frequencies[0], f1_full_Hz=frequency(t, a),
                 f1_reduced_Hz=frequency(t, b), twist_mean_full=a.mean(),
                 twist_mean_reduced=b.mean(),
                 twist_static_reduced=h @ (red.modes.Phi @ q_static))
    print(extra)
    write_csv(OUT, rows, seal(dict(info, settings="full = FullPendulum suzuki4, reduced n_modes=4",
                                   **{k: f"{v:.6g}" for k, v in extra.items()})))


if __name__ == "__main__":
    main()
