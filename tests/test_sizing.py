"""Issue 10: the mesh follows the rod's width, and the problem size is estimated before meshing.

Measured (the cases below plus maxh 0.0075 and 0.005, benchmarks/results/init_cost.csv): the
estimate of fmu_pendulum/sizing.py is 0.94–1.25 × the real dof count over geometries, sizes and
orders 1–4 (the largest overestimate on the coarsest thin-rod mesh, r_rod 2 mm at maxh 0.12),
so the test allows 1.35× either way. The size check in validate() takes ~30 ms.
"""
import time

import pytest
from ngsolve import VectorH1

from fmu_pendulum import PendulumParams
from fmu_pendulum.body.geometry import make_mesh
from fmu_pendulum.sizing import MAX_ORDER, estimate, local_sizes

CASES = [dict(), dict(maxh=0.06), dict(maxh=0.12), dict(maxh=0.015), dict(r_rod=0.004),
         dict(r_rod=0.002), dict(r_rod=0.001), dict(r_rod=0.025), dict(order=1), dict(order=3),
         dict(order=4), dict(r_rod=0.002, maxh=0.12), dict(l_center=0.5),
         dict(r_head=0.1, r_hole=0.02, l_center=0.3)]


def _dofs(p):
    return VectorH1(make_mesh(p), order=p.order).ndof + 2


@pytest.mark.parametrize("kw", CASES, ids=lambda kw: ",".join(f"{k}={v}" for k, v in kw.items())
                         or "default")
def test_estimate_within_a_factor_of_the_real_mesh(kw):
    p = PendulumParams(max_dofs=10 ** 6, **kw)
    ratio = estimate(p).dofs / _dofs(p)
    assert 1 / 1.35 < ratio < 1.35, ratio


def test_thin_rod_costs_about_what_the_default_does():
    """The old tutorial ratios gave 81,298 dofs at r_rod = 2 mm against 4,898 (16.6×); the
    rod-width sizes give 6,408 against 4,512 (1.42×). Bound 2×."""
    assert _dofs(PendulumParams(r_rod=0.002)) < 2 * _dofs(PendulumParams())


def test_rod_has_two_elements_across_and_hinge_four_segments():
    for r_rod in (0.015, 0.004, 0.002):
        p = PendulumParams(r_rod=r_rod)
        h = local_sizes(p)
        assert h.rod == pytest.approx(r_rod) and h.hinge == pytest.approx(r_rod / 2)
        mesh = make_mesh(p)
        hinge = [el for el in mesh.Elements(mesh.Boundaries("rotation").VB())
                 if mesh.Boundaries("rotation").Mask()[el.index]]
        assert len(hinge) >= 4


def test_oversized_and_absurd_sets_are_refused_before_meshing():
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"about 7\.\d+e\+05 dofs .* max_dofs = 12000"):
        PendulumParams(maxh=0.001).validate()
    with pytest.raises(ValueError, match="order must be <= 4"):
        PendulumParams(order=12).validate()
    with pytest.raises(ValueError, match="max_dofs must be an integer >= 1"):
        PendulumParams(max_dofs=0).validate()
    with pytest.raises(ValueError, match="more than max_dofs = 1000"):
        PendulumParams(max_dofs=1000).validate()
    with pytest.raises(ValueError, match="more than max_dofs = 12000"):
        PendulumParams(order=4).validate()   # 17,206 dofs: the reduced model needs 2.6 GB
    assert time.perf_counter() - t0 < 1.0
    assert MAX_ORDER == 4
    PendulumParams(order=4, maxh=0.045).validate()
    PendulumParams(order=3).validate()
