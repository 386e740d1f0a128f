"""Driver of tests/test_master.py: the co-simulation master around the built FMU."""
import math
import os
import signal

from controllers.cosim.master import run_closed_loop, write_csv
from controllers.design.pid import PID, bandwidth_from_torque_budget, place_pid
from controllers.cosim.fmu_plant import FMUPlant
from controllers.cosim.plants import RigidPlant

REF, H = math.pi / 2, 0.01


class NanAfter:
    """A controller gone wrong: the FMU must refuse, the master must stop cleanly."""
    dt = H

    def __init__(self):
        self.k = 0

    def update(self, r, th, om):
        self.k += 1
        return 0.3 if self.k < 5 else float("nan")


class SigintAt:
    """A user's Ctrl-C at the 4th controller update."""
    dt = H

    def __init__(self):
        self.k = 0

    def update(self, r, th, om):
        self.k += 1
        if self.k == 4:
            os.kill(os.getpid(), signal.SIGINT)
        return 0.3


def closed_loop(fmu, out_dir):
    """PID to π/2 (sub-sampled 2×) on the FMU (maxh 0.06) and on the rigid plant, 0.6 s, CSVs in
    out_dir; then a NaN controller and a Ctrl-C run."""
    out = {}
    plant = FMUPlant(fmu, {"maxh": 0.06})
    plant.initialize()
    import fmu_pendulum
    out["module"] = fmu_pendulum.__file__
    props = plant.rigid_properties()
    out["props"] = [props.mass, props.inertia, props.l_com, props.g]
    u_max = 3 * props.mass * props.g * props.l_com
    gains = place_pid(props, REF, bandwidth_from_torque_budget(props, 0.0, REF, u_max))
    res = run_closed_loop(plant, PID(gains, 2 * H, u_max), REF, 0.6, H, substeps=2)
    write_csv(os.path.join(out_dir, "fem.csv"), res.data)
    out["status"] = res.status
    ref = run_closed_loop(RigidPlant(props), PID(gains, 2 * H, u_max), REF, 0.6, H, substeps=2)
    write_csv(os.path.join(out_dir, "rigid.csv"), ref.data)
    res = run_closed_loop(FMUPlant(fmu, {"maxh": 0.06}), NanAfter(), REF, 0.2, H)
    out["nan"] = [res.status, res.message, len(res.data)]
    res = run_closed_loop(FMUPlant(fmu, {"maxh": 0.06}), SigintAt(), REF, 0.2, H)
    out["sigint"] = [res.status, len(res.data)]
    return out
