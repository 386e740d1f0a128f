"""Build dist/FEMPendulum.fmu (FMI 2.0 co-simulation, pythonfmu 0.7.0) from the fmu_pendulum package.

    python build_fmu.py [--dest DIR]

Only the package's *.py files are staged (no caches, no repository files), the slave module
fmu_pendulum/fmu_slave.py becomes the FMU's entry module, and the archive's file list is
checked against what the FMU may contain before the path is printed.
"""
from __future__ import annotations

import argparse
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
    if names != expected_files():
        raise RuntimeError(f"unexpected FMU content: extra {sorted(names - expected_files())}, "
                           f"missing {sorted(expected_files() - names)}")
    return Path(fmu)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dest", default=str(HERE / "dist"), help="output folder (default dist/)")
    args = ap.parse_args(argv)
    print(build(args.dest))


if __name__ == "__main__":
    main()
