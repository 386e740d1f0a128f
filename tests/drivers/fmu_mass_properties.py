"""Drivers of tests/test_fmu_mass_properties.py: the calculated parameters mass, inertia, l_com."""
from fmu_instance import Instance

NAMES = ("mass", "inertia", "l_com")


def in_and_after_initialization(fmu, fidelity):
    inst = Instance(fmu)
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.set(maxh=0.06, fidelity=fidelity)
    result = {"init_mode": inst.get(*NAMES)}
    rho = inst.get("rho")
    inst.set(rho=2 * rho)  # a parameter change in initialization mode is seen
    result["heavier"] = inst.get(*NAMES)
    inst.set(rho=rho)
    inst.fmu.exitInitializationMode()
    result["after_init"] = inst.get(*NAMES)
    inst.run(0.3, 0.01, 3)
    result["after_steps"] = inst.get(*NAMES)  # fixed: they do not move
    result["errors"] = inst.errors()
    inst.free()
    return result


def geometry_and_bad_values(fmu):
    inst = Instance(fmu)
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    inst.set(maxh=0.06, l_center=0.3)
    result = {"long": inst.get(*NAMES)}
    inst.set(nu=0.5)
    n = len(inst.log)
    result["bad"] = inst.get("mass")
    result["bad_log"] = inst.log[n:]
    inst.set(nu=0.3)
    result["exit"] = inst.status(inst.fmu.exitInitializationMode)[0]
    result["after"] = inst.get(*NAMES)
    result["step"] = inst.step(0.01, Mz=0.1)
    inst.free()
    return result


def controller_plant(fmu):
    """`FMUPlant.rigid_properties()` with the mesh fallback disabled."""
    from controllers.cosim.fmu_plant import FMU_MASS_NAMES, FMUPlant
    plant = FMUPlant(fmu, parameters={"maxh": 0.06, "fidelity": "reduced"})
    plant.initialize()
    import fmu_pendulum.rigid as rigid_module

    def no_fallback(*args, **kwargs):
        raise AssertionError("rigid_properties integrated the mesh instead of reading the FMU")
    rigid_module.RigidProperties.from_mesh = no_fallback
    props = plant.rigid_properties()
    result = {"names": list(FMU_MASS_NAMES),
              "props": [props.mass, props.inertia, props.l_com, props.g],
              "direct": list(plant.get_real(list(FMU_MASS_NAMES))),
              "module": rigid_module.__file__, "unzip": str(plant._unzipdir)}
    plant.close()
    return result
