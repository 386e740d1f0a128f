"""The flexible-body scenes of issue 10, for the benchmarks.

FLEX_SCENES: name -> (parameter overrides of PendulumParams, θ0 [rad], torque(t) [N m], t_end [s]).
Released from θ0 = π/2 under gravity with zero torque, or, for the `_torque` variants, from rest
(θ0 = 0) under a ±2 N m square wave at 1 Hz with gravity on. All run at a communication step of
H = 0.01 s (`H` below), the torque held over each step (zero-order hold at the step start).
"""
from __future__ import annotations

import math

H = 0.01  # communication step [s]


def square_wave(t: float) -> float:
    """+2 N m for the first half of each 1 s period, −2 N m for the second half [N m]."""
    return 2.0 if math.fmod(t, 1.0) < 0.5 - 1e-12 else -2.0


def zero(t: float) -> float:
    return 0.0


_BASE = {
    "soft": ({"E": 1e8}, 1.0),
    "very_soft": ({"E": 1e7}, 2.0),
    "slender": ({"r_rod": 0.004}, 1.0),
    "slender_2mm": ({"r_rod": 0.002}, 1.0),
}

FLEX_SCENES = {}
for _name, (_over, _t_end) in _BASE.items():
    FLEX_SCENES[_name] = (dict(_over, gravity=True), math.pi / 2, zero, _t_end)
    FLEX_SCENES[_name + "_torque"] = (dict(_over, gravity=True), 0.0, square_wave, _t_end)
