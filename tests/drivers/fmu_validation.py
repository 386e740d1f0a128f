"""Drivers of tests/test_fmu_validation.py: fmpy's validation, the model description, the
packaged copy."""
import sys

import fmpy
from fmpy.validation import validate_fmu

from fmu_instance import Instance


def validate(fmu):
    return {"problems": validate_fmu(fmu)}


def model_description(fmu):
    md = fmpy.read_model_description(fmu)
    cs = md.coSimulation
    return {"caps": [cs.modelIdentifier, cs.canHandleVariableCommunicationStepSize,
                     cs.canGetAndSetFMUstate, cs.canSerializeFMUstate],
            "vars": {v.name: [v.causality, v.variability, v.initial, v.type, v.unit, v.start]
                     for v in md.modelVariables}}


def packaged_copy(fmu, fidelity):
    """One step; the files of every fmu_pendulum module loaded, and the extraction folder."""
    inst = Instance(fmu)
    result = {"init": inst.init(maxh=0.06, gravity=False, fidelity=fidelity)}
    result["step"] = inst.step(0.01, Mz=0.2)
    result["theta"] = inst.get("theta")
    import fmu_pendulum
    import fmu_slave
    result["files"] = [fmu_pendulum.__file__, fmu_slave.__file__] + sorted(
        m.__file__ for n, m in sys.modules.items() if n.startswith("fmu_pendulum."))
    result["unzip"] = str(inst.fmu.unzipDirectory)
    inst.free()
    return result
