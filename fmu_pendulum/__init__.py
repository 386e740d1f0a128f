"""Deformable 2D pendulum (nonlinear FEM in NGSolve) driven by a hinge torque, packaged as an FMU."""
from .params import PendulumParams
from .rigid import RigidPendulum, RigidProperties
from .errors import StepFailure
from .fem import FEMState, FullPendulum, NewtonFailure, SolverOptions

__all__ = ["PendulumParams", "RigidPendulum", "RigidProperties", "FullPendulum", "FEMState",
           "NewtonFailure", "SolverOptions", "StepFailure"]
