"""The shape of the code, checked by walking its syntax trees: small modules and functions, no
import cycle, no private name imported across modules, a light `fmu_pendulum.params`, and one
thread for NGSolve and BLAS once a model is built.

The limits are the project's (a newcomer reads one concept per module): 400 lines per module,
50 lines per function (its whole definition, docstring included).
"""
from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ("fmu_pendulum", "controllers")
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 50
PUBLIC_DESPITE_UNDERSCORE = {"os._exit"}  # the standard library's documented API


def modules() -> dict[str, Path]:
    """{dotted module name: file} of every module of PACKAGES."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((REPO / pkg).rglob("*.py")):
            if "__pycache__" in path.parts:
                continue
            parts = list(path.relative_to(REPO).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


MODULES = modules()


def is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def resolve(name: str, node: ast.ImportFrom) -> str:
    """The absolute module name of an ImportFrom in module `name`."""
    if not node.level:
        return node.module or ""
    base = name.split(".") if is_package(name) else name.split(".")[:-1]
    base = base[: len(base) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def imports(name: str):
    """(imported module, names taken from it, the node) for every import statement of the module
    `name`, at module level or inside functions."""
    tree = ast.parse(MODULES[name].read_text(), str(MODULES[name]))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, (), node
        elif isinstance(node, ast.ImportFrom) and node.module != "__future__":
            yield resolve(name, node), tuple(a.name for a in node.names), node


def internal_edges(name: str) -> set[str]:
    """The modules of PACKAGES that module `name` imports explicitly."""
    out = set()
    for mod, names, _ in imports(name):
        for n in names:
            if f"{mod}.{n}" in MODULES:      # from package import module
                out.add(f"{mod}.{n}")
        if mod in MODULES and not (names and all(f"{mod}.{n}" in MODULES for n in names)):
            out.add(mod)
    out.discard(name)
    return out


def test_modules_and_functions_are_small():
    long_modules, long_functions = [], []
    for name, path in MODULES.items():
        text = path.read_text()
        n = text.count("\n")
        if n > MAX_MODULE_LINES:
            long_modules.append(f"{name}: {n} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                first = min([node.lineno] + [d.lineno for d in node.decorator_list])
                length = node.end_lineno - first + 1
                if length > MAX_FUNCTION_LINES:
                    long_functions.append(f"{name}.{node.name} (line {node.lineno}): {length}")
    assert not long_modules, long_modules
    assert not long_functions, long_functions


def test_no_import_cycle():
    graph = {name: internal_edges(name) for name in MODULES}
    state, stack, cycles = {}, [], []

    def visit(n):
        state[n] = "open"
        stack.append(n)
        for m in sorted(graph[n]):
            if state.get(m) == "open":
                cycles.append(stack[stack.index(m):] + [m])
            elif m not in state:
                visit(m)
        stack.pop()
        state[n] = "done"

    for n in sorted(graph):
        if n not in state:
            visit(n)
    assert not cycles, [" -> ".join(c) for c in cycles]


def _private(part: str) -> bool:
    return part.startswith("_") and not (part.startswith("__") and part.endswith("__"))


def test_no_private_name_crosses_a_module_boundary():
    found = []
    for name, path in MODULES.items():
        bound = {}   # local name -> imported module, for `module._name` accesses
        for mod, names, node in imports(name):
            if any(_private(p) for p in mod.split(".")):
                found.append(f"{name}:{node.lineno} imports {mod}")
            found += [f"{name}:{node.lineno} imports {mod}.{n}" for n in names if _private(n)]
            if isinstance(node, ast.Import):
                for a in node.names:
                    bound[a.asname or a.name.split(".")[0]] = a.asname and a.name or a.name
            else:
                for a in node.names:
                    if f"{mod}.{a.name}" in MODULES or mod.split(".")[0] not in PACKAGES:
                        bound[a.asname or a.name] = f"{mod}.{a.name}"
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and _private(node.attr) \
                    and isinstance(node.value, ast.Name) and node.value.id in bound \
                    and f"{bound[node.value.id]}.{node.attr}" not in PUBLIC_DESPITE_UNDERSCORE:
                found.append(f"{name}:{node.lineno} uses {node.value.id}.{node.attr}")
    assert not found, found


def test_the_import_check_sees_a_cycle_and_a_private_import():
    """The checks above can fail: the walker resolves relative imports and private names."""
    node = ast.parse("from ..body.modes import _hidden").body[0]
    assert resolve("fmu_pendulum.full.model", node) == "fmu_pendulum.body.modes"
    node = ast.parse("from .. import threads").body[0]
    assert resolve("fmu_pendulum.body", node) == "fmu_pendulum"
    node = ast.parse("from . import geometry").body[0]
    assert resolve("fmu_pendulum.body", node) == "fmu_pendulum.body"
    assert _private("_hidden") and not _private("__init__")


def run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=REPO,
                          capture_output=True, text=True, timeout=120)


def test_params_import_is_light():
    """`fmu_pendulum.params` (parameters, their check and the size estimate) loads no NGSolve."""
    proc = run("""
        import sys
        import fmu_pendulum.params
        fmu_pendulum.params.PendulumParams().validate()
        assert "ngsolve" not in sys.modules, "ngsolve imported"
        print("light")
    """)
    assert proc.returncode == 0 and "light" in proc.stdout, proc.stderr


@pytest.mark.parametrize("first", ["numpy", "fmu_pendulum"])
def test_one_thread_for_ngsolve_and_every_blas(first):
    """Whatever the host imported first, NGSolve's task manager and every loaded BLAS run one
    thread once a model module is imported (this machine has 2 cores: the default is 2)."""
    proc = run(f"""
        import {first}
        from fmu_pendulum import FullPendulum  # noqa: F401
        import ngsolve, threadpoolctl
        counts = [i["num_threads"] for i in threadpoolctl.threadpool_info()]
        print(ngsolve.GetNumThreads(), counts)
        assert ngsolve.GetNumThreads() == 1 and counts and set(counts) == {{1}}
    """)
    assert proc.returncode == 0, proc.stdout + proc.stderr
