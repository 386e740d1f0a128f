"""The flexible-body scenes of issue 10 (and the steel default beside them), for tests and benchmarks.

SCENES: name -> (PendulumParams overrides, θ0 [rad], torque, t_end [s]), all with gravity and a
communication step H, the torque held over each step:
* `<body>`: released from θ0 = π/2 with zero torque;
* `<body>_torque`: from rest under a ±2 N m square wave at 1 Hz;
* `<body>_hold`: a closed-loop hold at π/2 from π/2 at rest (`hold_law`: gravity feed-forward
  + PD), the load a controller puts on a flexible link; torque is then the string "hold".
Bodies: steel (the defaults), soft (E = 1e8 Pa, first mode ≈ 20 Hz), very_soft (E = 1e7,
≈ 6.5 Hz), slender (r_rod = 4 mm), slender_2mm (r_rod = 2 mm).
"""
from __future__ import annotations

import math

H = 0.01              # communication step [s]
HOLD_BANDWIDTH = 2.0  # [Hz] of the hold's PD loop (critically damped on the rigid model)

BODIES = {
    "steel": ({}, 1.0),
    "soft": ({"E": 1e8}, 1.0),
    "very_soft": ({"E": 1e7}, 2.0),
    "slender": ({"r_rod": 0.004}, 1.0),
    "slender_2mm": ({"r_rod": 0.002}, 1.0),
}


def square_wave(t: float) -> float:
    """+2 N m for the first half of each 1 s period, −2 N m for the second half [N m]."""
    return 2.0 if math.fmod(t, 1.0) < 0.5 - 1e-12 else -2.0


def zero(t: float) -> float:
    return 0.0


def hold_law(props, theta_ref: float = math.pi / 2):
    """(θ, ω, t) -> Mz: m g ℓ sin θ_ref + I ω_c² (θ_ref − θ) − 2 I ω_c ω [N m], from the rigid
    properties `props` of the body."""
    wc = 2 * math.pi * HOLD_BANDWIDTH
    ff = props.mass * props.g * props.l_com * math.sin(theta_ref)

    def law(theta, omega, t):
        return ff + props.inertia * (wc * wc * (theta_ref - theta) - 2.0 * wc * omega)
    return law


SCENES = {}
for _name, (_over, _t_end) in BODIES.items():
    _p = dict(_over, gravity=True)
    SCENES[_name] = (_p, math.pi / 2, zero, _t_end)
    SCENES[_name + "_torque"] = (_p, 0.0, square_wave, _t_end)
    SCENES[_name + "_hold"] = (_p, math.pi / 2, "hold", _t_end)
