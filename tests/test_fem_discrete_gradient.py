"""The full model's discrete-gradient stress (elastic.py): over any step the internal work equals
the strain energy change, for the Neo-Hookean law and large strain increments.

For a step u_n → u the force is h ∫ F_mid S_algo : ∇w; with w = u − u_n this is ∫ ½ S_algo : ΔC,
which the correction makes equal to h ∫ W(C) − W(C_n) at every quadrature point where
|ΔC| > 1e-4. Measured on the soft body (E = 1e8) with a smooth deformation of ~3 % strain:
|work − ΔE| / |ΔE| = 1.1e-16 with the correction (ΔE = 7.9 J), 4.6e-3 with S(C_avg) alone;
bound 1e-12 (round-off times 1e4; a point left uncorrected would add O(|ΔC|³)).
"""
import numpy as np
import pytest

from fmu_pendulum.full.elastic import DC2_MIN, ElasticForce
from fmu_pendulum.full.model import FullPendulum
from fmu_pendulum.params import PendulumParams


def work_and_energy_change(dc2_min=DC2_MIN):
    m = FullPendulum(PendulumParams(E=1e8, maxh=0.06), theta0=0.0)
    force = ElasticForce(m.mesh, m.V, m.material, m.p.order, m.p.thickness, dc2_min=dc2_min)
    X = m.ops.X
    n = X.shape[0] // 2
    x, y = X[:n], X[n:]
    # two smooth deformations: bending and stretching of a few % along the body
    u0 = np.concatenate([0.02 * y * y, 0.01 * y])
    u1 = np.concatenate([0.05 * y * y + 0.01 * x * y, 0.03 * y - 0.01 * x])
    force.begin_step(u0)
    work = float(force.force(u1) @ (u1 - u0))
    de = force.energy(u1) - force.energy(u0)
    return work, de


def test_internal_work_equals_the_strain_energy_change():
    work, de = work_and_energy_change()
    assert abs(de) > 1e-3  # a real energy change [J]
    assert abs(work - de) <= 1e-12 * abs(de), (work, de)


def test_without_the_correction_the_midpoint_stress_misses_it():
    """The check above can fail: with the correction off (threshold above every |ΔC|²) the
    mismatch is O(|ΔC|³), 4.6e-3 relative here."""
    work, de = work_and_energy_change(dc2_min=np.inf)
    assert abs(work - de) > 1e-4 * abs(de), (work, de)
