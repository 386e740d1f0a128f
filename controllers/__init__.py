"""Closed-loop control of the FEM pendulum FMU.

Subpackages, by concept:

* `controllers.design`: the controllers and their design from the pendulum's data: PID by pole
  placement, LQR by Bryson's rule, the LQR with a moving-average input shaper, loop margins, the
  shared discretisation, and the catalogue of default designs (`controllers.design.defaults`).
* `controllers.cosim`: co-simulation: the plants (the FMU through fmpy, the rigid ODE), the
  fixed-step master and its CSV, and building the FMU.
* `controllers.experiment`: the main job, ``python -m controllers.experiment``.
* `controllers.sweep`: many experiments on Dask, ``python -m controllers.sweep``.

The scenes of the experiment are in `pendulum_lab.scenes` (group ``experiment``).
"""
