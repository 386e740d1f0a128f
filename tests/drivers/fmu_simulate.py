"""Drivers of tests/test_fmu_simulate.py: fmpy.simulate_fmu against a hand-written master."""
import fmpy
import numpy as np

from fmu_instance import Instance, extracted


def input_signal(fmu):
    """Mz = 0.2 N m until 0.105 s, then −0.2, through simulate_fmu (gets the extracted folder
    the hand loop uses, see fmu_instance.extracted), and the same held inputs by hand. The hand
    loop takes each input from fmpy's own interpolation (after_event, as simulate_fmu applies it
    before each doStep): between two equal samples it is not always the sample (0.2 at t = 0.09
    comes out as 0.2 + 1 ulp on an AVX2 machine), so a literal 0.2 would be a different call."""
    signal = np.array([(0.0, 0.2), (0.105, 0.2), (0.105, -0.2), (0.3, -0.2)],
                      dtype=[("time", np.float64), ("Mz", np.float64)])
    out = fmpy.simulate_fmu(extracted(fmu), start_values={"maxh": 0.06}, input=signal,
                            stop_time=0.2, output_interval=0.01,
                            output=["theta", "omega", "energy"])
    result = {"sim": [out["time"].tolist(), out["theta"].tolist(), out["omega"].tolist(),
                      out["energy"].tolist()]}
    f = Instance(fmu)
    assert f.init(maxh=0.06) == 0
    grid = out["time"]
    manual = [f.get("theta")]
    for t0, t1 in zip(grid[:-1], grid[1:]):
        Mz = float(fmpy.simulation.Input.interpolate(time=t0, t=signal["time"],
                                                     table=signal["Mz"][None, :],
                                                     after_event=True)[0][0])
        assert f.step(t1 - t0, Mz=Mz, t=t0) == 0, f.log
        manual.append(f.get("theta"))
    result["manual"] = manual
    f.free()
    return result
