"""The FMU's variables, one table per kind: the slave (`fmu_slave`) registers them in this order
(their value references) and reads each through the model of `fidelity.make_model`."""
from __future__ import annotations

from pythonfmu import Boolean, Integer, Real, String

from . import fidelity
from .accuracy import DEFAULT_THETA_TOL
from .full.schemes import SCHEMES
from .params import PendulumParams

_P = PendulumParams()
# name: (type, default, unit, description); all fixed parameters, final at exitInitializationMode
PARAMETERS = {
    "fidelity": (String, fidelity.DEFAULT_FIDELITY, None,
                 "model fidelity: " + " | ".join(f"{f.name} ({f.summary})"
                                                 for f in reversed(fidelity.FIDELITIES.values()))
                 + "; all on the same mesh"),
    "theta_tol": (Real, DEFAULT_THETA_TOL, "rad",
                  "the largest |theta - converged theta| the run accepts; if not set, the "
                  "experiment's relative tolerance x 1 rad (fmi2SetupExperiment) when defined"),
    "Mz_max": (Real, 0.0, "N.m", "fidelity auto: bound of |Mz| over the run (0: unknown)"),
    "scheme": (String, fidelity.DEFAULT_SCHEME, None,
               "time integrator of the full model: " + " | ".join(SCHEMES) + " (auto: chosen "
               "per internal step; the documentation's physics page)"),
    "dt_max": (Real, fidelity.DEFAULT_DT_MAX, "s", "largest internal step"),
    "theta0": (Real, 0.0, "rad", "initial angle (0 = hanging down)"),
    "omega0": (Real, 0.0, "rad/s", "initial angular velocity"),
    "gravity": (Boolean, _P.gravity, None, "gravity on"),
    "follower": (Boolean, _P.follower, None, "torque applied as follower traction"),
    "g": (Real, _P.g, "m/s2", "gravitational acceleration"),
    "maxh": (Real, _P.maxh, "m", "global mesh size"),
    "order": (Integer, _P.order, None, "polynomial order of the finite elements (1..4)"),
    "max_dofs": (Integer, _P.max_dofs, None, "initialization refuses a mesh whose estimated "
                 "number of unknowns is larger (estimated before meshing)"),
    "E": (Real, _P.E, "Pa", "Young's modulus"),
    "nu": (Real, _P.nu, None, "Poisson ratio, in (-1, 0.5)"),
    "rho": (Real, _P.rho, "kg/m3", "density"),
    "thickness": (Real, _P.thickness, "m", "out-of-plane thickness"),
    "r_rod": (Real, _P.r_rod, "m", "half width of the rod"),
    "r_hole": (Real, _P.r_hole, "m", "radius of the hole in the head"),
    "r_head": (Real, _P.r_head, "m", "outer radius of the head"),
    "l_center": (Real, _P.l_center, "m", "pivot to head centre"),
    "damping_ratio": (Real, _P.damping_ratio, None, "structural damping: damping ratio of the "
                      "first elastic mode, in [0, 1]; stiffness-proportional (Kelvin-Voigt), so "
                      "higher modes are damped harder (0: undamped)"),
}
GEOMETRY_MATERIAL = ("gravity", "follower", "g", "maxh", "order", "max_dofs", "E", "nu", "rho",
                     "thickness", "damping_ratio", "r_rod", "r_hole", "r_head", "l_center")
# lazy outputs: computed on the first read after a state change, nothing otherwise
LAZY = {
    "alpha": ("rad/s2", "angular acceleration at the held torque",
              lambda m: m.alpha),
    "energy": ("J", "kinetic + strain + gravity energy",
               lambda m: m.energy()["total"]),
    "sigma_vm_max": ("Pa", "largest von Mises stress (NaN for the rigid fidelity)",
                     lambda m: m.max_von_mises()),
    "tip_deflection": ("m", "the head centre's elastic displacement normal to the body axis, in "
                       "the body frame; positive when the head leads the rotation (rigid: 0)",
                       lambda m: m.tip_deflection()),
    "root_strain": (None, "bending strain of a strain-gauge pair on the rod faces one rod width "
                    "below the hinge: half the difference of the axial Green-Lagrange strains, "
                    "positive when the +x face (body frame) is stretched (rigid: 0)",
                    lambda m: m.root_strain()),
    "energy_dissipated": ("J", "energy the structural damping dissipated since the start "
                          "(energy + energy_dissipated - the drive's work is conserved)",
                          lambda m: m.energy()["dissipated"]),
    "error_estimate": ("rad", "the model's estimate of |theta - converged theta| so far (a step "
                       "that would take it beyond theta_tol_used is discarded)",
                       lambda m: m.error_estimate),
}
# mass properties of the FMU's mesh (calculated parameters, fixed once the parameters are):
# what a model-based controller needs for the rigid model m, I, ℓ of exactly this body
MASS_PROPERTIES = {
    "mass": ("kg", "mass of the body (integrated over its mesh)"),
    "inertia": ("kg.m2", "moment of inertia about the pivot (integrated over the mesh)"),
    "l_com": ("m", "distance from the pivot to the centre of mass"),
}
# modal data of the same mesh (calculated parameters): a rigid + one-mode controller model,
# tip deflection d'' + (2 pi f1)^2 d = (2 pi f1)^2 tip_compliance Mz (modes.ModalProperties)
MODAL_PROPERTIES = {
    "f1": ("Hz", "first elastic frequency of the pinned body (rigid fidelity: +inf)"),
    "tip_compliance": ("m/(N.m)", "quasi-static tip deflection of the first mode per unit hinge "
                       "torque (rigid fidelity: 0)"),
    "damping_beta": ("s", "factor beta of the stiffness-proportional damping: mode i has the "
                     "damping ratio beta * 2 pi f_i / 2 (rigid fidelity: 0)"),
}
# what the run asks of θ (a calculated parameter, fixed once the parameters and the experiment are)
ACCURACY_PROPERTIES = {
    "theta_tol_used": ("rad", "theta_tol the run keeps: the parameter theta_tol if set, else the "
                       "experiment's relative tolerance x 1 rad if defined, else its default"),
}
# unit name -> exponents of the SI base units (FMI 2.0 BaseUnit attributes)
UNITS = {"rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1}, "rad/s2": {"rad": 1, "s": -2},
         "N.m": {"kg": 1, "m": 2, "s": -2}, "J": {"kg": 1, "m": 2, "s": -2},
         "Pa": {"kg": 1, "m": -1, "s": -2}, "s": {"s": 1}, "m": {"m": 1},
         "m/s2": {"m": 1, "s": -2}, "kg/m3": {"kg": 1, "m": -3}, "kg": {"kg": 1},
         "kg.m2": {"kg": 1, "m": 2}, "Hz": {"s": -1}, "m/(N.m)": {"kg": -1, "m": -1, "s": 2}}
