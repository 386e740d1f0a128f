"""Deformable 2D pendulum (nonlinear FEM in NGSolve) driven by a hinge torque, packaged as an FMU.

The package is arranged by concept:

* `fmu_pendulum.params`, `sizing`, `errors`, `stepping`: parameters and their one check, the
  problem-size estimate, the exceptions, the step rules every fidelity shares;
* `fmu_pendulum.fidelity`: the registry of model fidelities (the protocol the FMU relies on);
* `fmu_pendulum.body`: geometry, mesh, material, operators and field outputs of the body;
* `fmu_pendulum.full`, `reduced`, `rigid`, `auto`: the fidelities;
* `fmu_pendulum.state_codec`, `fmu_slave`: the FMU's state serialization and its FMI face.

The names below are imported lazily, so ``import fmu_pendulum.params`` does not load NGSolve.
"""
from __future__ import annotations

import importlib

_EXPORTS = {
    "PendulumParams": "fmu_pendulum.params",
    "StepFailure": "fmu_pendulum.errors",
    "make_model": "fmu_pendulum.fidelity",
    "RigidPendulum": "fmu_pendulum.rigid",
    "RigidProperties": "fmu_pendulum.rigid",
    "FullPendulum": "fmu_pendulum.full.model",
    "FEMState": "fmu_pendulum.full.model",
    "NewtonFailure": "fmu_pendulum.full.newton",
    "SolverOptions": "fmu_pendulum.full.options",
    "ReducedPendulum": "fmu_pendulum.reduced.model",
    "AutoPendulum": "fmu_pendulum.auto.model",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'fmu_pendulum' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + __all__)
