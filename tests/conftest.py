"""Shared fixtures (FMPy's style: one conftest, session-scoped build).

`fmu_path` is the FMU built once per test session by build_fmu.py (in a subprocess, exactly as a
user would) into a session temp folder; every FMU test takes it instead of building its own.
"""
import pytest

from fmu_helpers import built_fmu


@pytest.fixture(scope="session")
def fmu_path() -> str:
    """Path of FEMPendulum.fmu built from this checkout's fmu_pendulum/ (once per session)."""
    return built_fmu()
