"""Driver of the golden-output test (tests/test_fmu_reference.py) and of its generator
(tests/resources/make_references.py): both run the FMU through this one function, so a reference
is what the test will reproduce, not a second implementation of the run."""
import csv

import fmpy
import numpy as np

from fmu_instance import extracted


def read_table(path):
    """A CSV with '#' comment lines and a header row, as {column: list of floats}."""
    with open(path, newline="") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    names = rows[0]
    return {n: [float(r[i]) for r in rows[1:]] for i, n in enumerate(names)}


def simulate(fmu, input_csv, start_values, stop_time, H, outputs, fidelity=None):
    """fmpy.simulate_fmu on the signal of `input_csv` (columns time, Mz; a repeated time is a
    step), output every H (the communication step); every output column as a list. `fidelity`,
    when given, must be the one of start_values (the test's parameter against its settings)."""
    if fidelity is not None and start_values.get("fidelity") != fidelity:
        raise ValueError(f"start_values run fidelity {start_values.get('fidelity')!r}, "
                         f"not {fidelity!r}")
    table = read_table(input_csv)
    signal = np.array(list(zip(table["time"], table["Mz"])),
                      dtype=[("time", np.float64), ("Mz", np.float64)])
    res = fmpy.simulate_fmu(extracted(fmu), start_values=start_values, input=signal,
                            stop_time=stop_time, output_interval=H, output=list(outputs))
    return {name: res[name].tolist() for name in ("time", *outputs)}
