"""The FMU's mass properties m [kg], I [kg m²], ℓ [m]: calculated parameters of its mesh.

They are what a model-based controller needs for the rigid model of exactly this body
(`controllers.cosim.fmu_plant.FMUPlant.rigid_properties()` reads them). The reference is
`RigidProperties.from_mesh` on the same parameters in this process: the same mesh generator and
quadrature, so agreement is to round-off, not to a discretization error: measured bit-identical
(2026-12-15), so rtol 1e-15 (was 1e-12), ~5 ulp.
"""
import math

import pytest

from fmu_helpers import FIDELITIES, run_driver

NAMES = ("mass", "inertia", "l_com")


def _reference(**params):
    from fmu_pendulum import PendulumParams
    from fmu_pendulum.body.geometry import make_mesh
    from fmu_pendulum.rigid import RigidProperties

    p = PendulumParams(**params)
    props = RigidProperties.from_mesh(make_mesh(p), p)
    return [props.mass, props.inertia, props.l_com]


@pytest.mark.fmu_check("fmu_mass_properties.in_and_after_initialization")
@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_mass_properties_of_the_mesh_in_and_after_initialization(fmu_check, fidelity):
    res = fmu_check
    ref = _reference(maxh=0.06)
    assert res["errors"] == []
    for key in ("init_mode", "after_init", "after_steps"):
        assert res[key] == pytest.approx(ref, rel=1e-15, abs=0), key
    m2, i2, l2 = res["heavier"]
    assert m2 == pytest.approx(2 * ref[0], rel=1e-15) and i2 == pytest.approx(2 * ref[1], rel=1e-15)
    assert l2 == pytest.approx(ref[2], rel=1e-15)  # uniform density: same centre of mass


@pytest.mark.fmu_check("fmu_mass_properties.geometry_and_bad_values")
def test_mass_properties_follow_the_geometry_and_survive_bad_values(fmu_check):
    """A longer pendulum moves the centre of mass out; an invalid parameter set in
    initialization mode gives NaN with a Warning (never a crash), and the FMU still
    initializes once the value is corrected."""
    res = fmu_check
    ref_long = _reference(maxh=0.06, l_center=0.3)
    assert res["long"] == pytest.approx(ref_long, rel=1e-15)
    assert res["long"][2] > _reference(maxh=0.06)[2]
    assert math.isnan(res["bad"])
    assert res["bad_log"][0][0] == 1 and "nu must lie in (-1, 0.5)" in res["bad_log"][0][1]
    assert res["exit"] == 0 and res["step"] == 0
    assert res["after"] == pytest.approx(ref_long, rel=1e-15)


def test_controller_plant_reads_the_fmu_mass_properties(fmu_path):
    """`FMUPlant.rigid_properties()` finds the names it looks for and uses the FMU's values:
    the mesh fallback is disabled in the driver, so a name mismatch would fail here. A process
    of its own: the plant extracts and imports the FMU's copy itself, as a user's master does."""
    res = run_driver(fmu_path, "fmu_mass_properties.controller_plant")
    assert res["names"] == list(NAMES)
    assert res["props"][:3] == res["direct"]
    assert res["props"][:3] == pytest.approx(_reference(maxh=0.06), rel=1e-15)
    from fmu_pendulum import PendulumParams
    assert res["props"][3] == PendulumParams().g  # g_eff with gravity on
    assert res["module"].startswith(res["unzip"])  # the FMU's packaged copy, as the plant intends
