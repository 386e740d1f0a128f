"""Issue 2, acceptance 4: follower vs fixed-direction drive traction at large angle.

The fixed traction p0·ω·N keeps its reference direction, so on a body turned by θ its moment is
M·cos θ: it vanishes at 90° and brakes beyond (the tutorial's observation). The follower traction
p0·ω·cof(F)·N turns with the hinge edge and keeps the full moment M.
Measured (maxh 0.06, scheme auto, dt 0.01, 1.3 s): follower vs rigid ODE 2.4e-6 rad, fixed load
vs I θ'' = M cos θ 4.5e-6 rad (the step rules' rigid proxy has the follower's moment M, so the
fixed load runs at the follower's step choice), follower vs fixed below 0.3 rad 8.4e-4 rad, final
gap 1.12 rad. The bounds are ~1.8x these (the gap: 1/1.5 of it); they were 1e-4, 1e-4, 5e-3 and
0.5.
"""
import numpy as np
from scipy.integrate import solve_ivp

from fmu_pendulum import FullPendulum, PendulumParams
from pendulum_lab.scenes import BASIC, rigid_reference, run_scene

from fem_helpers import COARSE

M = 0.2


def _run(follower, t_end=1.3):
    m = FullPendulum(PendulumParams(gravity=False, follower=follower, maxh=COARSE))
    t, th, om = run_scene(m, BASIC["torque"], 0.01, t_end)
    return m, t, th, om


def test_follower_tracks_rigid_and_fixed_load_loses_torque():
    mf, t, th_f, om_f = _run(True)
    _, _, th_x, om_x = _run(False)
    th_r, _ = rigid_reference(mf.rigid, BASIC["torque"], t)
    print(f"follower − rigid {np.max(np.abs(th_f - th_r)):.3e}")
    assert np.max(np.abs(th_f - th_r)) < 4.5e-6

    # the fixed load follows I θ'' = M cos θ instead
    inertia = mf.rigid.inertia
    sol = solve_ivp(lambda _, y: (y[1], M * np.cos(y[0]) / inertia), (0, t[-1]), (0.0, 0.0),
                    t_eval=t, rtol=1e-11, atol=1e-12)
    print(f"fixed − M cos θ ODE {np.max(np.abs(th_x - sol.y[0])):.3e}")
    assert np.max(np.abs(th_x - sol.y[0])) < 8e-6

    # below 90° the two nearly coincide, past 90° the fixed load brakes the pendulum
    early = th_f < 0.3
    print(f"early {np.max(np.abs(th_f[early] - th_x[early])):.3e}, "
          f"final gap {th_f[-1] - th_x[-1]:.3e}")
    assert np.max(np.abs(th_f[early] - th_x[early])) < 1.5e-3
    k90 = np.argmax(th_x > np.pi / 2)
    assert k90 > 0
    assert np.all(np.diff(om_x[k90 + 1:]) < 0)   # decelerating after passing 90°
    assert np.all(np.diff(om_f) > 0)             # the follower keeps accelerating
    assert th_f[-1] - th_x[-1] > 0.75


def test_the_drive_applies_exactly_mz_on_a_deforming_body():
    """On a soft body (E = 1e7) bending and stretching under the drive, gravity off, the
    angular momentum gains Mz·t: the amplitude is set to the moment in the deformed midpoint
    configuration. Measured |L − Mz t| / (Mz t) 5.2e-9 after 0.1 s; with the tutorial's
    reference amplitude Mz / D it was 1.05e-3 (tip deflection 1.2 mm)."""
    m = FullPendulum(PendulumParams(E=1e7, gravity=False, maxh=COARSE))
    for _ in range(10):
        m.advance(0.5, 0.01, 0.04)
    assert np.abs(m.tip_deflection()) > 1e-4  # the body does deform
    err = abs(m.angular_momentum() - 0.5 * m.t) / (0.5 * m.t)
    print(f"|L - Mz t| / (Mz t) = {err:.3e}, tip {m.tip_deflection():.3e} m")
    assert err < 2e-8
