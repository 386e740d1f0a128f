"""FMU step API through fmpy in a fresh process: lifecycle, physics, reset, instances, memory.

All runs use maxh=0.06: the rigid reference is integrated over the same mesh (m, I, ℓ of the
discretized body), so the comparison checks the FMU's dynamics and plumbing, not the mesh
convergence of the core model, and the coarse mesh keeps each step at a few milliseconds.
"""
import statistics

import numpy as np
import pytest

from fmu_pendulum import fidelity as fidelity_mod

from fmu_helpers import FIDELITIES, run_driver

COARSE = dict(maxh=0.06)
ENERGY_DRIFT_3_STEPS = {"full": 1e-10, "reduced": 1.1e-12, "rigid": 1e-13,  # relative
                        "auto": 1.1e-12}  # auto runs the reduced model here


@pytest.mark.fmu_check("fmu_step_api.lifecycle")
@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_lifecycle_outputs_before_and_after_initialization(fmu_check, fidelity):
    res = fmu_check
    assert res["start"] == [0.0, 0.0, fidelity_mod.DEFAULT_DT_MAX, fidelity_mod.DEFAULT_SCHEME,
                            fidelity_mod.DEFAULT_FIDELITY, 2]
    assert res["in_init"] == [0.3, -0.5]  # initial=exact: the parameters' values
    th, om, al, en, vm = res["after_init"]
    # measured: exactly the start values for every fidelity (bound 1e-15, was 1e-12)
    assert abs(th - 0.3) < 1e-15 and abs(om + 0.5) < 1e-15
    assert al < 0  # gravity pulls a pendulum at θ = 0.3 back
    assert np.isfinite(en)
    assert res["steps"] == [0, 0, 0] and res["errors"] == []
    th2, om2, al2, en2, vm2 = res["after_steps"]
    assert th2 < th and om2 < om  # swinging down towards θ = 0 and speeding up
    # no torque: energy conserved (energy-momentum FEM scheme; exact flows of the reduced
    # model; DOP853 at rtol 1e-12 for the rigid ODE). Measured |ΔE|/|E|: full 2.9e-11 (the
    # Newton error), reduced 3.6e-13, rigid 0; bounds 3x that (rigid: 1e-13, a few hundred ulp);
    # auto runs the reduced model on the steel body (3.8e-13)
    assert res["active"] == {"rigid": 0, "reduced": 1, "full": 2, "auto": 1}[fidelity]
    print(f"{fidelity}: |ΔE|/|E| after 3 free steps {abs(en2 - en) / abs(en):.3e}")
    assert abs(en2 - en) < ENERGY_DRIFT_3_STEPS[fidelity] * abs(en)
    if fidelity == "rigid":
        assert np.isnan(vm) and np.isnan(vm2)  # no stress in a rigid body: NaN
    else:
        assert vm >= 0 and vm2 > 0
    assert res["reread"] == [en2, vm2]  # cached per time point: identical on re-read


@pytest.mark.fmu_check("fmu_step_api.trajectory", Mz=0.2, h=0.01, n=30, maxh=0.06)
@pytest.mark.parametrize("fidelity", ["full", "reduced"])
def test_constant_torque_matches_rigid_reference(fmu_check, fidelity):
    """Mz = 0.2 N m with gravity for 0.3 s vs the rigid ODE of the same mesh.

    The difference is the elastic correction plus the time error of dt=0.01 (the reduced model
    has the same elastic correction, docs/guide/fidelities.md, and a smaller time error). Measured over
    the 0.3 s at maxh=0.06: max |Δθ| 5.4e-7 rad (full), 2.7e-7 (reduced); max |Δω| 1.8e-6 and
    1.4e-6 rad/s. Deterministic discretization errors: bounds ~1.8x that (were 2e-6 / 2e-5).
    """
    res = fmu_check
    from fmu_pendulum import PendulumParams
    from fmu_pendulum.body.geometry import make_mesh
    from fmu_pendulum.rigid import RigidProperties, simulate

    p = PendulumParams(**COARSE)
    props = RigidProperties.from_mesh(make_mesh(p), p)
    t = np.arange(31) * 0.01
    th, om = simulate(props, 0.0, 0.0, lambda _: 0.2, t)
    traj = np.array(res["traj"])
    assert th[-1] > 0.05
    print(f"{fidelity}: max|Δθ| {np.abs(traj[:, 0] - th[1:]).max():.3e}, "
          f"max|Δω| {np.abs(traj[:, 1] - om[1:]).max():.3e}")
    atol_theta, atol_omega = {"full": (1e-6, 3e-6), "reduced": (5e-7, 2.5e-6)}[fidelity]
    np.testing.assert_allclose(traj[:, 0], th[1:], atol=atol_theta, rtol=0)
    np.testing.assert_allclose(traj[:, 1], om[1:], atol=atol_omega, rtol=0)


@pytest.mark.fmu_check("fmu_step_api.trajectory", group="rigid", Mz=0.0, h=0.05, n=10, maxh=0.06,
                       fidelity="rigid", theta0=1.0)
def test_rigid_fidelity_matches_rigid_reference(fmu_check):
    """The FMU's rigid fidelity is the in-process rigid ODE (DOP853, rtol 1e-12) of the same
    mesh, integrated per communication step instead of over the whole grid. Measured: max |Δθ|
    5.6e-14 rad, |Δα| 3.6e-13 rad/s², |ΔE|/|E| 1.5e-15; bounds 3x that, round-off level (were
    1e-10, 1e-8 and 1e-9)."""
    res = fmu_check
    from fmu_pendulum import PendulumParams
    from fmu_pendulum.body.geometry import make_mesh
    from fmu_pendulum.rigid import RigidProperties, simulate

    p = PendulumParams(**COARSE)
    props = RigidProperties.from_mesh(make_mesh(p), p)
    th, om = simulate(props, 1.0, 0.0, lambda _: 0.0, np.arange(11) * 0.05)
    traj = np.array(res["traj"])
    np.testing.assert_allclose(traj[:, 0], th[1:], atol=2e-13, rtol=0)
    alpha, energy, vm = res["lazy"]
    print(f"rigid: max|Δθ| {np.abs(traj[:, 0] - th[1:]).max():.3e}, "
          f"|Δα| {abs(alpha - props.alpha(th[-1], 0.0)):.3e}, "
          f"|ΔE|/|E| {abs(energy - props.energy(1.0, 0.0)) / abs(energy):.3e}")
    assert abs(alpha - props.alpha(th[-1], 0.0)) < 1.1e-12
    assert abs(energy - props.energy(1.0, 0.0)) < 5e-15 * abs(energy)  # conserved swing
    assert vm is None or np.isnan(vm)  # a rigid body has no stress: NaN (JSON null)


@pytest.mark.fmu_check("fmu_step_api.reset")
@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_reset_returns_to_the_initial_state(fmu_check, fidelity):
    res = fmu_check
    assert res["after_reset"] == [0.0, 0.03]
    assert res["same"] is True  # bit for bit
    assert res["errors"] == []


@pytest.mark.fmu_check("fmu_step_api.two_instances")
@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_two_instances_in_one_process_are_independent(fmu_check, fidelity):
    """Two instances of the same fidelity with different parameters and inputs, interleaved,
    give exactly what each gives alone (no shared model caches between instances)."""
    res = fmu_check
    assert res["same"] == [True, True]
    assert res["differ"] is True


def test_instantiate_free_loop_does_not_leak(fmu_path):
    """30 instantiate/initialize/step/free cycles over the three fidelities; resident memory
    must level off.

    Measured here: 197.0 MB after the first cycle (interpreter, ngsolve), 201.5 after the
    second, 203.6 after the 30th, with single jumps of up to 2.7 MB that come and go (+12 to
    +18 MB by cycle 10–20 while the instances pythonfmu drops stayed until a garbage collection,
    see fmu_pendulum/pythonfmu_fixes.py). The medians of the two last windows of 5 cycles are
    compared, which single jumps do not move: measured +0.8 MB; a steady leak of 1 MB per cycle
    adds 5. Cycle 5 to 30: measured +3.6 MB, bound 10.
    A process of its own: the memory of other checks would move the baseline.
    """
    res = run_driver(fmu_path, "fmu_step_api.instantiate_free_loop", cycles=30)
    rss = res["rss"]
    print("RSS [MB] per cycle:", [round(r, 1) for r in rss])
    assert rss[-1] - rss[4] < 10.0
    assert statistics.median(rss[-5:]) - statistics.median(rss[-10:-5]) < 3.0
