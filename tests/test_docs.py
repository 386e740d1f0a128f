"""The documentation: the API reference is complete, the README's and the guide's examples run,
and the README keeps its promises (the Sphinx build itself, ``python -m sphinx -W``, is a CI
step of its own, ``docs/check.py``).

- Every public class and function of ``fmu_pendulum`` and ``controllers`` (no leading
  underscore, defined in its module) and every module has a docstring, since the API reference
  is generated from them.
- Every ```python block of README.md and of docs/guide/*.md, and every ``.. code::`` block with
  ``:class: python`` of docs/guide/*.rst, runs in a fresh interpreter in a temporary folder whose
  ``dist/FEMPendulum.fmu`` is the session's FMU, with this checkout on PYTHONPATH.
- The README is at most 300 lines, starts with the two commands, quotes no commit hash and no
  session, names only result files that exist, and every shell command in it runs in a quick
  variant (``--help``, or its arguments parsed by the command's own parser); the two install
  commands are what CI runs.
"""
from __future__ import annotations

import importlib
import inspect
import os
import pkgutil
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
README = REPO / "README.md"
DOCS = REPO / "docs"
GUIDE = DOCS / "guide"
PACKAGES = ("fmu_pendulum", "controllers")
FIRST_COMMANDS = ["pip install -e . && python -m controllers.experiment",
                  "pip install -e '.[test]' && python -m pytest -q"]
EXAMPLE_TIMEOUT = 120  # [s] per example; they take a few seconds (imports included)


def fenced_blocks(text: str, language: str) -> list[str]:
    """The contents of the ```language fenced blocks of a Markdown text."""
    return re.findall(rf"^```{language}\n(.*?)^```", text, flags=re.S | re.M)


def rst_python_blocks(text: str) -> list[str]:
    """The contents of the ``.. code::`` blocks marked ``:class: python`` of a reST text (the
    FMU page uses no language argument, so docutils renders it without Pygments)."""
    blocks = []
    for m in re.finditer(r"^( *)\.\. code::[ \t]*\n((?:\1 +:.*\n)*)\n((?:\1 +.*\n|\s*\n)+)",
                         text, flags=re.M):
        if ":class: python" in m.group(2):
            blocks.append(inspect.cleandoc(m.group(3)))
    return blocks


def examples() -> list[tuple[str, str]]:
    """(label, code) of every Python example of the README and the guide."""
    found = [(f"README.md[{i}]", code)
             for i, code in enumerate(fenced_blocks(README.read_text(), "python"))]
    for page in sorted(GUIDE.glob("*.md")):
        found += [(f"{page.name}[{i}]", code)
                  for i, code in enumerate(fenced_blocks(page.read_text(), "python"))]
    for page in sorted(GUIDE.glob("*.rst")):
        found += [(f"{page.name}[{i}]", code)
                  for i, code in enumerate(rst_python_blocks(page.read_text()))]
    return found


def env_with_checkout() -> dict:
    """The environment of a subprocess that imports this checkout's packages."""
    path = os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH", "")) if p)
    return {**os.environ, "PYTHONPATH": path}


# -- the site (its Sphinx build is CI's own step: docs/check.py, .ci/run) ---------------------
def test_fmu_page_renders_with_docutils_alone():
    """build_fmu.py renders the FMU page into the FMU's documentation/index.html with docutils
    only: no Sphinx roles or directives, no warning."""
    import docutils.core
    html = docutils.core.publish_string((GUIDE / "fmu.rst").read_text(), writer_name="html5",
                                        settings_overrides={"halt_level": 2,
                                                            "report_level": 2})
    assert b"FEMPendulum.fmu" in html and b"Readying a host" in html


# -- API docstrings -----------------------------------------------------------------------------
def public_objects():
    """(qualified name, object) of every module and every public class and function of the
    packages (walked with pkgutil; public: no leading underscore, defined in that module)."""
    for pkg in PACKAGES:
        root = importlib.import_module(pkg)
        modules = [root] + [importlib.import_module(m.name)
                            for m in pkgutil.walk_packages(root.__path__, pkg + ".")]
        for mod in modules:
            yield mod.__name__, mod
            for name, obj in vars(mod).items():
                if name.startswith("_") or not (inspect.isclass(obj) or inspect.isfunction(obj)):
                    continue
                if getattr(obj, "__module__", None) == mod.__name__:
                    yield f"{mod.__name__}.{name}", obj


def test_every_public_name_has_a_docstring():
    def own_doc(obj):  # a class's own docstring, not one inherited from its base
        doc = obj.__dict__.get("__doc__") if inspect.isclass(obj) else obj.__doc__
        return (doc or "").strip()

    missing = sorted(name for name, obj in public_objects() if not own_doc(obj))
    assert not missing, "no docstring: " + ", ".join(missing)


# -- examples -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def example_dir(tmp_path_factory, fmu_path):
    """A folder where dist/FEMPendulum.fmu is the session's FMU, as after the first command."""
    folder = tmp_path_factory.mktemp("examples")
    (folder / "dist").mkdir()
    shutil.copyfile(fmu_path, folder / "dist" / "FEMPendulum.fmu")
    return folder


def test_the_docs_have_examples():
    labels = [label for label, _ in examples()]
    assert sum(label.startswith("README.md") for label in labels) >= 3
    assert any(label.startswith("fmu.rst") for label in labels)


@pytest.mark.parametrize("label,code", examples(), ids=[label for label, _ in examples()])
def test_example_runs(label, code, example_dir):
    proc = subprocess.run([sys.executable, "-c", code], cwd=example_dir, env=env_with_checkout(),
                          capture_output=True, text=True, timeout=EXAMPLE_TIMEOUT)
    assert proc.returncode == 0, f"{label} failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
    if "stopped early" in code:  # the example that shows how an early stop is seen
        assert "stopped early at t = 0.0" in proc.stdout
        assert "outside the validated range of the reduced model" in proc.stdout + proc.stderr


# -- the README ---------------------------------------------------------------------------------
def test_every_fmu_variable_is_on_the_fmu_page():
    """The FMU page documents every variable the slave registers (`fmu_pendulum.fmi_variables`)."""
    from fmu_pendulum import fmi_variables as v
    page = (GUIDE / "fmu.rst").read_text()
    tables = (v.PARAMETERS, v.LAZY, v.MASS_PROPERTIES, v.MODAL_PROPERTIES, v.ACCURACY_PROPERTIES)
    names = [n for t in tables for n in t] + ["Mz", "theta", "omega", "fidelity_active"]
    missing = [n for n in names if f"``{n}``" not in page]
    assert not missing, f"fmu.rst does not document {missing}"


def test_readme_shape():
    text = README.read_text()
    lines = text.splitlines()
    assert len(lines) <= 300, f"README has {len(lines)} lines"
    assert [b.strip() for b in fenced_blocks(text, "bash")[:2]] == FIRST_COMMANDS
    assert text.index("```bash") < text.index("\n## "), "the two commands come first"
    assert not re.search(r"\bsessions?\b", text, flags=re.I)
    hashes = [w for w in re.findall(r"\b[0-9a-f]{7,40}\b", text)
              if re.search(r"[0-9]", w) and re.search(r"[a-f]", w)]
    assert not hashes, f"commit-hash-like words in the README: {hashes}"


def test_named_result_files_exist():
    """Every number quotes its result file: the files the README and the guide name exist."""
    for page in [README, *sorted(GUIDE.glob("*.md")), *sorted(GUIDE.glob("*.rst"))]:
        text = page.read_text()
        for path in set(re.findall(r"benchmarks/results/[\w./-]+\.\w+", text)):
            assert (REPO / path.rstrip(".")).exists(), f"{page.name} names missing {path}"
        for image in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text):
            assert (page.parent / image).exists(), f"{page.name} shows missing {image}"


def readme_commands() -> list[str]:
    """The shell commands of the README's bash blocks, continuation lines joined, comments cut."""
    commands = []
    for block in fenced_blocks(README.read_text(), "bash"):
        for line in block.replace("\\\n", " ").splitlines():
            line = re.sub(r"\s+#.*$", "", line).strip()
            if line:
                commands.append(line)
    return commands


def quick_variant(command: str) -> list[str] | None:
    """A fast command that checks `command` as written, or None for the install commands (CI
    runs them) and the placeholder C host."""
    if command.startswith(("pip install", "./")):
        return None
    if command.startswith("export "):  # export NAME=$(python -c "..."): run the snippet
        return [sys.executable, "-c", re.search(r'python -c "(.*)"\)', command).group(1)]
    words = shlex.split(command)
    if words[:2] == ["pythonfmu", "deploy"]:
        return ["pythonfmu", "deploy", "--help"]
    assert words[0] == "python", command
    if words[1:3] == ["-m", "benchmarks"]:  # the listing; a benchmark's own --help (runs are long)
        named = [w for w in words[3:] if not w.startswith("-")]
        return [sys.executable, "-m", "benchmarks", *named[:1], *(["--help"] if named else [])]
    if words[1] == "-m":  # the module's own parser must accept the arguments as written
        module, args = words[2], words[3:]
        return [sys.executable, "-c", "import importlib\n"
                f"try:\n    m = importlib.import_module('{module}.cli')\n"
                f"except ModuleNotFoundError:\n    m = importlib.import_module('{module}')\n"
                f"m.build_parser().parse_args({args!r}); print('usage ok')"]
    return [sys.executable, *words[1:2], "--help"]


def test_readme_commands_run_in_quick_variants(tmp_path):
    checked = 0
    for command in readme_commands():
        quick = quick_variant(command)
        if quick is None:
            continue
        proc = subprocess.run(quick, cwd=REPO, env=env_with_checkout(), capture_output=True,
                              text=True, timeout=120)
        assert proc.returncode == 0, f"{command!r} -> {quick}:\n{proc.stdout}\n{proc.stderr}"
        if "LD_PRELOAD" in command:  # the path must be a library that exists
            assert Path(proc.stdout.strip()).is_file(), proc.stdout
        checked += 1
    assert checked >= 8  # the experiments, the sweep, the benchmarks, deploy, the exports
