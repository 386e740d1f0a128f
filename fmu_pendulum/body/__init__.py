"""The body on its reference configuration: geometry and mesh, material, operators and loads,
quadrature, rigid rotations of coefficient vectors, beam estimates, normal modes and the field
outputs every FEM fidelity shares. Importing it pins NGSolve and BLAS to one thread."""
from .. import threads

threads.pin()
