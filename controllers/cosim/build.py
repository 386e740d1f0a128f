"""The FMU file the commands run: dist/FEMPendulum.fmu, built by build_fmu.py when it is missing or
older than its sources."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
DEFAULT_FMU = REPO / "dist" / "FEMPendulum.fmu"


def fmu_is_stale(fmu: Path) -> bool:
    """Whether the FMU must be (re)built.

    Parameters
    ----------
    fmu : path
        The .fmu file.

    Returns
    -------
    bool
        True if it is missing or older than build_fmu.py or any ``fmu_pendulum/**/*.py``.
    """
    if not fmu.exists():
        return True
    sources = [REPO / "build_fmu.py", *sorted((REPO / "fmu_pendulum").rglob("*.py"))]
    newest = max((p.stat().st_mtime for p in sources if p.exists()), default=0.0)
    return newest > fmu.stat().st_mtime


def ensure_fmu(fmu: Path, rebuild: bool = False, log=print) -> Path:
    """Build the FMU with build_fmu.py (a subprocess, as a user would) if needed.

    Parameters
    ----------
    fmu : path
        Where the FMU is expected; build_fmu.py writes into its folder.
    rebuild : bool
        Build even if it is up to date.
    log : callable
        Receives one line before a build.

    Returns
    -------
    pathlib.Path
        The FMU's path.
    """
    fmu = Path(fmu)
    if not (rebuild or fmu_is_stale(fmu)):
        return fmu
    script = REPO / "build_fmu.py"
    if not script.exists():
        raise FileNotFoundError(f"{fmu} does not exist and there is no {script} to build it")
    log(f"building {fmu} with {script.name} ...")
    proc = subprocess.run([sys.executable, str(script), "--dest", str(fmu.parent)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"build_fmu.py failed:\n{proc.stdout}{proc.stderr}")
    built = Path(proc.stdout.strip().splitlines()[-1])
    if built.resolve() != fmu.resolve():
        raise RuntimeError(f"build_fmu.py wrote {built}, expected {fmu}")
    return fmu
