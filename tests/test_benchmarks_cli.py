"""The benchmarks' entry point and their provenance stamp (benchmarks/__main__.py, common.py).

`python -m benchmarks` lists every script; `--stale` prints one line per result file whose
model_source_hash is not the tree's (or missing, dirty, mixed) and nothing otherwise; the hash
covers fmu_pendulum's subpackages; uncommitted code is refused. The converged references are data
(benchmarks/references/): stale when the problem's sources change, not the integrator's, and
replayed on other model sources before use. Nothing here runs a benchmark.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from benchmarks import __main__ as cli_module
from benchmarks import common

REPO = Path(__file__).resolve().parent.parent
SCRIPTS = sorted(p.stem for p in (REPO / "benchmarks").glob("*.py")
                 if p.stem not in ("common", "__init__", "__main__"))


def cli(*args, results=None):
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", common.RESULTS_ENV, common.REFERENCES_ENV)}
    if results is not None:
        env[common.RESULTS_ENV] = str(results)
    return subprocess.run([sys.executable, "-m", "benchmarks", *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=120)


def header(stamp, **extra):
    return {"model_source_hash": stamp, "benchmark": "test", "cpu": "test cpu", "cores": 2,
            **extra}


def write_every_format(folder: Path, stem: str, h: dict):
    """One file per supported format, all with header h."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    common.write_csv(folder / f"{stem}.csv", [{"a": 1.0, "b": "x"}], h)
    common.write_md(folder / f"{stem}.md", h, "| a |\n|---|\n| 1 |")
    common.write_json(folder / f"{stem}.json", h, {"runs": [1, 2]})
    common.write_json(folder / "sub" / f"{stem}_raw.json.gz", h, {"runs": []})
    fig = plt.figure(figsize=(1, 1))
    common.save_png(fig, folder / f"{stem}.png", h)
    plt.close(fig)
    return [f"{stem}.csv", f"{stem}.md", f"{stem}.json", f"sub/{stem}_raw.json.gz", f"{stem}.png"]


def test_the_listing_names_every_script_with_its_description():
    proc = cli()
    assert proc.returncode == 0, proc.stderr
    assert len(SCRIPTS) >= 15
    for name in SCRIPTS:
        doc, outputs = cli_module.describe(REPO / "benchmarks" / f"{name}.py")
        assert doc and outputs, f"{name}: no docstring or no OUTPUTS"
        assert f"\n{name} " in proc.stdout and doc in proc.stdout


def test_stale_prints_nothing_for_results_of_the_tree(tmp_path):
    write_every_format(tmp_path, "fresh", header(common.model_source_hash()))
    proc = cli("--stale", results=tmp_path)
    assert (proc.returncode, proc.stdout, proc.stderr) == (0, "", "")


def test_stale_lists_every_old_unstamped_dirty_or_mixed_file(tmp_path):
    tree = common.model_source_hash()
    fresh = write_every_format(tmp_path, "fresh", header(tree))
    stale = write_every_format(tmp_path, "old", header("0123456789ab"))
    stale += write_every_format(tmp_path, "dirty", header(tree + "+dirty"))
    stale += write_every_format(tmp_path, "mixed", header(f"mixed:{tree},0123456789ab"))
    (tmp_path / "unstamped.csv").write_text("# cpu: x\na,b\n1,2\n")
    (tmp_path / "unstamped.md").write_text("# A table\n\n| a |\n")
    (tmp_path / "unstamped.json").write_text('{"machine": {"cpu": "x"}}')
    (tmp_path / "notes.txt").write_text(f"model_source_hash: {tree} (not a header line)\n")
    stale += ["unstamped.csv", "unstamped.md", "unstamped.json", "notes.txt"]
    proc = cli("--stale", results=tmp_path)
    assert proc.returncode == 1, proc.stderr
    listed = {line.split(": ", 1)[0] for line in proc.stdout.splitlines()}
    assert listed == {str((tmp_path / f).resolve()) for f in stale}
    assert not listed & {str((tmp_path / f).resolve()) for f in fresh}
    assert "uncommitted" in proc.stdout and "different model sources" in proc.stdout


def test_the_hash_covers_subpackages_and_only_python_sources(tmp_path):
    pkg = tmp_path / "fmu_pendulum"
    (pkg / "body").mkdir(parents=True)
    (pkg / "__init__.py").write_text("x = 1\n")
    (pkg / "body" / "geometry.py").write_text("y = 2\n")
    h0 = common.model_source_hash(tmp_path)
    (pkg / "body" / "__pycache__").mkdir()
    (pkg / "body" / "__pycache__" / "geometry.cpython-311.pyc").write_bytes(b"\0")
    (pkg / "notes.txt").write_text("not a source")
    assert common.model_source_hash(tmp_path) == h0
    (pkg / "body" / "geometry.py").write_text("y = 3\n")
    h1 = common.model_source_hash(tmp_path)
    assert h1 != h0
    (pkg / "full").mkdir()
    (pkg / "body" / "geometry.py").rename(pkg / "full" / "geometry.py")
    assert common.model_source_hash(tmp_path) not in (h0, h1)


def _git(root, *args):
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=root,
                   check=True, capture_output=True)


def test_uncommitted_model_code_is_refused_results_are_not(tmp_path):
    for rel in ("fmu_pendulum/body/a.py", "controllers/c.py", "benchmarks/results/r.csv",
                "benchmarks/b.py", "build_fmu.py", "README.md"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text("1\n")
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "add", ".")
    _git(tmp_path, "commit", "-q", "-m", "x")
    assert common.dirty_paths(tmp_path) == []
    common.require_committed(root=tmp_path)
    (tmp_path / "benchmarks/results/r.csv").write_text("2\n")  # what benchmarks write
    (tmp_path / "README.md").write_text("2\n")
    assert common.dirty_paths(tmp_path) == []
    (tmp_path / "fmu_pendulum/body/a.py").write_text("2\n")
    (tmp_path / "controllers/new.py").write_text("2\n")
    assert sorted(common.dirty_paths(tmp_path)) == ["controllers/new.py", "fmu_pendulum/body/a.py"]
    assert common.source_stamp(tmp_path).endswith("+dirty")
    with pytest.raises(SystemExit, match="uncommitted"):
        common.require_committed(root=tmp_path)
    common.require_committed(allow_dirty=True, root=tmp_path)


def test_one_header_per_table(tmp_path):
    h = header(common.model_source_hash())
    with pytest.raises(ValueError, match="one header"):
        common.write_csv(tmp_path / "x.csv", [{"a": 1, "source_hash": "abc"}], h)
    with pytest.raises(ValueError, match="one header"):
        common.write_csv(tmp_path / "x.csv", [{"a": 1, "cores": 4}], h)
    with pytest.raises(ValueError, match="model_source_hash"):
        common.write_md(tmp_path / "x.md", {"cpu": "x", "cores": 2}, "text")
    # a worker on other sources makes the whole table stale
    sealed = common.seal(h, [h["model_source_hash"], "0123456789ab"])
    assert sealed["model_source_hash"].startswith("mixed:")
    assert common.staleness_of_header(sealed, h["model_source_hash"]) is not None


def test_unknown_benchmark_and_arguments_passed_through():
    assert cli("no_such_benchmark").returncode == 2
    proc = cli("sweep_speedup", "--help")
    assert proc.returncode == 0 and "--allow-dirty" in proc.stdout and "--workers" in proc.stdout


def _references_file(folder: Path, problem: str, entries: dict) -> Path:
    path = folder / "references" / "x_references.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"header": {"problem_source_hash": problem, "cpu": "c", "cores": 2},
                                "references": entries}))
    return path


def test_stale_lists_references_of_another_problem_or_of_uncommitted_code(tmp_path):
    problem = common.problem_source_hash()
    old = "0123456789ab"  # model sources other than the tree's: current data, replayed on use
    ok = _references_file(tmp_path / "a", problem, {"s": {"theta": [0.0], "source_hash": old}})
    assert common.reference_staleness(ok, problem) is None
    other = _references_file(tmp_path / "b", "fedcba987654", {"s": {"source_hash": old}})
    assert "problem sources fedcba987654" in common.reference_staleness(other, problem)
    dirty = _references_file(tmp_path / "c", problem, {"s": {"source_hash": old + "+dirty"}})
    assert "+dirty" in common.reference_staleness(dirty, problem)
    proc = cli("--stale", results=tmp_path / "b")
    assert proc.returncode == 1 and "x_references.json: problem sources" in proc.stdout
    assert cli("--stale", results=tmp_path / "a").returncode == 0


def test_the_problem_hash_covers_the_body_and_scenes_not_the_integrator(tmp_path):
    for rel in common.PROBLEM_SOURCES:
        path = tmp_path / rel
        if rel.endswith(".py"):
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text("x = 1\n")
        else:
            path.mkdir(parents=True, exist_ok=True)
            (path / "geometry.py").write_text("y = 1\n")
    h0 = common.problem_source_hash(tmp_path)
    (tmp_path / "fmu_pendulum" / "full" / "accuracy.py").write_text("the error control\n")
    (tmp_path / "fmu_pendulum" / "full" / "model.py").write_text("the integrator\n")
    assert common.problem_source_hash(tmp_path) == h0
    (tmp_path / "fmu_pendulum" / "body" / "geometry.py").write_text("y = 2\n")
    h1 = common.problem_source_hash(tmp_path)
    (tmp_path / "pendulum_lab" / "scenes.py").write_text("x = 2\n")
    assert len({h0, h1, common.problem_source_hash(tmp_path)}) == 3


def test_a_reference_replays_only_within_the_tolerance_and_over_every_replayed_step():
    n = common.REPLAY_STEPS + 1
    stored = {"theta": [0.1 * k for k in range(10)], "tip": [1e-3] * 10}
    same = {"theta": stored["theta"][:n], "tip": stored["tip"][:n]}
    assert common.replays(stored, same) == 0.0
    off = dict(same, theta=[x + 2 * common.REPLAY_TOL for x in same["theta"]])
    assert common.replays(stored, off) is None
    tip_off = dict(same, tip=[x + 2 * common.REPLAY_TOL for x in same["tip"]])
    assert common.replays(stored, tip_off) is None
    assert common.replays(stored, tip_off, keys=("theta",)) == 0.0
    assert common.replays(stored, {"theta": same["theta"][:-1]}) is None


def test_the_committed_references_solve_the_present_problem():
    folder = REPO / "benchmarks" / "references"
    files = sorted(folder.glob("*.json"))
    assert {f.name for f in files} >= {"flex_references.json", "damped_references.json",
                                       "error_control_references.json"}
    problem = common.problem_source_hash()
    for f in files:
        assert common.reference_staleness(f, problem) is None, f.name
