"""fmpy.simulate_fmu drives the FMU end to end with a piecewise-constant input signal for Mz."""
import numpy as np
import pytest


@pytest.mark.fmu_check("fmu_simulate.input_signal")
def test_simulate_fmu_with_an_input_signal(fmu_check):
    """Mz = 0.2 N m until t = 0.105 s, then −0.2 N m. fmpy adds a communication point at the
    input event, so the run also exercises variable step sizes (0.005 around the switch); a
    hand-written master on the same time grid with the same held inputs (fmpy's interpolated
    values, see drivers/fmu_simulate.py) must match it.
    simulate_fmu gets the extracted folder the hand loop uses (see drivers/fmu_instance.py).

    Measured: the hand loop gives the same bits as simulate_fmu (was: within 1e-12); θ against
    the rigid ODE of the same mesh differs by 6.1e-8 rad (elastic correction and time error,
    deterministic), bound 1.2e-7, 2x that (was 2e-6)."""
    res = fmu_check
    t, th, om, en = (np.array(a) for a in res["sim"])
    expected = np.sort(np.append(np.arange(21) * 0.01, 0.105))
    np.testing.assert_allclose(t, expected, atol=1e-12)
    np.testing.assert_array_equal(th, res["manual"])  # the same doStep calls: the same bits
    k = int(np.argmax(om))
    assert 0.09 <= t[k] <= 0.12  # accelerates until the torque reverses, then decelerates
    assert om[-1] < om[k] and np.all(np.isfinite(en))

    from fmu_pendulum import PendulumParams
    from fmu_pendulum.body.geometry import make_mesh
    from fmu_pendulum.rigid import RigidProperties, simulate

    p = PendulumParams(maxh=0.06)
    props = RigidProperties.from_mesh(make_mesh(p), p)
    th_rigid, _ = simulate(props, 0.0, 0.0, lambda s: 0.2 if s < 0.105 else -0.2, t)
    print(f"max|θ − θ_rigid| {np.abs(th - th_rigid).max():.3e}, "
          f"max|θ_sim − θ_manual| {np.abs(th - res['manual']).max():.3e}")
    np.testing.assert_allclose(th, th_rigid, atol=1.2e-7, rtol=0)
