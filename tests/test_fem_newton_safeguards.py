"""The full model's Newton fallback: its exact tangent is the residual's derivative (with the
discrete-gradient correction), and an iteration that runs away goes on in full Newton from its
best iterate instead of failing the step (fem.py, newton.DIVERGED)."""
import math

import numpy as np

from fmu_pendulum import FullPendulum, PendulumParams
from fmu_pendulum.stepping import COMPOSITIONS
from pendulum_lab.scenes import FLEXIBLE, H


def _stage_at_predictor(m, Mz, dt):
    """Set up the model's next stage of dt as _solve_step does, up to the Newton iteration;
    returns the residual's arguments (c, Mv, f_const, torque_on)."""
    st, nV = m._state, m.nV
    m._u_old[:] = st.u
    m._p0.Set(Mz / m.ops.D)
    m._stage_Mz = Mz
    m._u_tan = m._zero_tan if st.u_tan is None else st.u_tan
    m._predict(st, Mz, dt)
    m.elastic.begin_step(m._u_old[:nV])
    return (2.0 / dt ** 2, m._M @ (m._u_old[:nV] + dt * st.v[:nV]), m._constant_loads(Mz),
            Mz != 0.0)


def test_the_exact_tangent_is_the_derivative_of_the_residual_on_a_very_soft_body():
    # E = 1e7 under gravity and a held torque: |ΔC| ~ 1e-3 per stage, so the discrete-gradient
    # correction is on at most points. Along the full-Newton update du the residual must follow
    # its linearization r(u − ε du) = (1 − ε) r(u) up to the one term the tangent leaves out:
    # the derivative of the follower drive's amplitude Mz / D(u) (rank one), which full Newton
    # then contracts by per iteration. Measured, as a fraction of the change ε|r|: 5.5e-4 /
    # 5.4e-4 / 5.4e-4 at ε = 1e-3 / 1e-4 / 1e-5 (1.3e-4 / 1.3e-5 with the amplitude held fixed);
    # 3.9e-2 without the correction in the tangent
    m = FullPendulum(PendulumParams(E=1e7, maxh=0.06), theta0=math.pi / 2)
    for _ in range(3):
        m.advance(0.5, H, 0.04)
    Mz, dt = 0.5, COMPOSITIONS["yoshida4"][0] * H
    args = _stage_at_predictor(m, Mz, dt)
    m._residual(*args)
    r0 = m._tmp.FV().NumPy().copy()
    du = m._full_newton_update(args[0]).copy()
    u0 = m._u.copy()
    mismatch = []
    for eps in (1e-3, 1e-4):
        m._u[:] = u0 - eps * du
        m._residual(*args)
        r1 = m._tmp.FV().NumPy()
        mismatch.append(np.linalg.norm(r1 - (1 - eps) * r0) / (eps * np.linalg.norm(r0)))
    assert max(mismatch) < 1.1e-3, mismatch  # 2x the measured; 35x below the correction's


def test_a_runaway_quasi_newton_iteration_is_finished_in_full_newton_not_rejected():
    # the 2 mm steel rod held at π/2: the sudden load starts a ~50 Hz vibration the 0.01 s step
    # does not resolve, the predictor is ~1 mm off, and the reference tangent runs away. Before
    # the safeguard: 5 rejected steps in these 0.05 s (118 per simulated second); now none,
    # and the iteration goes back to its best iterate on most steps
    sc = FLEXIBLE["slender_2mm_hold"]
    m = FullPendulum(PendulumParams(**sc.params), theta0=sc.theta0)
    law = sc.law(m.rigid)
    for k in range(5):
        m.advance(law(m.theta, m.omega, k * H), H, 0.04)
    assert m.stats["rejections"] == 0, m.stats
    assert m.stats["newton_restarts"] >= 3, m.stats
    assert abs(m.theta - sc.theta0) < 1e-5
