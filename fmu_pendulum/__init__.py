"""Deformable 2D pendulum (nonlinear FEM in NGSolve) driven by a hinge torque, packaged as an FMU."""
from .params import PendulumParams
from .rigid import RigidPendulum, RigidProperties
from .fem import FEMPendulum, FEMState, NewtonFailure, SolverOptions

__all__ = ["PendulumParams", "RigidPendulum", "RigidProperties", "FEMPendulum", "FEMState",
           "NewtonFailure", "SolverOptions"]
