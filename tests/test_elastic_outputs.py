"""Elastic outputs (tip deflection, root strain) and modal data (f1, tip compliance) of every fidelity.

Coarse mesh maxh 0.06 and the soft body E = 1e8 Pa (first mode ≈ 20 Hz), where the elasticity is
large enough to compare models. Measured (maxh 0.06, H = 0.005, 0.2 s from horizontal): the
reduced model's tip deflection follows the full model's to 15 % of the 4.9e-5 m peak (the phase
of the undamped first mode).
"""
import math

import numpy as np
import pytest

from fmu_pendulum import FullPendulum, PendulumParams
from fmu_pendulum.reduced.model import ReducedPendulum
from fmu_pendulum.rigid import RigidFidelity

SOFT = PendulumParams(E=1e8, maxh=0.06)


def test_modal_data_scale_exactly_with_youngs_modulus():
    """Linear elasticity: f1 ∝ √E and the compliance ∝ 1/E, to round-off."""
    a = ReducedPendulum(SOFT).modal
    b = ReducedPendulum(SOFT.with_(E=1e7)).modal
    assert 15.0 < a.f1 < 25.0                      # ≈ 20 Hz (issue 10's estimate)
    assert b.f1 / a.f1 == pytest.approx(math.sqrt(0.1), rel=1e-9)
    assert b.tip_compliance / a.tip_compliance == pytest.approx(10.0, rel=1e-9)
    # a positive torque accelerates the rod; the head lags behind the frame
    assert a.tip_compliance < 0


def test_full_and_reduced_share_the_modal_data():
    full, red = FullPendulum(SOFT), ReducedPendulum(SOFT)
    assert full.modal.f1 == pytest.approx(red.modal.f1, rel=1e-9)
    assert full.modal.tip_compliance == pytest.approx(red.modal.tip_compliance, rel=1e-9)


def test_rigid_fidelity_has_no_elasticity():
    r = RigidFidelity(SOFT, theta0=1.0)
    r.advance(0.5, 0.1, 0.04)
    assert r.tip_deflection() == 0.0 and r.root_strain() == 0.0
    assert r.modal.f1 == math.inf and r.modal.tip_compliance == 0.0


def test_tip_deflection_of_full_and_reduced_agree_in_a_swing():
    full = FullPendulum(SOFT, theta0=math.pi / 2)
    red = ReducedPendulum(SOFT, theta0=math.pi / 2, mesh=full.mesh)
    tips = []
    for _ in range(40):
        full.advance(0.0, 0.005, 0.005)
        red.advance(0.0, 0.005, 0.005)
        tips.append((full.tip_deflection(), red.tip_deflection()))
    tips = np.array(tips)
    peak = np.max(np.abs(tips[:, 0]))
    assert 3e-5 < peak < 7e-5                      # measured 4.9e-5 m
    # measured 0.154 of the peak with the stiffened 8-mode model on the rod-width mesh (0.091
    # before): the phase of the undamped first-mode vibration (docs/guide/fidelities.md)
    assert np.max(np.abs(tips[:, 0] - tips[:, 1])) <= 0.23 * peak


def test_torque_bends_the_root_and_the_gauge_reads_it():
    """Hanging at rest is symmetric: no bending; a held torque bends the rod at the root with the
    sign of the head's lag (both gauges see the same curvature)."""
    m = ReducedPendulum(SOFT)
    assert abs(m.root_strain()) < 1e-12 and abs(m.tip_deflection()) < 1e-12
    for _ in range(5):                             # 0.2 N m: within the model's validated range
        m.advance(0.2, 0.01, 0.01)
    assert -4e-6 < m.tip_deflection() < -2e-6      # measured −2.86e-6 m after 0.05 s
    assert 4e-4 < abs(m.root_strain()) < 7e-4      # measured 5.39e-4
