"""The built FMU is a valid FMI 2.0 co-simulation FMU holding the package and nothing else."""
import zipfile

import pytest

from fmu_pendulum import fidelity as fidelity_mod

from fmu_helpers import FIDELITIES


@pytest.mark.fmu_check("fmu_validation.validate")
def test_validate_fmu_reports_no_problems(fmu_check):
    res = fmu_check
    assert res["problems"] == []


@pytest.mark.fmu_check("fmu_validation.model_description")
def test_model_description_declares_interface_and_capabilities(fmu_check):
    res = fmu_check
    assert res["caps"] == ["FEMPendulum", True, True, True]
    v = res["vars"]
    assert v["Mz"][:2] == ["input", "continuous"] and v["Mz"][4:] == ["N.m", "0"]
    assert v["theta"][:5] == ["output", "continuous", "exact", "Real", "rad"]
    assert v["omega"][:5] == ["output", "continuous", "exact", "Real", "rad/s"]
    for name, unit in (("alpha", "rad/s2"), ("energy", "J"), ("sigma_vm_max", "Pa")):
        assert v[name][:5] == ["output", "continuous", "calculated", "Real", unit]
    for name, unit in (("theta0", "rad"), ("omega0", "rad/s"), ("maxh", "m"), ("dt_max", "s"),
                       ("E", "Pa"), ("rho", "kg/m3"), ("thickness", "m"), ("r_rod", "m"),
                       ("r_hole", "m"), ("r_head", "m"), ("l_center", "m")):
        assert v[name][:2] == ["parameter", "fixed"] and v[name][3:5] == ["Real", unit], name
    assert v["nu"][3] == "Real"
    assert v["gravity"][3:] == ["Boolean", None, "true"]
    assert v["follower"][3:] == ["Boolean", None, "true"]
    assert v["order"][3] == "Integer"
    assert v["scheme"][3:] == ["String", None, fidelity_mod.DEFAULT_SCHEME]
    assert v["fidelity"][3:] == ["String", None, fidelity_mod.DEFAULT_FIDELITY]
    assert float(v["dt_max"][5]) == fidelity_mod.DEFAULT_DT_MAX
    for name, unit in (("mass", "kg"), ("inertia", "kg.m2"), ("l_com", "m")):
        assert v[name] == ["calculatedParameter", "fixed", "calculated", "Real", unit, None], name


def test_archive_holds_only_the_package_pythonfmu_and_binaries(fmu_path):
    with zipfile.ZipFile(fmu_path) as z:
        names = z.namelist()
    assert "resources/fmu_slave.py" in names
    assert "resources/fmu_pendulum/full/model.py" in names
    assert "resources/fmu_pendulum/fidelity.py" in names
    assert "resources/fmu_pendulum/reduced/model.py" in names  # fidelity="reduced" and its modes
    assert "resources/fmu_pendulum/body/modes.py" in names
    allowed = ("resources/fmu_pendulum/", "resources/pythonfmu/", "binaries/")
    extra = [n for n in names if not n.startswith(allowed)
             and n not in ("modelDescription.xml", "resources/slavemodule.txt",
                           "resources/fmu_slave.py", "resources/requirements.txt",
                           "documentation/index.html")]
    assert extra == []
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]
    assert not [n for n in names if n.startswith("resources/") and not n.endswith((".py", ".txt"))]
    with zipfile.ZipFile(fmu_path) as z:   # FMI 2.0 2.2.3: the FMU's documentation entry point
        page = z.read("documentation/index.html").decode()
    assert page.startswith("<!DOCTYPE html>") and "fidelity" in page and "Mz" in page


@pytest.mark.fmu_check("fmu_validation.packaged_copy")
@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_fresh_process_runs_the_packaged_copy(fmu_check, fidelity):
    """One step in a fresh process; the model modules come from the FMU's resources."""
    res = fmu_check
    assert res["init"] == 0 and res["step"] == 0
    assert res["theta"] > 0
    for f in res["files"]:
        assert f.startswith(res["unzip"]), f
    assert any(f.endswith("fmu_pendulum/reduced/model.py") for f in res["files"])  # eagerly


def test_build_requires_every_module_the_fmu_imports(fmu_path):
    """build_fmu.py refuses an archive that lacks a module reachable from the entry module,
    lazy imports inside functions included (fidelity.py imports reduced/model.py only in its
    factory, reduced/model.py imports body/modes.py), and the packages on the way."""
    import importlib.util

    from fmu_helpers import REPO
    spec = importlib.util.spec_from_file_location("build_fmu", REPO / "build_fmu.py")
    build_fmu = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(build_fmu)
    pkg = REPO / "fmu_pendulum"
    assert {pkg / "reduced" / "model.py", pkg / "reduced" / "__init__.py"} <= \
        build_fmu.package_imports(pkg / "fidelity.py")
    required = build_fmu.required_modules()
    assert {"fmu_slave.py", "fidelity.py", "full/model.py", "reduced/model.py", "body/modes.py",
            "body/operators.py", "body/__init__.py", "threads.py", "rigid.py",
            "params.py"} <= required
    with zipfile.ZipFile(fmu_path) as z:
        packaged = {n[len("resources/fmu_pendulum/"):] for n in z.namelist()
                    if n.startswith("resources/fmu_pendulum/")}
        assert z.read("resources/requirements.txt").decode().splitlines()[0] == \
            "ngsolve==6.2.2608"
    assert required - {"fmu_slave.py"} <= packaged
