"""Build this Sphinx site with warnings as errors and check that the generated API reference
reached every package's modules (CI runs it after the test suite, `.ci/run`).

    python docs/check.py [OUTDIR]      # default: a temporary folder
"""
from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

DOCS = Path(__file__).resolve().parent
PACKAGES = ("fmu_pendulum", "controllers")


def build(out: Path) -> list[str]:
    """Build the site into out/html; the problems found (empty when it is complete)."""
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b",
                           "html", str(DOCS), str(out / "html")], cwd=DOCS.parent,
                          capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        return [f"sphinx failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-6000:]}"]
    api = {p.name for p in (out / "html" / "_autosummary").glob("*.html")}
    problems = []
    for pkg in PACKAGES:  # the recursive API reference reached the packages' modules
        if f"{pkg}.html" not in api or not any(n.startswith(pkg + ".") for n in api):
            problems.append(f"the API reference lacks {pkg} or its modules")
    return problems


def main(argv: list[str]) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        problems = build(Path(argv[0]) if argv else Path(tmp))
    for p in problems:
        print(p, file=sys.stderr)
    print("docs: the site builds without warnings" if not problems else "docs: FAILED")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
