"""Build dist/FEMPendulum.fmu (FMI 2.0 co-simulation, pythonfmu 0.7.0) from the fmu_pendulum package.

    python build_fmu.py [--dest DIR]

Only the package's *.py files are staged (no caches, no repository files), the slave module
fmu_pendulum/fmu_slave.py becomes the FMU's entry module, and the archive's file list is
checked against what the FMU may contain before the path is printed: every module the entry
module reaches through package imports (e.g. fidelity -> reduced -> modes) must be in it.
"""
from __future__ import annotations

import argparse
import ast
import shutil
import tempfile
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
PACKAGE = HERE / "fmu_pendulum"
SLAVE = "fmu_slave.py"
MODEL = "FEMPendulum"
OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True,
           "canHandleVariableCommunicationStepSize": True}


def expected_files() -> set[str]:
    """Every path the .fmu must hold: the package, its entry module, pythonfmu, binaries."""
    import pythonfmu
    pyfmu = Path(pythonfmu.__file__).parent
    files = {"modelDescription.xml", "resources/slavemodule.txt", f"resources/{SLAVE}"}
    files |= {f"resources/fmu_pendulum/{p.name}" for p in PACKAGE.glob("*.py") if p.name != SLAVE}
    files |= {f"resources/pythonfmu/{p.name}" for p in pyfmu.glob("*.py")}
    for lib in (pyfmu / "resources" / "binaries").rglob("*"):
        if lib.suffix in (".so", ".dll", ".dylib"):
            files.add(f"binaries/{lib.parent.name}/{MODEL}{lib.suffix}")
    return files


def package_imports(module: Path) -> set[str]:
    """File names of the fmu_pendulum modules `module` imports (relative or absolute, also the
    lazy imports inside functions)."""
    names = set()
    for node in ast.walk(ast.parse(module.read_text(), str(module))):
        if isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if node.level == 1:
                parts = [mod] if mod else [a.name for a in node.names]  # from . import x
            elif mod == PACKAGE.name:
                parts = [a.name for a in node.names]                    # from fmu_pendulum import x
            elif mod.startswith(PACKAGE.name + "."):
                parts = [mod.split(".")[1]]
            else:
                continue
        elif isinstance(node, ast.Import):
            parts = [a.name.split(".")[1] for a in node.names
                     if a.name.startswith(PACKAGE.name + ".")]
        else:
            continue
        names |= {f"{p.split('.')[0]}.py" for p in parts}
    return names


def required_modules() -> set[str]:
    """Closure of the package imports from the entry module: what the FMU cannot run without."""
    seen, todo = set(), [SLAVE]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        path = PACKAGE / name
        if not path.is_file():
            raise RuntimeError(f"fmu_pendulum/{name} is imported by the FMU but does not exist")
        todo += sorted(package_imports(path) - seen)
    return seen


def build(dest: Path | str = HERE / "dist") -> Path:
    from pythonfmu import FmuBuilder

    dest = Path(dest).resolve()
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="fmu_stage_") as tmp:
        stage = Path(tmp) / "fmu_pendulum"
        stage.mkdir()
        for src in PACKAGE.glob("*.py"):
            shutil.copy2(src, stage)
        # passing the script's own folder makes pythonfmu ship it as resources/fmu_pendulum/
        fmu = FmuBuilder.build_FMU(stage / SLAVE, dest=dest / f"{MODEL}.fmu",
                                   project_files=[stage], **OPTIONS)
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
    expected = expected_files()
    if names != expected:
        raise RuntimeError(f"unexpected FMU content: extra {sorted(names - expected)}, "
                           f"missing {sorted(expected - names)}")
    packaged = {n.rsplit("/", 1)[1] for n in names if n.startswith("resources/fmu_pendulum/")}
    packaged.add(SLAVE)  # the entry module sits in resources/ itself
    missing = required_modules() - packaged
    if missing:
        raise RuntimeError(f"FMU lacks modules the model imports: {sorted(missing)}")
    return Path(fmu)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dest", default=str(HERE / "dist"), help="output folder (default dist/)")
    args = ap.parse_args(argv)
    print(build(args.dest))


if __name__ == "__main__":
    main()
