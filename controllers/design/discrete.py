"""The plant model the designs share and its discretisation with integral action.

The pendulum I θ'' = Mz − m g ℓ sin θ, linearised about the equilibrium θ_ref (held by the torque
m g ℓ sin θ_ref), is

    δ' = [[0, 1], [−m g ℓ cos θ_ref / I, 0]] δ + [0, 1/I]ᵀ δMz,      δ = (θ − θ_ref, ω).

`discretize_with_integral` turns any such continuous model into the discrete one the LQR designs
use: zero-order hold (`control.c2d`, the torque is held over each sample) and the summed angle
error z[k+1] = z[k] + dt·(θ − θ_ref) appended as the last state, so that a mismatch in m, ℓ or
the FEM's elasticity leaves no steady-state error.
"""
from __future__ import annotations

import math

import control
import numpy as np


def gravity_stiffness(props, theta_ref: float) -> float:
    """Restoring moment per angle of gravity about θ_ref.

    Parameters
    ----------
    props : fmu_pendulum.rigid.RigidProperties
        Mass properties m [kg], ℓ [m] and g [m/s²].
    theta_ref : float
        Linearisation angle [rad].

    Returns
    -------
    float
        m g ℓ cos θ_ref [N m/rad].
    """
    return props.mass * props.g * props.l_com * math.cos(theta_ref)


def linearized_model(props, theta_ref: float) -> control.StateSpace:
    """The rigid pendulum linearised about θ_ref.

    Parameters
    ----------
    props : fmu_pendulum.rigid.RigidProperties
        Mass properties m, I, ℓ, g.
    theta_ref : float
        Linearisation angle [rad].

    Returns
    -------
    control.StateSpace
        Continuous model, state (θ − θ_ref [rad], ω [rad/s]), input δMz [N m], both states as
        outputs.
    """
    a = np.array([[0.0, 1.0], [-gravity_stiffness(props, theta_ref) / props.inertia, 0.0]])
    b = np.array([[0.0], [1.0 / props.inertia]])
    return control.ss(a, b, np.eye(2), np.zeros((2, 1)))


def discretize_with_integral(model: control.StateSpace, dt: float):
    """Zero-order-hold discretisation of `model` augmented by the summed error of its state 0.

    Parameters
    ----------
    model : control.StateSpace
        Continuous model with n states and one input; state 0 is the angle error [rad].
    dt : float
        Sample time [s].

    Returns
    -------
    A : ndarray, shape (n + 1, n + 1)
        State (x, z): the c2d model's A, and z[k+1] = z[k] + dt·x_0[k] [rad s].
    B : ndarray, shape (n + 1, 1)
        The c2d model's B, 0 for z.
    """
    sysd = control.c2d(model, dt, method="zoh")
    n = sysd.nstates
    a = np.zeros((n + 1, n + 1))
    a[:n, :n] = sysd.A
    a[n, 0], a[n, n] = dt, 1.0
    b = np.zeros((n + 1, 1))
    b[:n, 0] = np.asarray(sysd.B)[:, 0]
    return a, b
