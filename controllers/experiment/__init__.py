"""The main job: closed-loop torque control of the FEM pendulum FMU, FEM vs rigid loop.

    python -m controllers.experiment            # the default experiment (see --help)

For each controller: load dist/FEMPendulum.fmu (built by build_fmu.py if missing or older than the
sources) through fmpy, read the pendulum's mass properties m, I, ℓ of the FMU's own mesh, design
the controller from them (`controllers.design.defaults`: PID by pole placement, LQR by Bryson's
rule, the shaped LQR), and run it in closed loop, gravity on, from θ = 0 to θ_ref = π/2 and
holding there. The same controller then runs in the same master against the rigid ODE with the
same m, I, ℓ (the monolithic-style reference), and the torque recorded in the FEM loop is replayed
open-loop into the rigid ODE (zero-order hold) to check the plant in the loop.

Writes <out>/closed_loop.csv (time first, one column per signal and run) and <out>/closed_loop.png
and prints the metrics table. Exit status: 0 done, 1 a run failed (FMU refused a step), 2 bad
input, 130 Ctrl-C (partial results are still written).

Modules: `cli` (the command line), `run` (one controller's runs, the whole experiment), `report`
(the CSV, the figure, the table, the checks), `flexible` (tip metrics, FMU replay and checks of
the flexible scenes), `metrics` (step metrics and the table), `plotting` (the figures). The
scenes are `pendulum_lab.scenes.EXPERIMENT`.
"""
