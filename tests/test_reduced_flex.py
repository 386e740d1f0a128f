"""Reduced model on flexible bodies: preload stiffening, init refusal, build determinism.

Coarse mesh (maxh 0.06, 1882 dofs) and the very_soft body (E = 1e7, first mode 6.5 Hz) so that
the preload effects are large: the hanging tension stiffens the first mode by ~20 %.
Bounds are the measured values (docs/guide/fidelities.md) with the stated margins."""
import hashlib
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions
from fmu_pendulum.reduced.model import ReducedPendulum
from fmu_pendulum.state_codec import encode_state
from pendulum_lab.tip import head_mean_vector, tip_deflection

VERY_SOFT = PendulumParams(E=1e7, maxh=0.06)


@pytest.fixture(scope="module")
def small_swing():
    """θ and tip of the full model (yoshida4, dt_max 0.00125) and of the reduced model,
    released from 0.05 rad, 0.3 s at H = 0.01 (the reduced model's guard off: very_soft is
    outside its validated ε, tested below)."""
    red = ReducedPendulum(VERY_SOFT, 0.05, guard=False)
    full = FullPendulum(VERY_SOFT, 0.05, options=SolverOptions(scheme="yoshida4"), mesh=red.mesh)
    tv = head_mean_vector(red)
    out = {"full": [], "red": []}
    for _ in range(30):
        full.advance(0.0, 0.01, 0.00125)
        red.advance(0.0, 0.01, 0.01)
        for k, m in (("full", full), ("red", red)):
            out[k].append((m.theta, tip_deflection(m, tv)))
    return {k: np.array(v) for k, v in out.items()}, red


def test_stiffening_reproduces_full_tip_deflection(small_swing):
    """The hanging tension stiffens the first mode by 9 %: without it the reduced tip deflection
    is off by half its peak over 0.3 s (measured 0.50), with it by 8.2 % (bound 12 %, 1.5×; the
    rest is the phase of the undamped vibration the release excites); θ within 1e-5 rad
    (measured 2.8e-6)."""
    out, _ = small_swing
    peak = np.max(np.abs(out["full"][:, 1]))
    err_red = np.max(np.abs(out["red"][:, 1] - out["full"][:, 1])) / peak
    assert err_red < 0.12
    assert np.max(np.abs(out["red"][:, 0] - out["full"][:, 0])) < 1e-5


def test_prestressed_frequency_rises_with_tension(small_swing):
    """The pre-stressed first frequency hanging (θ = 0, ω = 0) is above the unstressed one and
    below it when the body stands upside down (compression), by the same amount to first
    order (measured +9.2 % / −10.3 % on very_soft)."""
    _, red = small_swing
    w_hang = math.sqrt(red.pre_stressed_eigenvalues(0.0, 0.0)[0])
    w_up = math.sqrt(red.pre_stressed_eigenvalues(math.pi, 0.0)[0])
    w0 = red._Om[0]
    assert 1.05 < w_hang / w0 < 1.15
    assert 0.85 < w_up / w0 < 0.95


def test_energy_conserved_with_stiffening():
    """The preload terms enter the Lagrangian (inertia, gravity potential), so the total energy
    stays the conserved one up to the splitting error: release from π/2 for 1 s at dt 0.01,
    measured drift 2.0e-5 of m g ℓ (bound 1e-4, 5×)."""
    r = ReducedPendulum(VERY_SOFT, math.pi / 2, guard=False)
    e0 = r.energy()["total"]
    scale = r.rigid.mass * r.rigid.g * r.rigid.l_com
    drift = 0.0
    for _ in range(100):
        r.advance(0.0, 0.01, 0.01)
        drift = max(drift, abs(r.energy()["total"] - e0))
    assert drift < 1e-4 * scale


def test_validity_rule():
    """soft (ε = 9.5e-4 hanging) is inside the validated range, very_soft (ε = 9.5e-3) is not:
    its margin is negative and its first step is refused with the reason, state unchanged."""
    from fmu_pendulum.reduced.model import ReducedStepFailure
    soft = ReducedPendulum(PendulumParams(E=1e8, maxh=0.06))
    assert 0.7 < soft.validity_margin() < 0.8
    assert 20.0 < soft.spin_limit < 25.0           # 22.8 rad/s = 0.175 Ω₁
    vs = ReducedPendulum(VERY_SOFT, 0.05, mesh=None)
    assert vs.validity_margin() < 0.0
    before = encode_state(vs.get_state())
    with pytest.raises(ReducedStepFailure, match="deflection ratio"):
        vs.advance(0.0, 0.01, 0.01)
    assert encode_state(vs.get_state()) == before  # every field, arrays bit for bit
    assert vs.t == 0.0 and vs.theta == 0.05


def test_absurd_body_refused_at_init():
    with pytest.raises(ValueError, match="static deflection under gravity"):
        ReducedPendulum(PendulumParams(E=1e3, maxh=0.06))


def _phi_hash(model) -> str:
    return hashlib.sha256(model.modes.Phi.tobytes() + model._Ky.tobytes()
                          + model._Kc.tobytes()).hexdigest()


def test_basis_bit_identical_across_builds_and_processes():
    a = ReducedPendulum(VERY_SOFT)
    b = ReducedPendulum(VERY_SOFT, mesh=a.mesh)
    assert np.array_equal(a.modes.Phi, b.modes.Phi)
    code = textwrap.dedent("""
        import hashlib
        from fmu_pendulum import PendulumParams
        from fmu_pendulum.reduced.model import ReducedPendulum
        m = ReducedPendulum(PendulumParams(E=1e7, maxh=0.06))
        print(hashlib.sha256(m.modes.Phi.tobytes() + m._Ky.tobytes() + m._Kc.tobytes()).hexdigest())
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == _phi_hash(a)

