"""Driver of tests/test_fmu_accuracy.py: theta_tol from the experiment's tolerance, the explicit
parameter winning, the error estimate, and a tolerance the steel body cannot keep."""
import math

from fmpy import simulate_fmu

from fmu_instance import Instance, extracted


def tolerance(fmu):
    out = {}
    for name, tol, params in (("undefined", None, {}), ("from tolerance", 1e-6, {}),
                              ("explicit wins", 1e-6, {"theta_tol": 3e-5})):
        inst = Instance(fmu, name.replace(" ", "_"))
        status = inst.init(tolerance=tol, stop_time=0.5, fidelity="full", maxh=0.06,
                           theta0=1.0, **params)
        out[name] = {"init": status, "theta_tol_used": inst.get("theta_tol_used")}
        inst.run(0.0, 0.01, 20)
        out[name]["error_estimate"] = inst.get("error_estimate")
        out[name]["errors"] = inst.errors()
        inst.free()
    return out


def steel_at(fmu, relative_tolerance):
    """simulate_fmu of the steel swing (default mesh, full) at the given relative tolerance:
    the rows it returned and the FMU's log."""
    log = []
    res = simulate_fmu(extracted(fmu), start_values={"fidelity": "full", "theta0": 1.0},
                       stop_time=0.5, output_interval=0.01, relative_tolerance=relative_tolerance,
                       output=["theta", "error_estimate", "theta_tol_used"],
                       logger=lambda *a: log.append(a[-1].decode() if isinstance(a[-1], bytes)
                                                    else str(a[-1])), debug_logging=True)
    return {"t_end": float(res["time"][-1]), "estimate": float(res["error_estimate"][-1]),
            "theta_tol_used": float(res["theta_tol_used"][-1]) if len(res) else math.nan,
            "log": [m for m in log if "discard" in m.lower() or "refus" in m.lower()
                    or "initialization failed" in m][-3:]}
