"""The FMU's mass properties m [kg], I [kg m²], ℓ [m]: calculated parameters of its mesh.

They are what a model-based controller needs for the rigid model of exactly this body
(`controllers.plants.FMUPlant.rigid_properties()` reads them). The reference is
`RigidProperties.from_mesh` on the same parameters in this process: the same mesh generator and
quadrature, so agreement is to round-off (rtol 1e-12), not to a discretization error.
"""
import math

import pytest

from fmu_helpers import FIDELITIES, run_fmu

NAMES = ("mass", "inertia", "l_com")


def _reference(**params):
    from fmu_pendulum import PendulumParams
    from fmu_pendulum.geometry import make_mesh
    from fmu_pendulum.rigid import RigidProperties

    p = PendulumParams(**params)
    props = RigidProperties.from_mesh(make_mesh(p), p)
    return [props.mass, props.inertia, props.l_com]


@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_mass_properties_of_the_mesh_in_and_after_initialization(fidelity):
    res = run_fmu(f"""
        fmu = Instance(FMU)
        fmu.fmu.setupExperiment(startTime=0.0)
        fmu.fmu.enterInitializationMode()
        fmu.set(maxh=0.06, fidelity={fidelity!r})
        result["init_mode"] = fmu.get("mass", "inertia", "l_com")
        rho = fmu.get("rho")
        fmu.set(rho=2 * rho)  # a parameter change in initialization mode is seen
        result["heavier"] = fmu.get("mass", "inertia", "l_com")
        fmu.set(rho=rho)
        fmu.fmu.exitInitializationMode()
        result["after_init"] = fmu.get("mass", "inertia", "l_com")
        fmu.run(0.3, 0.01, 3)
        result["after_steps"] = fmu.get("mass", "inertia", "l_com")  # fixed: they do not move
        result["errors"] = fmu.errors()
        fmu.free()
    """)
    ref = _reference(maxh=0.06)
    assert res["errors"] == []
    for key in ("init_mode", "after_init", "after_steps"):
        assert res[key] == pytest.approx(ref, rel=1e-12, abs=0), key
    m2, i2, l2 = res["heavier"]
    assert m2 == pytest.approx(2 * ref[0], rel=1e-12) and i2 == pytest.approx(2 * ref[1], rel=1e-12)
    assert l2 == pytest.approx(ref[2], rel=1e-12)  # uniform density: same centre of mass


def test_mass_properties_follow_the_geometry_and_survive_bad_values():
    """A longer pendulum moves the centre of mass out; an invalid parameter set in
    initialization mode gives NaN with a Warning (never a crash), and the FMU still
    initializes once the value is corrected."""
    res = run_fmu("""
        fmu = Instance(FMU)
        fmu.fmu.setupExperiment(startTime=0.0)
        fmu.fmu.enterInitializationMode()
        fmu.set(maxh=0.06, l_center=0.3)
        result["long"] = fmu.get("mass", "inertia", "l_com")
        fmu.set(nu=0.5)
        n = len(fmu.log)
        result["bad"] = fmu.get("mass")
        result["bad_log"] = fmu.log[n:]
        fmu.set(nu=0.3)
        result["exit"] = fmu.status(fmu.fmu.exitInitializationMode)[0]
        result["after"] = fmu.get("mass", "inertia", "l_com")
        result["step"] = fmu.step(0.01, Mz=0.1)
        fmu.free()
    """)
    ref_long = _reference(maxh=0.06, l_center=0.3)
    assert res["long"] == pytest.approx(ref_long, rel=1e-12)
    assert res["long"][2] > _reference(maxh=0.06)[2]
    assert math.isnan(res["bad"])
    assert res["bad_log"][0][0] == 1 and "nu must lie in (-1, 0.5)" in res["bad_log"][0][1]
    assert res["exit"] == 0 and res["step"] == 0
    assert res["after"] == pytest.approx(ref_long, rel=1e-12)


def test_controller_plant_reads_the_fmu_mass_properties():
    """`FMUPlant.rigid_properties()` finds the names it looks for and uses the FMU's values:
    the mesh fallback is disabled in the driver, so a name mismatch would fail here."""
    res = run_fmu("""
        from controllers.plants import FMU_MASS_NAMES, FMUPlant
        plant = FMUPlant(FMU, parameters={"maxh": 0.06, "fidelity": "reduced"})
        plant.initialize()
        import fmu_pendulum.rigid as rigid_module

        def no_fallback(*args, **kwargs):
            raise AssertionError("rigid_properties integrated the mesh instead of reading the FMU")
        rigid_module.RigidProperties.from_mesh = no_fallback
        props = plant.rigid_properties()
        result["names"] = list(FMU_MASS_NAMES)
        result["props"] = [props.mass, props.inertia, props.l_com, props.g]
        result["direct"] = list(plant.get_real(list(FMU_MASS_NAMES)))
        result["module"] = rigid_module.__file__
        result["unzip"] = str(plant._unzipdir)
        plant.close()
    """)
    assert res["names"] == list(NAMES)
    assert res["props"][:3] == res["direct"]
    assert res["props"][:3] == pytest.approx(_reference(maxh=0.06), rel=1e-12)
    from fmu_pendulum import PendulumParams
    assert res["props"][3] == PendulumParams().g  # g_eff with gravity on
    assert res["module"].startswith(res["unzip"])  # the FMU's packaged copy, as the plant intends
