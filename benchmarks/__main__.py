"""One entry point for the benchmarks.

    python -m benchmarks                     # every benchmark: name, what it measures, its results
    python -m benchmarks NAME [ARGS...]      # run benchmarks/NAME.py ARGS... (same as
                                             # `python benchmarks/NAME.py ARGS...`)
    python -m benchmarks --stale             # one line per stale result file, nothing if none
    python -m benchmarks --results DIR ...   # another results folder (also: BENCHMARK_RESULTS=DIR)

A result file is stale when its header's model_source_hash is not the tree's (the hash of every
*.py under fmu_pendulum/), records none, is stamped `+dirty` (measured on uncommitted code, with
--allow-dirty) or `mixed:` (workers on different sources), or its header names no machine.
A references file (benchmarks/references/, converged references stored as data) is stale when
its problem_source_hash is not the tree's (`common.PROBLEM_SOURCES`) or an entry was computed on
uncommitted code.
Exit status: NAME's own; --stale 1 if it printed anything, else 0; 2 for a bad command line.
"""
from __future__ import annotations

import ast
import fnmatch
import os
import subprocess
import sys
from pathlib import Path

from benchmarks import common

HERE = Path(__file__).resolve().parent
NOT_BENCHMARKS = {"common", "__init__", "__main__"}


def scripts() -> dict[str, Path]:
    return {p.stem: p for p in sorted(HERE.glob("*.py")) if p.stem not in NOT_BENCHMARKS}


def describe(path: Path) -> tuple[str, tuple[str, ...]]:
    """First line of the script's docstring and its OUTPUTS (file patterns in the results
    folder), read without importing the script."""
    tree = ast.parse(path.read_text(), str(path))
    doc = (ast.get_docstring(tree) or "").strip().splitlines()
    outputs = ()
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == "OUTPUTS" for t in node.targets):
            outputs = tuple(ast.literal_eval(node.value))
    return (doc[0] if doc else ""), outputs


def _shown(path: Path) -> str:
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def stale_lines(folder: Path) -> list[str]:
    tree = common.model_source_hash()
    out = []
    refs = common.references_dir()
    for p in common.result_files(folder):
        if refs in p.parents:  # a scratch results folder holding its references
            continue
        why = common.staleness(p, tree)
        if why:
            out.append(f"{_shown(p)}: {why}")
    problem = common.problem_source_hash()
    for p in common.result_files(refs):
        why = common.reference_staleness(p, problem)
        if why:
            out.append(f"{_shown(p)}: {why}")
    return out


def listing(folder: Path) -> str:
    tree = common.model_source_hash()
    files = {p.relative_to(folder).as_posix(): p for p in common.result_files(folder)}
    claimed = set()
    lines = [f"Benchmarks: python -m benchmarks NAME [ARGS...]; results in {_shown(folder)} "
             f"(* stale: python -m benchmarks --stale says why; model sources {tree})", ""]
    for name, path in scripts().items():
        doc, patterns = describe(path)
        mine = [r for r in files if any(fnmatch.fnmatchcase(r, pat) for pat in patterns)]
        claimed.update(mine)
        shown = [r + ("*" if common.staleness(files[r], tree) else "") for r in mine]
        lines += [f"{name:18s} {doc}",
                  f"{'':18s} -> {', '.join(shown) if shown else '(no results yet)'}"]
    orphans = [r for r in files if r not in claimed]
    if orphans:
        lines += ["", "Result files no benchmark writes:"]
        lines += [f"  {r}" + ("*" if common.staleness(files[r], tree) else "") for r in orphans]
    return "\n".join(lines)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    stale = False
    while argv and argv[0].startswith("-"):
        opt = argv.pop(0)
        if opt in ("-h", "--help"):
            print(__doc__)
            return 0
        if opt == "--stale":
            stale = True
        elif opt == "--results" and argv:
            os.environ[common.RESULTS_ENV] = str(Path(argv.pop(0)).resolve())
        elif opt.startswith("--results="):
            os.environ[common.RESULTS_ENV] = str(Path(opt.split("=", 1)[1]).resolve())
        else:
            print(f"unknown option {opt}\n{__doc__}", file=sys.stderr)
            return 2
    folder = common.results_dir()
    if stale:
        if argv:
            print("--stale takes no benchmark name", file=sys.stderr)
            return 2
        lines = stale_lines(folder)
        if lines:
            print("\n".join(lines))
        return 1 if lines else 0
    if not argv:
        print(listing(folder))
        return 0
    name, args = argv[0].removesuffix(".py"), argv[1:]
    known = scripts()
    if name not in known:
        print(f"unknown benchmark {name!r}; known: {', '.join(known)}", file=sys.stderr)
        return 2
    return subprocess.call([sys.executable, str(known[name]), *args], cwd=common.ROOT)


if __name__ == "__main__":
    sys.exit(main())
