"""Shared fixtures (FMPy's style: one conftest, session-scoped build).

`fmu_path` is the FMU built once per test session by build_fmu.py (in a subprocess, exactly as a
user would) into a session temp folder; every FMU test takes it instead of building its own.
"""
import pytest

from fmu_helpers import build_fmu


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory) -> str:
    """Path of FEMPendulum.fmu built from this checkout's fmu_pendulum/."""
    return build_fmu(tmp_path_factory.mktemp("fmu_build"))
