"""Scenes of the closed-loop experiment (`python -m controllers.experiment --scene NAME`).

A scene fixes the FMU parameters, the move (set point, duration) and the controller budget
(saturation, LQR design settling time) and which controllers run. Command-line options override
any of them (`--param NAME=VALUE` for FMU parameters, `--setpoint`, `--duration`, `--u-max`,
`--controller`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

# outputs recorded per step in flexible scenes (controllers.master.run_closed_loop `record`)
FLEX_RECORD = ("tip_deflection", "root_strain")


@dataclass(frozen=True)
class Scene:
    name: str
    description: str
    fmu_params: dict = field(default_factory=dict)  # FMU parameters on top of the CLI defaults
    setpoint: float = math.pi / 2   # θ_ref [rad]
    duration: float = 5.0           # [s]
    h: float = 0.01                 # communication step = controller sample time [s]
    controllers: tuple = ("pid", "lqr")
    u_max: float | None = None      # torque saturation [N m]; None: 3 m g ℓ
    settle_time: float = 2.0        # LQR design settling time [s] (Bryson sizes, controllers.lqr)
    flexible: bool = False          # tip outputs, tip metrics, FMU replay, the flexible plot


SCENES = {
    "steel": Scene(
        "steel", "today's default experiment: steel, gravity, 0 -> pi/2 in 5 s, PID and LQR"),
    "soft": Scene(
        "soft",
        "flexible link: E = 1e8 Pa (f1 = 20.7 Hz), gravity off (a horizontal arm), 0 -> 0.2 rad "
        "in 3 s, saturation 1 N m, LQR designed to settle in 0.5 s (rigid closed-loop poles "
        "17 rad/s = 2.7 Hz, the mode within a decade), sampled at 400 Hz (step 0.0025 s: the "
        "first four modes, up to 172 Hz, below Nyquist); rigid LQR against the flexible LQR; "
        "maxh 0.06",
        fmu_params={"E": 1e8, "gravity": False, "maxh": 0.06},
        setpoint=0.2, duration=3.0, h=0.0025, controllers=("lqr", "flex"), u_max=1.0,
        settle_time=0.5, flexible=True),
}
DEFAULT_SCENE = "steel"
