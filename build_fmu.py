"""Build dist/FEMPendulum.fmu (FMI 2.0 co-simulation, pythonfmu 0.7.0) from the fmu_pendulum package.

    python build_fmu.py [--dest DIR]

The package tree's *.py files are staged (no caches, no repository files), the slave module
fmu_pendulum/fmu_slave.py becomes the FMU's entry module, the FMU's Python requirements go to
resources/requirements.txt (what `pythonfmu deploy` installs into a host's Python), the user
guide's FMU page (docs/guide/fmu.rst, rendered by docutils) becomes documentation/index.html, and
the archive's file list is checked against what the FMU may contain before the path is printed:
every module the entry module reaches through package imports must be in it.
"""
from __future__ import annotations

import argparse
import ast
import re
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
# the distributions the FMU's modules import (pythonfmu itself is embedded in the FMU); their
# version specifiers are the project's own (pyproject.toml)
FMU_REQUIREMENTS = ("ngsolve", "numpy", "scipy", "threadpoolctl")
FMU_PAGE = HERE / "docs" / "guide" / "fmu.rst"


def package_files() -> list[Path]:
    """The package's modules, relative to its folder (the slave module included)."""
    return sorted(p.relative_to(PACKAGE) for p in PACKAGE.rglob("*.py")
                  if "__pycache__" not in p.parts)


def requirements() -> str:
    """resources/requirements.txt: FMU_REQUIREMENTS with pyproject.toml's specifiers."""
    text = (HERE / "pyproject.toml").read_text()
    deps = re.search(r"^dependencies\s*=\s*\[(.*?)^\]", text, re.S | re.M).group(1)
    specs = {re.split(r"[\[<>=!~ ]", d)[0]: d for d in re.findall(r'"([^"]+)"', deps)}
    missing = [n for n in FMU_REQUIREMENTS if n not in specs]
    if missing:
        raise RuntimeError(f"pyproject.toml does not list {missing}")
    return "".join(specs[n] + "\n" for n in FMU_REQUIREMENTS)


def documentation(folder: Path) -> Path:
    """documentation/index.html of the FMU (FMI 2.0 section 2.2.3): the guide's FMU page."""
    from docutils.core import publish_string
    html = publish_string(FMU_PAGE.read_text(), source_path=str(FMU_PAGE), writer_name="html5",
                          settings_overrides={"halt_level": 2, "report_level": 2,
                                              "embed_stylesheet": True})
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "index.html").write_bytes(html)
    return folder


def expected_files() -> set[str]:
    """Every path the .fmu must hold: the package, its entry module, pythonfmu, binaries."""
    import pythonfmu
    pyfmu = Path(pythonfmu.__file__).parent
    files = {"modelDescription.xml", "resources/slavemodule.txt", f"resources/{SLAVE}",
             "resources/requirements.txt", "documentation/index.html"}
    files |= {f"resources/fmu_pendulum/{p.as_posix()}" for p in package_files()
              if p.as_posix() != SLAVE}
    files |= {f"resources/pythonfmu/{p.name}" for p in pyfmu.glob("*.py")}
    for lib in (pyfmu / "resources" / "binaries").rglob("*"):
        if lib.suffix in (".so", ".dll", ".dylib"):
            files.add(f"binaries/{lib.parent.name}/{MODEL}{lib.suffix}")
    return files


def module_file(dotted: str) -> Path | None:
    """The file of a module of the package given by its dotted name, or None."""
    parts = dotted.split(".")
    if parts[0] != PACKAGE.name:
        return None
    base = PACKAGE.joinpath(*parts[1:])
    for cand in (base.with_suffix(".py"), base / "__init__.py"):
        if cand.is_file():
            return cand
    return None


def package_imports(path: Path) -> set[Path]:
    """The package's module files that the module at `path` imports (relative or absolute, also
    the lazy imports inside functions), with the packages' __init__ files on the way."""
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    package = list(rel.parts[:-1]) if rel.name != "__init__" else list(rel.parts[:-1])
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            names.add(mod)
            names |= {f"{mod}.{a.name}" for a in node.names}
        elif isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
    out = set()
    for name in names:
        parts = name.split(".")
        for k in range(1, len(parts) + 1):  # the packages on the way are imported too
            f = module_file(".".join(parts[:k]))
            if f is not None:
                out.add(f)
    return out


def required_modules() -> set[str]:
    """Closure of the package imports from the entry module: what the FMU cannot run without
    (paths relative to the package folder)."""
    seen, todo = set(), [PACKAGE / SLAVE]
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        todo += sorted(package_imports(path) - seen)
    return {p.relative_to(PACKAGE).as_posix() for p in seen}


def build(dest: Path | str = HERE / "dist") -> Path:
    """Build the FMU into the folder `dest`; returns the .fmu's path."""
    from pythonfmu import FmuBuilder

    dest = Path(dest).resolve()
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="fmu_stage_") as tmp:
        stage = Path(tmp) / "fmu_pendulum"
        for rel in package_files():
            (stage / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(PACKAGE / rel, stage / rel)
        req = Path(tmp) / "requirements.txt"
        req.write_text(requirements())
        # passing the script's own folder makes pythonfmu ship it as resources/fmu_pendulum/
        fmu = FmuBuilder.build_FMU(stage / SLAVE, dest=dest / f"{MODEL}.fmu",
                                   project_files=[stage, req],
                                   documentation_folder=documentation(Path(tmp) / "documentation"),
                                   **OPTIONS)
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
    expected = expected_files()
    if names != expected:
        raise RuntimeError(f"unexpected FMU content: extra {sorted(names - expected)}, "
                           f"missing {sorted(expected - names)}")
    packaged = {n[len("resources/fmu_pendulum/"):] for n in names
                if n.startswith("resources/fmu_pendulum/")}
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
