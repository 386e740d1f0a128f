"""Scenes, the tutorial baseline and analysis helpers shared by the tests and the benchmarks.

Not part of the FMU: `build_fmu.py` packages `fmu_pendulum/` only, so nothing here is shipped.
"""
