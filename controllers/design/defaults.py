"""The default design of each controller from the plant's data, by the name the command lines use.

`DESIGNS` maps each name to its `Design`; the name is the module's: ``pid``
(`controllers.design.pid`), ``lqr`` (`controllers.design.lqr`), ``shaped``
(`controllers.design.shaped`). `make_controller` builds one for a step θ0 → θ_ref.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from .lqr import LQR
from .pid import PID, bandwidth_from_torque_budget, place_pid
from .shaped import ShapedLQR

# saturation = SATURATION_FACTOR · m g ℓ: three times the torque that holds the pendulum
# horizontal, so two thirds of the actuator remain for accelerating and braking
SATURATION_FACTOR = 3.0


def saturation_limit(props, factor: float = SATURATION_FACTOR) -> float:
    """Default torque limit: `factor` times the torque that holds the pendulum horizontal.

    Parameters
    ----------
    props : fmu_pendulum.rigid.RigidProperties
        Mass properties m [kg], ℓ [m], g [m/s²].
    factor : float
        Multiple of m g ℓ [-].

    Returns
    -------
    float
        factor · m g ℓ [N m], with g = `fmu_pendulum.params.G_EARTH` if gravity is off (the
        actuator is sized the same).
    """
    # imported here, not with the module: a master process must import the FMU's packaged copy of
    # fmu_pendulum (when the FMU is instantiated) before anything of its own
    from fmu_pendulum.params import G_EARTH

    g = props.g if props.g > 0 else G_EARTH
    return factor * props.mass * g * props.l_com


@dataclass(frozen=True)
class Design:
    """A named default design.

    Parameters
    ----------
    name : str
        The command-line name.
    summary : str
        One line for help texts.
    build : callable
        build(props, theta0, theta_ref, dt, u_max, settle_time, modal) -> (controller, info):
        the controller and a dict of its design values (for the log).
    modal : bool
        The design needs the FMU's modal data (f1 [Hz], κ [m/(N m)]) as `modal`.
    """

    name: str
    summary: str
    build: Callable
    modal: bool = False


def _pid(props, theta0, theta_ref, dt, u_max, settle_time, modal):
    omega_c = bandwidth_from_torque_budget(props, theta0, theta_ref, u_max)
    gains = place_pid(props, theta_ref, omega_c)
    ctrl = PID(gains, dt, u_max)
    return ctrl, {"omega_c": omega_c, "kp": gains.kp, "ki": gains.ki, "kd": gains.kd,
                  "tf": gains.tf, "tracking_time": ctrl.tracking_time}


def _lqr(props, theta0, theta_ref, dt, u_max, settle_time, modal):
    ctrl = LQR(props, theta_ref, dt, u_max, theta0=theta0, settle_time=settle_time)
    return ctrl, {"K_theta": ctrl.K[0], "K_omega": ctrl.K[1], "K_z": ctrl.K[2],
                  "feed_forward": ctrl.feed_forward(theta_ref), "band": ctrl.band}


def has_mode(modal) -> bool:
    """Whether the modal data describe an elastic mode to design for.

    Parameters
    ----------
    modal : tuple of float or None
        (f1 [Hz], κ [m/(N m)]) of the FMU; a rigid body reports f1 = inf.

    Returns
    -------
    bool
    """
    return modal is not None and math.isfinite(modal[0]) and modal[1] != 0.0


def _shaped(props, theta0, theta_ref, dt, u_max, settle_time, modal):
    if not has_mode(modal):  # a rigid body: nothing to shape against
        ctrl, info = _lqr(props, theta0, theta_ref, dt, u_max, settle_time, modal)
        info["no_mode"] = 1.0
        return ctrl, info
    ctrl = ShapedLQR(props, modal[0], theta_ref, dt, u_max, theta0=theta0,
                     settle_time=settle_time)
    return ctrl, {"f1": ctrl.f1, "taps": len(ctrl.taps), "K_theta": ctrl.K[0],
                  "K_omega": ctrl.K[1], "K_z": ctrl.K[2], "band": ctrl.band}


DESIGNS = {d.name: d for d in (
    Design("pid", "PID by pole placement from the torque budget", _pid),
    Design("lqr", "gravity feed-forward + LQR by Bryson's rule, integral action", _lqr),
    Design("shaped", "the LQR with a moving-average input shaper at the FMU's f1 (the rigid "
           "LQR if the body has no mode)", _shaped, modal=True),
)}


def make_controller(name: str, props, theta0: float, theta_ref: float, dt: float, u_max: float,
                    settle_time: float = 2.0, modal=None, designs=None):
    """The default design of controller `name` for a step theta0 → theta_ref.

    Parameters
    ----------
    name : str
        A key of `designs`.
    props : fmu_pendulum.rigid.RigidProperties
        Mass properties of the plant.
    theta0, theta_ref : float
        Start and set point [rad].
    dt : float
        Controller sample time [s].
    u_max : float
        Torque saturation [N m].
    settle_time : float
        Settling time [s] of the LQR designs.
    modal : tuple of float, optional
        (f1 [Hz], κ [m/(N m)]) of the FMU, for designs with ``modal=True``.
    designs : dict, optional
        name -> `Design`; default `DESIGNS`.

    Returns
    -------
    controller : object
        Has ``update(theta_ref, theta, omega) -> Mz``, ``reset()`` and ``dt``.
    info : dict
        The design's values (gains, bandwidth, ...), for the log.
    """
    designs = DESIGNS if designs is None else designs
    if name not in designs:
        raise ValueError(f"unknown controller {name!r}, choose from {tuple(designs)}")
    return designs[name].build(props, theta0, theta_ref, dt, u_max, settle_time, modal)
