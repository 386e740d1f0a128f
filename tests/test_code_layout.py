"""The controllers' public API has numpydoc docstrings (the API reference is generated from them
with Sphinx autodoc/autosummary), and the command packages' layout; module and function sizes,
import cycles and private imports are tests/test_architecture.py's, over both packages."""
import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ("controllers",)


def modules():
    """dotted name -> (path, AST) of every module of PACKAGES."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((REPO / pkg).rglob("*.py")):
            parts = list(path.relative_to(REPO).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = (path, ast.parse(path.read_text(), str(path)))
    return out


MODULES = modules()


def is_package(name: str) -> bool:
    return MODULES[name][0].name == "__init__.py"


# -- docstrings ------------------------------------------------------------------------------------
SECTION = re.compile(r"^\s*(Parameters|Returns|Yields|Raises|Attributes|Notes)\s*\n\s*-{3,}\s*$",
                     re.M)


def sections(doc: str) -> dict[str, str]:
    """numpydoc section title -> its text."""
    marks = list(SECTION.finditer(doc))
    return {m[1]: doc[m.end():marks[i + 1].start() if i + 1 < len(marks) else len(doc)]
            for i, m in enumerate(marks)}


def documented_names(text: str) -> set[str]:
    """Parameter names of a numpydoc section: the `a, b : type` (or bare `a`) entry lines."""
    names = set()
    for line in text.splitlines():
        m = re.match(r"^(\s*)([A-Za-z_*][\w*, ]*?)\s*(:.*)?$", line)
        if m and line.strip() and len(m[1]) <= 8:
            names.update(n.strip().lstrip("*") for n in m[2].split(","))
    return names


def parameters(node) -> list[str]:
    a = node.args
    names = [p.arg for p in a.posonlyargs + a.args + a.kwonlyargs]
    names += [p.arg for p in (a.vararg, a.kwarg) if p is not None]
    return [n for n in names if n not in ("self", "cls")]


def returns_value(node) -> bool:
    """A `return <value>` in the function itself (not in a nested function)."""
    def walk(n):
        for child in ast.iter_child_nodes(n):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda,
                                  ast.ClassDef)):
                continue
            if isinstance(child, ast.Return) and child.value is not None and not (
                    isinstance(child.value, ast.Constant) and child.value.value is None):
                return True
            if walk(child):
                return True
        return False
    return walk(node)


def is_property(node) -> bool:
    return any(isinstance(d, ast.Name) and d.id == "property" for d in node.decorator_list)


def class_parameters(node: ast.ClassDef) -> list[str]:
    """The constructor's parameters: __init__'s, else the dataclass fields."""
    for child in node.body:
        if isinstance(child, ast.FunctionDef) and child.name == "__init__":
            return parameters(child)
    dataclass = any("dataclass" in ast.unparse(d) for d in node.decorator_list)
    if not dataclass:
        return []
    return [c.target.id for c in node.body if isinstance(c, ast.AnnAssign)
            and isinstance(c.target, ast.Name)]


def public_api():
    """(qualified name, node) of the public classes, functions and methods of PACKAGES."""
    for name, (_, tree) in MODULES.items():
        if any(p.startswith("_") for p in name.split(".")):
            continue
        for node in tree.body:
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and not node.name.startswith("_"):
                yield f"{name}.{node.name}", node
                if isinstance(node, ast.ClassDef):
                    for child in node.body:
                        if isinstance(child, ast.FunctionDef) and not child.name.startswith("_"):
                            yield f"{name}.{node.name}.{child.name}", child


def docstring_problems(qualname: str, node) -> list[str]:
    doc = ast.get_docstring(node)
    if not doc:
        return [f"{qualname}: no docstring"]
    found = sections(doc)
    if isinstance(node, ast.ClassDef):
        params = class_parameters(node)
    else:
        params = [] if is_property(node) else parameters(node)
    out = []
    if params:
        missing = set(params) - documented_names(found.get("Parameters", ""))
        if missing:
            out.append(f"{qualname}: Parameters section lacks {sorted(missing)}")
    if isinstance(node, ast.FunctionDef) and not is_property(node) and returns_value(node) \
            and not ({"Returns", "Yields"} & set(found)):
        out.append(f"{qualname}: returns a value but has no Returns section")
    return out


def test_public_api_has_numpydoc_docstrings():
    problems = [p for q, n in public_api() for p in docstring_problems(q, n)]
    assert not problems, f"{len(problems)} problems:\n" + "\n".join(problems)


def test_docstring_check_sees_a_missing_parameter():
    node = ast.parse('def f(a, b):\n    """Sum.\n\n    Parameters\n    ----------\n'
                     '    a : float\n        First.\n\n    Returns\n    -------\n    float\n'
                     '    """\n    return a + b\n').body[0]
    assert docstring_problems("f", node) == ["f: Parameters section lacks ['b']"]


@pytest.mark.parametrize("name", ["controllers.experiment", "controllers.sweep"])
def test_command_packages_have_a_main(name):
    assert f"{name}.__main__" in MODULES and f"{name}.cli" in MODULES


def test_commands_do_not_import_the_model_before_the_fmu():
    """A master process must run the FMU's packaged copy of fmu_pendulum: the commands' modules
    import it only inside functions that run after the FMU is instantiated."""
    code = ("import sys, controllers.experiment.cli, controllers.sweep.cli, controllers.sweep.run; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'fmu_pendulum'))")
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"
