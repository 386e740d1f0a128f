"""A second, independent importer: OSP libcosim (libcosimpy) runs the same FMU.

libcosim counts time in integer nanoseconds and derives each step size from differences of
those, so its step sizes can differ from fmpy's 0.01 in the last bit. Measured over the 15 steps:
max |Δθ| 1.9e-16 rad, max |Δω| 1.1e-15 rad/s; bounds 3x that, round-off (were 1e-12 and 1e-10).
"""
import pytest

from fmu_helpers import run_driver

pytest.importorskip("libcosimpy")


def test_libcosim_runs_the_fmu_with_the_same_theta_as_fmpy(fmu_path):
    res = run_driver(fmu_path, "fmu_libcosim.cosim_vs_fmpy")
    assert res["time"] == 150_000_000
    print("max|Δθ|", max(abs(c[0] - f[0]) for c, f in zip(res["cosim"], res["fmpy"])),
          "max|Δω|", max(abs(c[1] - f[1]) for c, f in zip(res["cosim"], res["fmpy"])))
    for (th_c, om_c), (th_f, om_f) in zip(res["cosim"], res["fmpy"]):
        assert abs(th_c - th_f) <= 6e-16
        assert abs(om_c - om_f) <= 3.5e-15
    assert res["cosim"][0][0] != res["cosim"][-1][0]
