"""Named test scenes shared by the tests, the benchmarks and the demo command.

A scene fixes the physics switches, the initial state, the torque signal (zero-order held at the
step start) and the horizon. `run_scene` runs any model that has `step(Mz, dt)`, `theta` and
`omega` and returns the trajectory on the step grid, starting with the initial state.
"""
from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class Scene:
    name: str
    gravity: bool
    theta0: float
    omega0: float
    torque: Callable[[float], float]
    t_end: float
    follower: bool = True


SCENES = {
    "torque": Scene("torque", False, 0.0, 0.0, lambda t: 0.2, 1.0),
    "torque_gravity": Scene("torque_gravity", True, 0.0, 0.0, lambda t: 0.2, 1.0),
    "swing": Scene("swing", True, 1.0, 0.0, lambda t: 0.0, 1.0),
    "sine_gravity": Scene("sine_gravity", True, 0.0, 0.0,
                          lambda t: 0.3 * math.sin(2 * math.pi * t), 2.0),  # swings to ±1 rad
}


def run_scene(model, scene: Scene, dt: float, t_end: float | None = None):
    """(t, θ, ω) arrays on the grid k·dt, k = 0..n, with n = round(t_end/dt)."""
    t_end = scene.t_end if t_end is None else t_end
    n = int(round(t_end / dt))
    t = np.arange(n + 1) * dt
    th = np.empty(n + 1)
    om = np.empty(n + 1)
    th[0], om[0] = model.theta, model.omega
    for k in range(n):
        model.step(scene.torque(t[k]), dt)
        th[k + 1], om[k + 1] = model.theta, model.omega
    return t, th, om


def rigid_reference(props, scene: Scene, t):
    from fmu_pendulum.rigid import simulate
    return simulate(props, scene.theta0, scene.omega0, scene.torque, t)


def main(argv=None):
    from fmu_pendulum.full.model import FullPendulum
    from fmu_pendulum.params import PendulumParams

    ap = argparse.ArgumentParser(description="Run one scene with the full FEM model and "
                                 "compare θ with the rigid-body ODE.")
    ap.add_argument("--scene", choices=sorted(SCENES), default="torque_gravity")
    ap.add_argument("--dt", type=float, default=0.005, help="time step [s]")
    ap.add_argument("--maxh", type=float, default=0.03, help="mesh size [m]")
    ap.add_argument("--t-end", type=float, default=None, help="horizon [s]")
    a = ap.parse_args(argv)
    sc = SCENES[a.scene]
    m = FullPendulum(PendulumParams(gravity=sc.gravity, follower=sc.follower, maxh=a.maxh),
                    theta0=sc.theta0, omega0=sc.omega0)
    t0 = time.perf_counter()
    t, th, om = run_scene(m, sc, a.dt, a.t_end)
    wall = time.perf_counter() - t0
    thr, omr = rigid_reference(m.rigid, sc, t)
    print(f"scene {sc.name}: dt={a.dt} maxh={a.maxh} dofs={m.ndof}")
    print(f"{'t [s]':>8} {'theta FEM':>12} {'theta rigid':>12} {'diff':>10}")
    for k in np.linspace(0, len(t) - 1, 11).astype(int):
        print(f"{t[k]:8.3f} {th[k]:12.6f} {thr[k]:12.6f} {th[k] - thr[k]:10.2e}")
    print(f"max |theta - theta_rigid| = {np.max(np.abs(th - thr)):.3e} rad, "
          f"max |omega - omega_rigid| = {np.max(np.abs(om - omr)):.3e} rad/s")
    print(f"wall {wall:.2f} s for {t[-1]:.2f} s simulated; {m.stats}")


if __name__ == "__main__":
    main()
