"""The one registry of named scenes: for the tests, the benchmarks and the closed-loop experiment.

A scene is a named situation of the pendulum: the body and the physics switches (parameter
overrides), the initial state, what drives it (an open-loop torque signal, a hold law, or a
controller) and the horizon. Scenes come in three groups, each with its own names (the same name
may stand in two groups):

* ``basic``: the default body under a constant or sinusoidal torque or released from θ0, with or
  without gravity (``torque``, ``torque_gravity``, ``swing``, ``sine_gravity``); `run_scene`
  drives any model with them and `rigid_reference` gives the rigid ODE's answer.
* ``flexible``: the flexible bodies of `BODIES` (``steel``, ``soft``, ``very_soft``,
  ``slender``, ``slender_2mm``), each ``<body>`` released from π/2 with zero torque,
  ``<body>_torque`` from rest under a ±2 N m square wave at 1 Hz (`square_wave`), and
  ``<body>_hold`` held at π/2 in closed loop by `hold_law` (gravity feed-forward + PD); gravity
  on, communication step `H`.
* ``perturbed``: the soft body's scenes perturbed (E, torque, r_rod, θ0), a fast spin-up and
  a rubber-like body, for the accuracy benchmarks (`_perturbed_scenes`).
* ``experiment``: the scenes of ``python -m controllers.experiment --scene NAME`` (``steel``, the
  default experiment, and ``soft``, the flexible link); their `Scene.loop` holds the set point,
  the controllers and their budget, and `Scene.params` are FMU parameters.

`SCENES` holds them all, keyed by (group, name); `BASIC`, `FLEXIBLE` and `EXPERIMENT` are live
views of one group each, keyed by name.

``python -m pendulum_lab.scenes`` runs one basic scene with the full FEM model and compares θ with
the rigid ODE.
"""
from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field

import numpy as np

H = 0.01              # communication step of the flexible scenes [s]
HOLD_BANDWIDTH = 2.0  # [Hz] of the hold's PD loop (critically damped on the rigid model)
GROUPS = ("basic", "flexible", "perturbed", "experiment")

# body name -> (PendulumParams overrides, horizon [s]) of the flexible scenes
BODIES = {
    "steel": ({}, 1.0),
    "soft": ({"E": 1e8}, 1.0),
    "very_soft": ({"E": 1e7}, 2.0),
    "slender": ({"r_rod": 0.004}, 1.0),
    "slender_2mm": ({"r_rod": 0.002}, 1.0),
}
# The damped variants (``<body>_damped[_torque|_hold]``): the body's material damping ratio ζ₁
# (`fmu_pendulum.body.damping`: continuous metal structures 2-4 %, polymers and natural rubber
# 2.5-7.5 %, NBR and silicone 5-15 %), and loads a controller would put on such a link: the
# square wave's amplitude and the hold angle at most those whose quasi-static root strain is 1 %
# (`pendulum_lab.loads.quasi_static_root_strain`; ±2 N m folds the E = 1e7 rod and holding it
# horizontal strains its root by 9.7 %).
DAMPED_BODIES = {
    "steel": {"damping_ratio": 0.02},
    "soft": {"E": 1e8, "damping_ratio": 0.05},
    "very_soft": {"E": 1e7, "damping_ratio": 0.10},
    "slender": {"r_rod": 0.004, "damping_ratio": 0.02},
    "slender_2mm": {"r_rod": 0.002, "damping_ratio": 0.02},
}
DAMPED_TORQUE = {"steel": 2.0, "soft": 1.92, "very_soft": 0.192, "slender": 2.0,
                 "slender_2mm": 2.0}                      # square-wave amplitude [N m]
DAMPED_HOLD = {"steel": math.pi / 2, "soft": math.pi / 2, "very_soft": 0.103,
               "slender": math.pi / 2, "slender_2mm": math.pi / 2}   # hold angle [rad]


def square_wave(t: float) -> float:
    """The flexible scenes' drive: ±2 N m square wave of period 1 s.

    Parameters
    ----------
    t : float
        Time [s].

    Returns
    -------
    float
        +2 N m in the first half of each period, −2 N m in the second [N m].
    """
    return 2.0 if math.fmod(t, 1.0) < 0.5 - 1e-12 else -2.0


def zero(t: float) -> float:
    """No torque.

    Parameters
    ----------
    t : float
        Time [s] (unused).

    Returns
    -------
    float
        0 [N m].
    """
    return 0.0


def hold_law(props, theta_ref: float = math.pi / 2) -> Callable[[float, float, float], float]:
    """Gravity feed-forward + PD hold at θ_ref, critically damped at `HOLD_BANDWIDTH` on the rigid
    model.

    Parameters
    ----------
    props : fmu_pendulum.rigid.RigidProperties
        Mass properties m, I, ℓ, g of the body.
    theta_ref : float
        Angle to hold [rad].

    Returns
    -------
    callable
        law(θ [rad], ω [rad/s], t [s]) -> m g ℓ sin θ_ref + I ω_c² (θ_ref − θ) − 2 I ω_c ω [N m],
        ω_c = 2π `HOLD_BANDWIDTH`.
    """
    wc = 2 * math.pi * HOLD_BANDWIDTH
    ff = props.mass * props.g * props.l_com * math.sin(theta_ref)

    def law(theta, omega, t):
        return ff + props.inertia * (wc * wc * (theta_ref - theta) - 2.0 * wc * omega)
    return law


@dataclass(frozen=True)
class ClosedLoop:
    """What an experiment scene asks of its controllers.

    Parameters
    ----------
    setpoint : float
        θ_ref [rad] of the step from the FMU's start angle.
    controllers : tuple of str
        Names of the designs that run (``controllers.design.defaults.DESIGNS``), in order.
    u_max : float or None
        Torque saturation [N m]; None: 3 m g ℓ of the FMU's body.
    settle_time : float
        Settling time [s] the LQR designs are sized for (Bryson's rule).
    flexible : bool
        Record the tip outputs and report tip metrics, the FMU replay and the flexible plot.
    """

    setpoint: float = math.pi / 2
    controllers: tuple = ("pid", "lqr")
    u_max: float | None = None
    settle_time: float = 2.0
    flexible: bool = False


@dataclass(frozen=True)
class Scene:
    """A named situation of the pendulum.

    Parameters
    ----------
    group : str
        One of `GROUPS`.
    name : str
        Unique within its group.
    description : str
        One line for help texts and reports.
    params : dict
        Parameter overrides: `fmu_pendulum.params.PendulumParams` fields (basic and flexible
        scenes), FMU parameters (experiment scenes, on top of the command line's).
    theta0, omega0 : float
        Initial angle [rad] and rate [rad/s] (experiment scenes start from the FMU's).
    torque : callable, str or None
        Open-loop drive torque(t [s]) -> Mz [N m], held over each step; ``"hold"`` for `hold_law`
        at θ0; None for the experiment scenes (a controller drives them).
    t_end : float
        Horizon [s].
    h : float or None
        Communication step [s]; None: the user's choice.
    loop : ClosedLoop or None
        The closed-loop task of an experiment scene.
    """

    group: str
    name: str
    description: str
    params: dict = field(default_factory=dict)
    theta0: float = 0.0
    omega0: float = 0.0
    torque: Callable[[float], float] | str | None = None
    t_end: float = 1.0
    h: float | None = None
    loop: ClosedLoop | None = None

    def law(self, props) -> Callable[[float, float, float], float]:
        """The drive as a feedback law, for loops that step a model directly.

        Parameters
        ----------
        props : fmu_pendulum.rigid.RigidProperties
            Mass properties of the model's body (used by the hold only).

        Returns
        -------
        callable
            law(θ [rad], ω [rad/s], t [s]) -> Mz [N m].
        """
        if self.torque == "hold":
            return hold_law(props, self.theta0)
        if not callable(self.torque):
            raise ValueError(f"scene {self.group}/{self.name} has no open-loop drive")
        torque = self.torque
        return lambda theta, omega, t: torque(t)


class SceneRegistry(Mapping):
    """Every scene, keyed by (group, name).

    Parameters
    ----------
    scenes : iterable of Scene
        The scenes, in the order `group` lists them; a repeated (group, name) is a ValueError.
    """

    def __init__(self, scenes=()):
        self._scenes: dict[tuple[str, str], Scene] = {}
        for scene in scenes:
            self.add(scene)

    def add(self, scene: Scene) -> None:
        """Register `scene`.

        Parameters
        ----------
        scene : Scene
            Its group must be one of `GROUPS` and its name new in the group.
        """
        key = (scene.group, scene.name)
        if scene.group not in GROUPS:
            raise ValueError(f"scene group must be one of {GROUPS}, got {scene.group!r}")
        if key in self._scenes:
            raise ValueError(f"scene {scene.group}/{scene.name} is registered twice")
        self._scenes[key] = scene

    def __getitem__(self, key: tuple[str, str]) -> Scene:
        try:
            return self._scenes[key]
        except KeyError:
            group = key[0] if isinstance(key, tuple) else key
            names = ", ".join(n for g, n in self._scenes if g == group)
            raise KeyError(f"no scene {key!r}; group {group!r} has: {names}") from None

    def __iter__(self) -> Iterator[tuple[str, str]]:
        return iter(self._scenes)

    def __len__(self) -> int:
        return len(self._scenes)

    def group(self, group: str) -> "SceneGroup":
        """A live view of one group.

        Parameters
        ----------
        group : str
            One of `GROUPS`.

        Returns
        -------
        SceneGroup
            Mapping name -> Scene of that group, in registration order.
        """
        if group not in GROUPS:
            raise ValueError(f"scene group must be one of {GROUPS}, got {group!r}")
        return SceneGroup(self, group)


class SceneGroup(Mapping):
    """The scenes of one group of a `SceneRegistry`, keyed by name (a live view).

    Parameters
    ----------
    registry : SceneRegistry
        The registry viewed.
    group : str
        The group shown.
    """

    def __init__(self, registry: SceneRegistry, group: str):
        self.registry, self.name = registry, group

    def __getitem__(self, name: str) -> Scene:
        return self.registry[self.name, name]

    def __iter__(self) -> Iterator[str]:
        return (n for g, n in self.registry if g == self.name)

    def __len__(self) -> int:
        return sum(1 for _ in self)


def _basic_scenes() -> list[Scene]:
    def basic(name, gravity, theta0, torque, t_end, what):
        return Scene("basic", name, what, {"gravity": gravity}, theta0, 0.0, torque, t_end)
    return [
        basic("torque", False, 0.0, lambda t: 0.2, 1.0, "0.2 N m from rest, no gravity"),
        basic("torque_gravity", True, 0.0, lambda t: 0.2, 1.0, "0.2 N m from rest, gravity"),
        basic("swing", True, 1.0, lambda t: 0.0, 1.0, "released from 1 rad, gravity"),
        basic("sine_gravity", True, 0.0, lambda t: 0.3 * math.sin(2 * math.pi * t), 2.0,
              "0.3 sin(2πt) N m from rest, gravity: swings to ±1 rad"),
    ]


def _flexible_scenes() -> list[Scene]:
    out = []
    for body, (over, t_end) in BODIES.items():
        p = dict(over, gravity=True)
        out += [
            Scene("flexible", body, f"{body} {over} released from π/2", p, math.pi / 2, 0.0,
                  zero, t_end, H),
            Scene("flexible", body + "_torque", f"{body} {over} under ±2 N m at 1 Hz from rest",
                  p, 0.0, 0.0, square_wave, t_end, H),
            Scene("flexible", body + "_hold", f"{body} {over} held at π/2 from π/2 at rest", p,
                  math.pi / 2, 0.0, "hold", t_end, H),
        ]
    return out


def _damped_scenes() -> list[Scene]:
    out = []
    for body, over in DAMPED_BODIES.items():
        p, t_end, amp = dict(over, gravity=True), BODIES[body][1], DAMPED_TORQUE[body]
        name = body + "_damped"
        out += [
            Scene("flexible", name, f"{body} {over} released from π/2", p, math.pi / 2, 0.0,
                  zero, t_end, H),
            Scene("flexible", name + "_torque", f"{body} {over} under ±{amp:g} N m at 1 Hz "
                  "from rest", p, 0.0, 0.0, scaled_square_wave(amp), t_end, H),
            Scene("flexible", name + "_hold", f"{body} {over} held at {DAMPED_HOLD[body]:.4g} "
                  "rad from rest there", p, DAMPED_HOLD[body], 0.0, "hold", t_end, H),
        ]
    return out


def scaled_square_wave(amplitude: float) -> Callable[[float], float]:
    """The square wave of `square_wave` with another amplitude.

    Parameters
    ----------
    amplitude : float
        [N m].

    Returns
    -------
    callable
        torque(t [s]) -> ±amplitude [N m], + in the first half of each 1 s period.
    """
    def torque(t):
        return amplitude if math.fmod(t, 1.0) < 0.5 - 1e-12 else -amplitude
    return torque


def _perturbed_scenes() -> list[Scene]:
    """The perturbed set of the accuracy benchmarks: the soft body's scenes with E × 0.5 and × 2,
    the torque × 2, r_rod × 0.75 and θ0 ± 0.3; a spin-up of the 4 mm rod by a steady 16 N m to
    about 200 rad/s in 0.5 s; a rubber-like body (E 5e6, ρ 1100, ν 0.45) released from π/2."""
    soft, sq = {"E": 1e8, "gravity": True}, square_wave
    out = [
        Scene("perturbed", "soft_E0.5_torque", "soft_torque with E x 0.5",
              dict(soft, E=5e7), 0.0, 0.0, sq, 1.0, H),
        Scene("perturbed", "soft_E2_torque", "soft_torque with E x 2",
              dict(soft, E=2e8), 0.0, 0.0, sq, 1.0, H),
        Scene("perturbed", "soft_torque_x2", "soft_torque with the torque x 2 (+-4 N m)",
              soft, 0.0, 0.0, scaled_square_wave(4.0), 1.0, H),
        Scene("perturbed", "soft_rod0.75_torque", "soft_torque with r_rod x 0.75",
              dict(soft, r_rod=0.01125), 0.0, 0.0, sq, 1.0, H),
        Scene("perturbed", "soft_theta+0.3", "soft released from pi/2 + 0.3",
              soft, math.pi / 2 + 0.3, 0.0, zero, 1.0, H),
        Scene("perturbed", "soft_theta-0.3", "soft released from pi/2 - 0.3",
              soft, math.pi / 2 - 0.3, 0.0, zero, 1.0, H),
        Scene("perturbed", "slender_spin_up", "the 4 mm rod spun up by 16 N m for 0.5 s",
              {"r_rod": 0.004, "gravity": True}, 0.0, 0.0, lambda t: 16.0, 0.5, H),
        Scene("perturbed", "rubber", "E 5e6, rho 1100, nu 0.45 released from pi/2",
              {"E": 5e6, "rho": 1100.0, "nu": 0.45, "gravity": True}, math.pi / 2, 0.0, zero,
              0.3, H),
    ]
    return out


def _experiment_scenes() -> list[Scene]:
    soft = ("flexible link: E = 1e8 Pa (f1 = 20.7 Hz) with the damping ratio 0.05 of a polymer "
            "(--param damping_ratio=0: undamped), gravity off (a horizontal arm), 0 -> 0.2 "
            "rad in 3 s, saturation 1 N m, LQR designed to settle in 0.5 s (rigid closed-loop "
            "poles 17 rad/s = 2.7 Hz, the mode within a decade), sampled at 400 Hz (step 0.0025 "
            "s: the first four modes, up to 172 Hz, below Nyquist); rigid LQR against the shaped "
            "LQR; maxh 0.06")
    return [
        Scene("experiment", "steel", "the default experiment: steel, gravity, 0 -> pi/2 in 5 s, "
              "PID and LQR", t_end=5.0, h=0.01, loop=ClosedLoop()),
        Scene("experiment", "soft", soft,
              {"E": 1e8, "gravity": False, "maxh": 0.06,
               "damping_ratio": DAMPED_BODIES["soft"]["damping_ratio"]},
              t_end=3.0, h=0.0025,
              loop=ClosedLoop(setpoint=0.2, controllers=("lqr", "shaped"), u_max=1.0,
                              settle_time=0.5, flexible=True)),
    ]


SCENES = SceneRegistry([*_basic_scenes(), *_flexible_scenes(), *_damped_scenes(),
                        *_perturbed_scenes(), *_experiment_scenes()])
BASIC = SCENES.group("basic")
FLEXIBLE = SCENES.group("flexible")
EXPERIMENT = SCENES.group("experiment")
PERTURBED = SCENES.group("perturbed")


def run_scene(model, scene: Scene, dt: float, t_end: float | None = None):
    """Drive `model` through an open-loop scene.

    Parameters
    ----------
    model : object
        Has ``step(Mz, dt)``, ``theta`` and ``omega`` (the FEM models, `TutorialPendulum`).
    scene : Scene
        With a torque signal.
    dt : float
        Step [s]; the torque is held over each.
    t_end : float, optional
        Horizon [s] (default: the scene's).

    Returns
    -------
    t, theta, omega : ndarray, shape (n + 1,)
        The grid k·dt [s], k = 0..n with n = round(t_end/dt), and θ [rad], ω [rad/s] on it,
        starting with the initial state.
    """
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
    """The rigid ODE's answer to an open-loop scene.

    Parameters
    ----------
    props : fmu_pendulum.rigid.RigidProperties
        Mass properties of the body.
    scene : Scene
        Initial state and torque signal.
    t : ndarray, shape (n + 1,)
        Time grid [s].

    Returns
    -------
    theta, omega : ndarray, shape (n + 1,)
        θ [rad] and ω [rad/s] on the grid.
    """
    from fmu_pendulum.rigid import simulate
    return simulate(props, scene.theta0, scene.omega0, scene.torque, t)


def main(argv=None):
    """``python -m pendulum_lab.scenes``: one basic scene, full FEM against the rigid ODE.

    Parameters
    ----------
    argv : list of str, optional
        Command line (default: sys.argv[1:]).
    """
    from fmu_pendulum.full.model import FullPendulum
    from fmu_pendulum.params import PendulumParams

    ap = argparse.ArgumentParser(description="Run one scene with the full FEM model and "
                                 "compare θ with the rigid-body ODE.")
    ap.add_argument("--scene", choices=list(BASIC), default="torque_gravity")
    ap.add_argument("--dt", type=float, default=0.005, help="time step [s]")
    ap.add_argument("--maxh", type=float, default=0.03, help="mesh size [m]")
    ap.add_argument("--t-end", type=float, default=None, help="horizon [s]")
    a = ap.parse_args(argv)
    sc = BASIC[a.scene]
    m = FullPendulum(PendulumParams(**sc.params, maxh=a.maxh), theta0=sc.theta0,
                     omega0=sc.omega0)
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
