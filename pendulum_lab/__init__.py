"""Scenes, the tutorial baseline and analysis helpers shared by the tests, the benchmarks and the
closed-loop experiment (`pendulum_lab.scenes` is the one registry of named scenes).

Not part of the FMU: `build_fmu.py` packages `fmu_pendulum/` only, so nothing here is shipped.
"""
