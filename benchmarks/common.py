"""Shared pieces of the benchmark scripts: provenance header, result writers, subprocess runner.

Every result file carries one header: the machine (cpu, cores, versions), the settings, and
`model_source_hash`, the hash of the fmu_pendulum sources the numbers were measured on
(`model_source_hash()`: every *.py under fmu_pendulum/, recursively). A benchmark refuses to run
while fmu_pendulum/, pendulum_lab/, controllers/, benchmarks/ (results excepted) or build_fmu.py
have uncommitted changes (`git status --porcelain`), unless it is given `--allow-dirty`; the
results of such a run are stamped `<hash>+dirty`. `python -m benchmarks --stale` lists every
result file whose stamp is not the tree's hash. Where the stamp goes, per format:

* .csv / .txt: `# key: value` lines above the table (`write_csv`);
* .md: `<!-- key: value -->` lines at the top (`write_md`);
* .json / .json.gz: the top-level object's key "header", an object of the same keys
  (`write_json`);
* .png: PNG text chunks, one per key (`save_png`).

One machine and one hash per table: the writers take a single header, rows may not carry
provenance columns (`PROVENANCE_KEYS`), and `seal` turns the stamp into `mixed:...` (stale) when
a worker ran on other sources than the run started with.

Peak memory is `resource.getrusage(RUSAGE_SELF).ru_maxrss` of a FRESH subprocess per
configuration (psutil is not installed here and tracemalloc does not see NGSolve's C++
allocations), so each configuration's number is its own high-water mark including the Python
interpreter and the NGSolve libraries (~150 MB of that is the import alone).
"""
from __future__ import annotations

import argparse
import csv
import datetime as _dt
import gzip
import hashlib
import json
import os
import platform
import re
import resource
import shlex
import struct
import subprocess
import sys
import textwrap
import zlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# the results folder; BENCHMARK_RESULTS points it elsewhere (tests, dry runs of a benchmark)
RESULTS_ENV = "BENCHMARK_RESULTS"


def results_dir() -> Path:
    env = os.environ.get(RESULTS_ENV)
    return Path(env).resolve() if env else ROOT / "benchmarks" / "results"


RESULTS = results_dir()
# the code a result depends on: uncommitted changes here make a run refuse (or be stamped dirty);
# the results and references folders are what the benchmarks write
WATCHED = ("fmu_pendulum", "pendulum_lab", "controllers", "benchmarks", "build_fmu.py")
UNWATCHED = ("benchmarks/results", "benchmarks/references")
# per-row values that belong in the header: a table has one machine and one model-source hash
# ("cpu" is not among them: several tables have a column of CPU seconds by that name)
PROVENANCE_KEYS = frozenset({"model_source_hash", "source_hash", "cores", "git_commit"})
# the benchmarks (and their worker subprocesses, which import this module first) measure this
# checkout's fmu_pendulum, not whatever the editable install points at: a fresh clone's
# `.ci/run` repoints that install to the clone
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


# ------------------------------------------------------------------------------- provenance
def model_source_hash(root: Path = ROOT) -> str:
    """sha1 (first 12 hex digits) of every *.py under root/fmu_pendulum, recursively: each
    file's path relative to fmu_pendulum/ and its bytes, in the order of the sorted paths.
    Moving a file between subpackages changes it; __pycache__ holds no *.py."""
    base = Path(root) / "fmu_pendulum"
    h = hashlib.sha1()
    for rel in sorted(p.relative_to(base).as_posix() for p in base.rglob("*.py")):
        data = (base / rel).read_bytes()
        for part in (rel.encode(), data):  # length-prefixed: no two trees give the same stream
            h.update(len(part).to_bytes(8, "big"))
            h.update(part)
    return h.hexdigest()[:12]


source_hash = model_source_hash  # what a worker process reports it ran on


def dirty_paths(root: Path = ROOT) -> list[str]:
    """Uncommitted (modified, staged, untracked) paths among WATCHED, per `git status
    --porcelain`; ["(not a git checkout)"] when git cannot tell."""
    spec = [*WATCHED, *(f":(exclude){p}" for p in UNWATCHED)]
    try:
        out = subprocess.run(["git", "status", "--porcelain", "--", *spec], cwd=root,
                             text=True, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return ["(not a git checkout)"]
    return [ln[3:] for ln in out.splitlines() if ln.strip()]


def source_stamp(root: Path = ROOT) -> str:
    """The model_source_hash a result of the tree as it is now records: `<hash>`, or
    `<hash>+dirty` when WATCHED has uncommitted changes."""
    return model_source_hash(root) + ("+dirty" if dirty_paths(root) else "")


def require_committed(allow_dirty: bool = False, root: Path = ROOT):
    """Refuse to measure uncommitted code (SystemExit) unless allow_dirty."""
    paths = dirty_paths(root)
    if paths and not allow_dirty:
        shown = "\n  ".join(paths[:20]) + ("\n  ..." if len(paths) > 20 else "")
        raise SystemExit(
            "refusing to run a benchmark on uncommitted code:\n  " + shown + "\n"
            "commit first, or pass --allow-dirty (its results are then stamped '+dirty' and "
            "listed by `python -m benchmarks --stale`)")
    if paths:
        print(f"--allow-dirty: {len(paths)} uncommitted path(s); results stamped +dirty",
              file=sys.stderr, flush=True)


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def git_commit() -> str:
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, text=True,
                             capture_output=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=ROOT, text=True, capture_output=True).stdout.strip()
        return rev + ("+dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def machine() -> dict:
    """The machine and the commit: date, CPU, cores, Python."""
    return {"date": _dt.datetime.now().isoformat(timespec="seconds"), "cpu": cpu_model(),
            "cores": os.cpu_count(), "python": platform.python_version(),
            "git_commit": git_commit()}


def machine_info() -> dict:
    """Everything a reader needs to judge the wall times: CPU, cores, load, versions, commit."""
    import ngsolve
    import numpy
    import scipy
    return {**machine(), "load_avg_1min": round(os.getloadavg()[0], 2),
            "ngsolve": ngsolve.__version__, "numpy": numpy.__version__,
            "scipy": scipy.__version__, "ngsolve_threads": 1,
            "memory_probe": "ru_maxrss of a fresh subprocess per configuration"}


def result_header(benchmark: str, info: dict | None = None, **settings) -> dict:
    """The one header of a benchmark's result set, taken when the run starts: the source stamp,
    the benchmark and its command line, the machine (`info`, default machine_info()), then
    `settings`."""
    stamp, paths = source_stamp(), dirty_paths()
    h = {"model_source_hash": stamp, "benchmark": benchmark,
         "command": " ".join(["python -m benchmarks", benchmark,
                              *map(shlex.quote, sys.argv[1:])])}
    if paths:
        h["uncommitted"] = ", ".join(paths[:10]) + (" ..." if len(paths) > 10 else "")
    h.update(machine_info() if info is None else info)
    h.update(settings)
    return h


def seal(header: dict, worker_hashes=()) -> dict:
    """The header with its stamp checked at the end of the run: `mixed:...` if a worker or the
    tree now has other model sources than the run started with, `+dirty` if the tree became
    dirty. Returns a new dict."""
    h = dict(header)
    stamp = str(h["model_source_hash"])
    if stamp.startswith("mixed:"):
        return h
    base = stamp.removesuffix("+dirty")
    seen = {str(x).removesuffix("+dirty") for x in worker_hashes} | {model_source_hash()}
    if seen - {base}:
        h["model_source_hash"] = "mixed:" + ",".join([base, *sorted(seen - {base})])
    elif dirty_paths() and not stamp.endswith("+dirty"):
        h["model_source_hash"] = base + "+dirty"
    return h


def restamp(stored: dict | None) -> dict:
    """The header of stored measurements re-analysed now (a --replot, --rejudge): their own stamp
    (`unrecorded` for files from before the stamp), `+dirty` if the analysis runs on uncommitted
    code."""
    stored = dict(stored or {})
    stamp = str(stored.pop("model_source_hash", "") or "unrecorded")
    if dirty_paths() and not stamp.endswith("+dirty") and not stamp.startswith("mixed:"):
        stamp += "+dirty"
    h = {"model_source_hash": stamp, **stored}
    h.setdefault("cpu", "unrecorded")
    h.setdefault("cores", "unrecorded")
    return h


def compatible(stored: dict | None, header: dict) -> bool:
    """Whether measurements stored under `stored` may join a table of `header`: the same clean
    model sources and the same machine."""
    if not stored:
        return False
    stamp = str(stored.get("model_source_hash", ""))
    return (stamp == header["model_source_hash"] and not stamp.endswith("+dirty")
            and not stamp.startswith("mixed:")
            and all(stored.get(k) == header.get(k) for k in ("cpu", "cores")))


# ------------------------------------------------------------------------------- command line
def add_run_args(ap: argparse.ArgumentParser) -> argparse.ArgumentParser:
    ap.add_argument("--allow-dirty", action="store_true",
                    help="run on uncommitted code; the results are stamped '+dirty' (stale)")
    return ap


def parse(ap: argparse.ArgumentParser, argv=None):
    """Parse a benchmark's command line (with --allow-dirty) and refuse uncommitted code."""
    add_run_args(ap)
    a = ap.parse_args(argv)
    require_committed(a.allow_dirty)
    return a


def parse_or_work(ap, worker, argv=None):
    """Parse the command line of a benchmark script; in a `--worker JSON` child process run
    `worker(config)`, print its result as the last JSON line and return None."""
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    add_run_args(ap)
    a = ap.parse_args(argv)
    if a.worker:
        print(json.dumps(worker(json.loads(a.worker))))
        return None
    require_committed(a.allow_dirty)
    return a


# ------------------------------------------------------------------------------- writers
def _check_header(header: dict):
    missing = [k for k in ("model_source_hash", "cpu", "cores") if k not in header]
    if missing:
        raise ValueError(f"result header without {', '.join(missing)}")


def _line(v) -> str:
    return " ".join(str(v).split())  # one header line per key


def header_lines(header: dict, fmt: str = "# {k}: {v}") -> list[str]:
    _check_header(header)
    return [fmt.format(k=k, v=_line(v).replace("-->", "- ->")) for k, v in header.items()]


def write_csv(path: Path, rows: list[dict], header: dict, columns: list[str] | None = None):
    """CSV with '# key: value' lines (the one header: machine, versions, settings, stamp) above
    the table."""
    path = Path(path)
    columns = columns or list(dict.fromkeys(k for r in rows for k in r))
    bad = PROVENANCE_KEYS.intersection(columns)
    if bad:
        raise ValueError(f"per-row {sorted(bad)}: a table has one header (one machine, one hash)")
    lines = header_lines(header)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        f.write("\n".join(lines) + "\n")
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: _fmt(r.get(k, "")) for k in columns})


def write_md(path: Path, header: dict, body: str):
    """Markdown with the header as '<!-- key: value -->' lines at the top."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(header_lines(header, "<!-- {k}: {v} -->")) + "\n\n"
                    + body.rstrip("\n") + "\n")


def write_json(path: Path, header: dict, payload: dict):
    """JSON object {"header": header, **payload}; gzip-compressed if the name ends in .gz."""
    path = Path(path)
    _check_header(header)
    if "header" in payload:
        raise ValueError("payload key 'header' is the header's")
    path.parent.mkdir(parents=True, exist_ok=True)
    data = json.dumps({"header": header, **payload})
    if path.suffix == ".gz":
        with gzip.open(path, "wt") as f:
            f.write(data)
    else:
        path.write_text(data)


def read_json(path: Path):
    path = Path(path)
    if path.suffix == ".gz":
        with gzip.open(path, "rt") as f:
            return json.load(f)
    return json.loads(path.read_text())



def save_png(fig, path: Path, header: dict, **kw):
    """matplotlib figure as PNG with the header in its text chunks."""
    _check_header(header)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png", metadata={str(k): _line(v) for k, v in header.items()}, **kw)


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.6g}"
    return v


# ------------------------------------------------------------------------------- readers
_CSV_LINE = re.compile(r"#\s*([^:]+?)\s*:\s?(.*)$")
_MD_LINE = re.compile(r"<!--\s*([^:]+?)\s*:\s?(.*?)\s*-->$")


def _png_text(path: Path) -> dict:
    out = {}
    with open(path, "rb") as f:
        if f.read(8) != b"\x89PNG\r\n\x1a\n":
            return out
        while True:
            head = f.read(8)
            if len(head) < 8:
                break
            n, kind = struct.unpack(">I4s", head)
            data = f.read(n)
            f.read(4)  # CRC
            if kind == b"tEXt":
                k, _, v = data.partition(b"\0")
                out[k.decode("latin-1")] = v.decode("latin-1")
            elif kind == b"zTXt":
                k, _, v = data.partition(b"\0")
                out[k.decode("latin-1")] = zlib.decompress(v[1:]).decode("latin-1")
            elif kind == b"iTXt":
                k, _, rest = data.partition(b"\0")
                compressed, rest = rest[0], rest[2:]
                _lang, _, rest = rest.partition(b"\0")
                _tkey, _, text = rest.partition(b"\0")
                out[k.decode("latin-1")] = (zlib.decompress(text) if compressed else text).decode()
            elif kind == b"IEND":
                break
    return out


def read_header(path: Path) -> dict | None:
    """The header of a result file (see the module docstring), None for a format without one."""
    path = Path(path)
    name = path.name.lower()
    try:
        if name.endswith((".csv", ".txt", ".md")):
            pattern = _MD_LINE if name.endswith(".md") else _CSV_LINE
            h = {}
            with open(path, encoding="utf-8", errors="replace") as f:
                for line in f:
                    m = pattern.match(line.strip())
                    if not m:
                        break
                    h.setdefault(m.group(1), m.group(2))
            return h
        if name.endswith((".json", ".json.gz")):
            data = read_json(path)
            h = data.get("header") if isinstance(data, dict) else None
            return h if isinstance(h, dict) else {}
        if name.endswith(".png"):
            return _png_text(path)
    except (OSError, ValueError, EOFError, zlib.error, gzip.BadGzipFile):
        return {}
    return None


def staleness(path: Path, tree_hash: str) -> str | None:
    """Why a result file is stale against the tree's model_source_hash, None if it is current."""
    h = read_header(path)
    if h is None:
        return "no header in this format"
    return staleness_of_header(h, tree_hash)


def staleness_of_header(h: dict, tree_hash: str) -> str | None:
    stamp = str(h.get("model_source_hash", "")).strip()
    if stamp == "unrecorded":
        return "no model_source_hash (a re-analysis of unstamped measurements)"
    if not stamp:
        if h.get("model_source_hashes"):  # the earlier per-worker hash of fmu_pendulum/*.py only
            return "no model_source_hash (only the earlier model_source_hashes)"
        return "no model_source_hash"
    if stamp.startswith("mixed:"):
        return f"rows from different model sources ({stamp[6:]})"
    if stamp.endswith("+dirty"):
        return f"measured on uncommitted code ({stamp})"
    if stamp != tree_hash:
        return f"model sources {stamp}, tree {tree_hash}"
    if not h.get("cpu") or not h.get("cores"):
        return "no machine (cpu, cores) in the header"
    return None


def result_files(folder: Path) -> list[Path]:
    folder = Path(folder)
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.rglob("*") if p.is_file()
                  and not any(part.startswith(".") for part in p.relative_to(folder).parts))


# ------------------------------------------------------------------------------- references
# A converged reference (the full model on a finer mesh at far smaller internal steps, checked by
# its own convergence run) stands for the solution of the problem, not for the code that computed
# it: it is stored as data beside the results (`references_dir()`), as the golden outputs are
# beside the tests, and judged by what it solves. It is current while the sources that define the
# problem are unchanged (`PROBLEM_SOURCES`: the body, its mesh rule, material, loads, outputs, the
# scenes and their control laws; `problem_source_hash`), and a benchmark that takes a reference
# computed on other model sources first replays it: the reference's own run over its first
# REPLAY_STEPS communication steps on the present code must agree within REPLAY_TOL, else the
# reference is recomputed (`replays`). The integrator, its step rules and the error control are
# not among PROBLEM_SOURCES: a converged reference does not depend on them, and the benchmarks
# judge the model's runs against references that did not change with the model.
REFERENCES_ENV = "BENCHMARK_REFERENCES"
PROBLEM_SOURCES = ("fmu_pendulum/params.py", "fmu_pendulum/sizing.py", "fmu_pendulum/rigid.py",
                   "fmu_pendulum/body", "fmu_pendulum/full/forms.py",
                   "fmu_pendulum/full/elastic.py", "pendulum_lab/scenes.py")
REPLAY_STEPS = 2
REPLAY_TOL = 1e-10  # [rad], [m]: a replay on unchanged arithmetic agrees to the last bits


def references_dir() -> Path:
    """The references folder: BENCHMARK_REFERENCES, else <results>/references when
    BENCHMARK_RESULTS points the results elsewhere (a scratch run does not write the committed
    references), else benchmarks/references."""
    env = os.environ.get(REFERENCES_ENV)
    if env:
        return Path(env).resolve()
    if os.environ.get(RESULTS_ENV):
        return results_dir() / "references"
    return ROOT / "benchmarks" / "references"


def problem_source_hash(root: Path = ROOT) -> str:
    """sha1 (first 12 hex digits) of the *.py files of PROBLEM_SOURCES, hashed as
    `model_source_hash` does (path relative to root, bytes, sorted)."""
    root = Path(root)
    files = set()
    for entry in PROBLEM_SOURCES:
        path = root / entry
        files.update(path.rglob("*.py") if path.is_dir() else [path] if path.exists() else [])
    h = hashlib.sha1()
    for rel in sorted(f.relative_to(root).as_posix() for f in files):
        for part in (rel.encode(), (root / rel).read_bytes()):
            h.update(len(part).to_bytes(8, "big"))
            h.update(part)
    return h.hexdigest()[:12]


def reference_header(benchmark: str, **settings) -> dict:
    """The header of a references file: the problem it solves (problem_source_hash), the
    benchmark, the model sources of the last write and the machine; each entry records the model
    sources it was computed on (its "source_hash")."""
    return {"problem_source_hash": problem_source_hash(), "benchmark": benchmark,
            "last_written_on_model_sources": source_stamp(), **machine(), **settings}


def reference_staleness(path: Path, problem_hash: str) -> str | None:
    """Why a references file is stale (another problem, or an entry of uncommitted code), None
    if it is current."""
    h = read_header(path)
    if h is None:
        return "no header in this format"
    stamp = str(h.get("problem_source_hash", "")).strip()
    if not stamp:
        return "no problem_source_hash"
    if stamp != problem_hash:
        return f"problem sources {stamp}, tree {problem_hash}"
    try:
        data = read_json(path)
    except (OSError, ValueError):
        return "unreadable"
    for section in data.values():
        if isinstance(section, dict) and section is not data.get("header"):
            for key, entry in section.items():
                src = str(entry.get("source_hash", "")) if isinstance(entry, dict) else ""
                if not src or src.endswith("+dirty") or src.startswith("mixed:"):
                    return f"entry {key!r} computed on {src or 'unrecorded'} model sources"
    return None


def read_references(path: Path, section: str) -> dict:
    """The entries of `section` of a references file that solve the present problem (the file's
    problem_source_hash is the tree's) and were computed on committed model sources; {} if
    none. Entries computed on other model sources than the tree's need `replays` before use."""
    path = Path(path)
    if not path.exists():
        return {}
    stored = read_json(path)
    h = stored.get("header", {}) if isinstance(stored, dict) else {}
    if h.get("problem_source_hash") != problem_source_hash():
        return {}
    return {k: e for k, e in stored.get(section, {}).items()
            if isinstance(e, dict) and e.get("source_hash")
            and not str(e["source_hash"]).endswith("+dirty")
            and not str(e["source_hash"]).startswith("mixed:")}


def write_references(path: Path, benchmark: str, section: str, entries: dict):
    """Write the references file: `reference_header` and {section: entries}."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"header": reference_header(benchmark), section: entries}))


def needs_replay(entry: dict) -> bool:
    """Whether a stored reference was computed on other model sources than the tree's."""
    return str(entry.get("source_hash")) != model_source_hash()


def take_reference(entry: dict, script: Path, config: dict, keys=("theta", "tip")) -> str | None:
    """How a stored reference is taken ("stored", or "stored (computed on ..., replayed within
    ...)" after `replays` on the present code by `script`'s worker of `config` over
    REPLAY_STEPS), None when its replay disagrees and it must be recomputed."""
    if not needs_replay(entry):
        return "stored"
    diff = replays(entry, run_worker(Path(script), dict(config, steps=REPLAY_STEPS)), keys)
    if diff is None:
        return None
    return f"stored (computed on {entry['source_hash']}, replayed within {diff:.1g})"


def replays(entry: dict, replay: dict, keys=("theta", "tip")) -> float | None:
    """The largest difference [rad or m] between a stored reference and the replay of its first
    REPLAY_STEPS communication steps on the present code (over `keys` both have), None when the
    replay does not agree within REPLAY_TOL or is shorter than REPLAY_STEPS."""
    worst = 0.0
    for k in keys:
        if k not in entry or k not in replay:
            continue
        a, b = entry[k][: REPLAY_STEPS + 1], replay[k][: REPLAY_STEPS + 1]
        if len(a) < REPLAY_STEPS + 1 or len(b) < REPLAY_STEPS + 1:
            return None
        worst = max(worst, max(abs(float(x) - float(y)) for x, y in zip(a, b)))
    return worst if worst <= REPLAY_TOL else None


# ------------------------------------------------------------------------------- workers
def peak_rss_mb() -> float:
    """High-water resident set size of this process [MB] (Linux reports ru_maxrss in kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_worker(script: Path, config: dict, timeout: float = 3600.0) -> dict:
    """Run `python script --worker JSON` in a fresh process; it prints one JSON line last."""
    env = dict(os.environ, PYTHONHASHSEED="0")
    proc = subprocess.run([sys.executable, str(script), "--worker", json.dumps(config)],
                          cwd=ROOT, text=True, capture_output=True, timeout=timeout, env=env)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        raise RuntimeError(f"worker failed for {config}:\n{proc.stderr[-3000:]}")
    return json.loads(lines[-1])


# The start of a timing script run in a fresh process (argv: fmu, fidelity, gravity 0/1, H [s],
# simulated T [s], repeats): extracts the FMU and defines instance(r); the benchmark appends the
# loop that times it.
FMU_LOOP_HEAD = """
import json, math, sys, time
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
fmu_path, fidelity, gravity, H, T, repeats = sys.argv[1:7]
gravity, H, T, repeats = gravity == "1", float(H), float(T), int(repeats)
md = read_model_description(fmu_path)
d = extract(fmu_path)
vr = {v.name: v.valueReference for v in md.modelVariables}
n = int(round(T / H))
best = None


def instance(r):
    # a new instance in initialization mode, fidelity and gravity set
    f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="FEMPendulum",
                  instanceName=f"bench{r}")
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.setString([vr["fidelity"]], [fidelity])
    f.setBoolean([vr["gravity"]], [gravity])
    return f


"""


def run_script(script: str, args: list[str], cwd: str) -> dict:
    """Run `script` (Python source) in a fresh interpreter with `args` in `cwd`; its result is
    the JSON of its last stdout line that starts with "@@"."""
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(script), *args], cwd=cwd,
                          capture_output=True, text=True, timeout=1800)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("@@")]
    if not lines or proc.returncode != 0:
        raise RuntimeError(f"benchmark process failed (rc {proc.returncode}):\n"
                           f"{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")
    return json.loads(lines[-1][2:])
