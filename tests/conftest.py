"""Shared fixtures (FMPy's style: one conftest, session-scoped build).

`fmu_path` is the FMU built once per test session by build_fmu.py (in a subprocess, exactly as a
user would) into a session temp folder; every FMU test takes it instead of building its own.

`fmu_check` is the result of the driver call a test names with its marker

    @pytest.mark.fmu_check("fmu_state.rollback")                  # kwargs: fidelity=<param>
    @pytest.mark.fmu_check("fmu_errors.step_failure", Mz=lambda f: TORQUE[f], timeout=60)
    @pytest.mark.fmu_check("fmu_state.corrupt_state", group="rigid")

The calls of one group run in ONE fresh driver process (`fmu_helpers.run_drivers`), started when
the first test of the group asks for its result: the group is the test's `fidelity` parameter
(which is also passed to the driver as `fidelity=`), else the marker's `group`, else "shared".
The batch holds the calls of every selected test of the group (deduplicated: tests naming the
same call share its result). Keyword values that are callables are called with the fidelity;
`timeout` [s] bounds the call (default 120). A call that raises fails only its own test, with its
traceback. A check that must see a process of its own (deserialize in a NEW process, the memory
of a process) calls `fmu_helpers.run_driver` instead.
"""
import json
import traceback

import pytest

from fmu_helpers import DriverCall, DriverError, built_fmu, run_drivers


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "fmu_check(driver, group=None, timeout=120, **kwargs): the driver call whose "
        "result the fmu_check fixture gives (tests/conftest.py)")


@pytest.fixture(scope="session")
def fmu_path() -> str:
    """Path of FEMPendulum.fmu built from this checkout's fmu_pendulum/ (once per session)."""
    return built_fmu()


def _call_of(item) -> tuple[str, DriverCall | DriverError] | None:
    """(group, call) of a test item's fmu_check marker, None without one; the call is the
    DriverError of a keyword callable that raised (that test's own failure)."""
    marker = item.get_closest_marker("fmu_check")
    if marker is None:
        return None
    (driver,) = marker.args
    kwargs = dict(marker.kwargs)
    group, timeout = kwargs.pop("group", None), kwargs.pop("timeout", 120)
    params = getattr(item, "callspec", None)
    fidelity = params.params.get("fidelity") if params else None
    if fidelity is not None:
        group = fidelity
        kwargs = {"fidelity": fidelity, **kwargs}
    try:
        kwargs = {k: v(fidelity) if callable(v) else v for k, v in kwargs.items()}
    except Exception:  # noqa: BLE001 - fails the test whose marker it is
        return group or "shared", DriverError(f"the arguments of {driver} for {item.nodeid} "
                                              f"failed:\n{traceback.format_exc()}")
    return group or "shared", DriverCall(driver, kwargs, timeout)


def _key(call: DriverCall) -> str:
    return json.dumps([call.driver, call.kwargs], sort_keys=True)


class FMUChecks:
    """The results of the fmu_check calls of a session's selected tests, one process per group,
    each run on first use."""

    def __init__(self, fmu: str, items):
        self.fmu, self.items, self.results = fmu, items, {}

    def result(self, item):
        group, call = _call_of(item)
        if isinstance(call, DriverError):
            return call
        if _key(call) not in self.results:
            self._run_group(group)
        return self.results[_key(call)]

    def _run_group(self, group: str):
        calls = {}
        for item in self.items:  # collection order: the batch is the same run after run
            spec = _call_of(item)
            if (spec and spec[0] == group and isinstance(spec[1], DriverCall)
                    and _key(spec[1]) not in self.results):
                calls.setdefault(_key(spec[1]), spec[1])
        for key, out in zip(calls, run_drivers(self.fmu, list(calls.values()))):
            self.results[key] = out


@pytest.fixture(scope="session")
def fmu_checks(fmu_path, request) -> FMUChecks:
    return FMUChecks(fmu_path, request.session.items)


@pytest.fixture
def fmu_check(fmu_checks, request) -> dict:
    """The result dict of this test's fmu_check call (module docstring)."""
    out = fmu_checks.result(request.node)
    if isinstance(out, DriverError):
        pytest.fail(str(out), pytrace=False)
    return out
