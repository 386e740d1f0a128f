"""The reduced step's shared eigenbases (fmu_pendulum/reduced/bases.py): the neglected coupling is
within the bound a cell admits, the step in shared bases follows the step in the exact basis of
every half step, and what the cache holds changes no bit."""
import math

import numpy as np
import pytest

from fmu_pendulum import PendulumParams
from fmu_pendulum.reduced.model import ReducedPendulum

H = 1e-3


@pytest.fixture(scope="module")
def steel():
    return ReducedPendulum(PendulumParams(maxh=0.06), theta0=math.pi / 2)


def run(red, n=1000):
    """θ and the tip deflection after each of n steps of H under 0.3 sin(2π t) N m from reset."""
    red.reset()
    out = []
    for k in range(n):
        red.advance(0.3 * math.sin(2 * math.pi * k * H), H, 0.04)
        out.append((red.theta, red.tip_deflection()))
    return np.array(out)


def test_the_neglected_coupling_is_within_the_bound(steel):
    """At points a grid cell admits, the off-diagonal rest E of K in the cell's basis has
    ‖E‖₂ ≤ b and K's eigenvalues are within b²/(δ − 2b) of the cell's λ̃ (Kato–Temple), b and δ
    from the cell's bound at that point (bases.py), up to the round-off of forming K (1e-14 ‖K‖)."""
    bases, m, rng = steel._bases, steel.m, np.random.default_rng(0)
    cell = bases._grid_cell((1, 1))[0]
    om2_g, s_g, c_g = cell.ref
    th_g = math.atan2(s_g, c_g)
    r, nc, nx, ny, dc, dx, dy, gap = cell.bound
    checked = 0
    for _ in range(50):
        th = th_g + rng.uniform(-0.5, 0.5) * bases.d_theta
        om2 = max(0.0, om2_g + rng.uniform(-0.5, 0.5) * bases.d_om2)
        s, c = math.sin(th), math.cos(th)
        if bases.cell(th, s, c, om2) is not cell:
            continue
        checked += 1
        K = (np.array((1.0, om2, s, c)) @ bases._K).reshape(m, m)
        round_off = 1e-14 * np.linalg.norm(K, 2)
        Kh = cell.V.T @ K @ cell.V
        lam_cell = cell.LF[:m, :4] @ (1.0, om2, s, c)
        d_om2, d_s, d_c = abs(om2 - om2_g), abs(s - s_g), abs(c - c_g)
        b = r + nc * d_om2 + nx * d_s + ny * d_c
        delta = gap - 2.0 * (dc * d_om2 + dx * d_s + dy * d_c)
        assert np.linalg.norm(Kh - np.diag(np.diag(Kh)), 2) <= b + round_off
        assert np.max(np.abs(np.diag(Kh) - lam_cell)) <= round_off
        assert np.max(np.abs(np.linalg.eigvalsh(K) - np.sort(lam_cell))) <= \
            b * b / (delta - 2.0 * b) + round_off
    assert checked >= 10


def test_shared_bases_follow_the_exact_basis(steel):
    """Steel (coarse mesh) released from π/2 under 0.3 sin(2π t) N m, 1 s at H = 1 ms: with the
    shared bases (7 computed, measured) against the exact basis of every half step (2000), θ
    within 3e-13 rad (measured 6.9e-14) and the tip deflection within 1e-5 of its peak
    (measured 3.2e-6; bases.py bounds it by a relative TOLERANCE δ/λ₁ = 3e-4)."""
    bases = steel._bases
    before = bases.builds
    shared = run(steel)
    assert bases.builds - before <= 20
    try:
        bases.cached = False
        exact = run(steel)
    finally:
        bases.cached = True
    assert np.max(np.abs(shared[:, 0] - exact[:, 0])) < 3e-13
    peak = np.max(np.abs(exact[:, 1]))
    assert np.max(np.abs(shared[:, 1] - exact[:, 1])) < 1e-5 * peak


def test_what_the_cache_holds_changes_no_bit(steel):
    """The continuation of a state is the same bit for bit with the cells computed anew: every
    cell is a function of its grid point alone."""
    run(steel, 300)
    state = steel.get_state()
    warm = run_from(steel, state)
    steel._bases._cells.clear()
    cold = run_from(steel, state)
    assert np.array_equal(warm, cold)


def run_from(red, state, n=300):
    red.set_state(state)
    out = []
    for k in range(n):
        red.advance(0.2 * math.cos(2 * math.pi * k * H), H, 0.04)
        out.append((red.theta, red.omega, red.tip_deflection()))
    return np.array(out)
