"""Elastic correction of the reduced model against the full FEM: the hinge-to-head twist after a
torque step and the first natural frequency, both resolved in time (dt = 2e-5 s, ≈ 50 steps per
period of the ≈ 950 Hz first mode, where the energy–momentum scheme's period error is ≈ 0.1 %).

maxh=0.06 keeps 300 full steps at ≈ 2 s; both models use the same mesh, so the comparison is of
the models, not of the mesh. Measured: mean twist agrees to 0.05 %, frequency (946.6 Hz full, 947.9 Hz modes) to 0.14 %.
"""
import math

import numpy as np
import pytest
from ngsolve import IfPos, Integrate, LinearForm, dx, x, y

from fmu_pendulum import FEMPendulum, PendulumParams, SolverOptions
from fmu_pendulum.reduced import ReducedPendulum

DT, N, MZ = 2e-5, 300, 0.2


def head_rotation_vector(model):
    """h (n,): h·u = best-fit rotation about the pivot of the lower head of a body-frame u."""
    p, V = model.p, model.ops.V
    w = V.TestFunction()
    ind = IfPos(-y - p.l_center, 1.0, 0.0)
    lf = LinearForm(V)
    lf += ind * (x * w[1] - y * w[0]) * dx
    lf.Assemble()
    return lf.vec.FV().NumPy().copy() / Integrate(ind * (x * x + y * y), model.mesh)


def body_frame(X, u, theta):
    n = X.shape[0] // 2
    c, s = math.cos(theta), math.sin(theta)
    Y = X + u
    return np.concatenate([c * Y[:n] + s * Y[n:], -s * Y[:n] + c * Y[n:]]) - X


def _frequency(t, z):
    """Frequency [Hz] from the crossings of the mean (linear interpolation): half a period
    between consecutive crossings; the higher modes in the twist barely move the crossings."""
    zz = z - z.mean()
    i = np.where(np.sign(zz[1:]) != np.sign(zz[:-1]))[0]
    tc = t[i] - zz[i] * (t[i + 1] - t[i]) / (zz[i + 1] - zz[i])
    assert len(tc) >= 8                                   # ≥ 3.5 periods in the window
    return (len(tc) - 1) / (2.0 * (tc[-1] - tc[0]))


@pytest.fixture(scope="module")
def histories():
    p = PendulumParams(maxh=0.06, gravity=False)
    red = ReducedPendulum(p)
    full = FEMPendulum(p, options=SolverOptions(scheme="em2"), mesh=red.mesh)
    h = head_rotation_vector(red)
    X, n2 = red.ops.X, red.ops.X.shape[0]
    tw_full, tw_red = np.empty(N), np.empty(N)
    for k in range(N):
        full.step(MZ, DT)
        red.step(MZ, DT)
        tw_full[k] = h @ body_frame(X, full.get_state().u[:n2], full.theta)
        tw_red[k] = h @ red.elastic_displacement()
    t = DT * np.arange(1, N + 1)
    return red, t, tw_full, tw_red


def test_twist_under_torque_step_matches_full(histories):
    red, t, tw_full, tw_red = histories
    assert tw_full.mean() < -1e-7                      # a real, resolved elastic twist
    assert abs(tw_red.mean() - tw_full.mean()) <= 0.05 * abs(tw_full.mean())
    amp_full = np.ptp(tw_full)
    assert abs(np.ptp(tw_red) - amp_full) <= 0.05 * amp_full
    assert np.max(np.abs(tw_red - tw_full)) <= 0.1 * amp_full


def test_first_natural_frequency_matches_full(histories):
    red, t, tw_full, tw_red = histories
    f_modes = red.modes.frequencies[0]
    f_full, f_red = _frequency(t, tw_full), _frequency(t, tw_red)
    assert abs(f_full - f_modes) <= 0.05 * f_modes       # measured 0.14 %
    assert abs(f_red - f_full) <= 0.05 * f_full
