"""The layers import only downwards: a module of a layer imports only its own layer and the layers below it.

The order is the data flow of the SDK (docs/architecture.md). Every ``import dexshare.X`` / ``from dexshare.X
import ...`` in the package is parsed, including imports inside functions and ``TYPE_CHECKING`` blocks.

No two modules import each other at run time, directly or through others, also through imports inside
functions (a circle such an import hides is still a circle); ``TYPE_CHECKING`` imports do not run and are left
out of that check.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "dexshare"

# Lowest first. "core" is the layer-free foundation every layer may use.
CORE = {"errors", "config", "paths", "registry", "_lazy", "geometry", "stats", "extras", "__init__", "__main__"}
LAYERS = (
    "robot",
    "hand",
    "retarget",
    "agents",
    "blend",
    "sim",
    "datasets",
    "operators",
    "learn",
    "experiments",
    "viz",
    "teleop",
    "cli",
)
RANK = {name: i for i, name in enumerate(LAYERS)}


def _layer(path: Path, package: Path) -> str:
    rel = path.relative_to(package)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _imports(path: Path) -> list[tuple[int, str]]:
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.lineno, node.module))
            if node.module == "dexshare":  # from dexshare import learn
                out += [(node.lineno, f"dexshare.{a.name}") for a in node.names]
    return [(line, name) for line, name in out if name.startswith("dexshare.")]


def _violations(package: Path = PACKAGE) -> list[str]:
    found = []
    for path in sorted(package.rglob("*.py")):
        src = _layer(path, package)
        for line, name in _imports(path):
            dst = name.split(".")[1]
            if dst == src or dst in CORE:
                continue
            if src in CORE:
                if src == "__init__":  # the package's lazy table names everything; it imports none of it
                    continue
                found.append(f"{path.relative_to(package)}:{line}: core module imports layer {dst!r}")
            elif dst not in RANK:
                found.append(f"{path.relative_to(package)}:{line}: {name} is in no layer of LAYERS")
            elif RANK[dst] > RANK[src]:
                found.append(f"{path.relative_to(package)}:{line}: {src} imports {dst}, a layer above it")
    return found


def test_every_package_is_a_known_layer():
    packages = {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert packages <= set(LAYERS) | CORE, f"sub-packages missing from LAYERS: {sorted(packages - set(LAYERS))}"


def test_no_upward_imports():
    assert _violations() == []


def test_the_check_can_fail(tmp_path):
    """An upward import planted in a low layer is reported."""
    fake = tmp_path / "dexshare"
    (fake / "robot").mkdir(parents=True)
    (fake / "robot" / "__init__.py").write_text("def f():\n    from dexshare.learn.loop import JointLearning\n")
    assert _violations(fake) == ["robot/__init__.py:2: robot imports learn, a layer above it"]


# ------------------------------------------------------------------------------------------ import circles
# Circles known and kept, each with its reason (the test fails when one is gone, so that the entry goes too).
KNOWN_CYCLES: dict[frozenset[str], str] = {}


def _module(path: Path, package: Path) -> str:
    parts = list(path.relative_to(package.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _runtime_imports(tree: ast.AST) -> list[tuple[str, str | None]]:
    """``(module, name)`` of every import that runs: at module level or in a function, not under TYPE_CHECKING."""
    out: list[tuple[str, str | None]] = []

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                for other in child.orelse:
                    visit(other)
                continue
            if isinstance(child, ast.Import):
                out.extend((a.name, None) for a in child.names)
            elif isinstance(child, ast.ImportFrom) and child.module and child.level == 0:
                out.extend((child.module, a.name) for a in child.names)
            visit(child)

    visit(tree)
    return out


def _import_graph(package: Path) -> dict[str, set[str]]:
    modules = {_module(p, package): p for p in package.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        edges = set()
        for module, imported in _runtime_imports(ast.parse(path.read_text(), str(path))):
            target = f"{module}.{imported}" if imported and f"{module}.{imported}" in modules else module
            if target in modules and target != name:
                edges.add(target)
        graph[name] = edges
    return graph


def _cycles(package: Path = PACKAGE) -> list[frozenset[str]]:
    """The strongly connected groups of more than one module (Tarjan), each a set of module names."""
    graph = _import_graph(package)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[frozenset[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = set()
            while True:
                w = stack.pop()
                group.add(w)
                if w == v:
                    break
            if len(group) > 1:
                found.append(frozenset(group))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return found


def test_no_import_circles():
    cycles = _cycles()
    assert [sorted(c) for c in cycles if c not in KNOWN_CYCLES] == []
    assert [sorted(c) for c in KNOWN_CYCLES if c not in cycles] == [], "a known circle is gone: drop its entry"


def test_the_circle_check_sees_an_import_inside_a_function(tmp_path):
    """Planted defect: a <-> b, b's half hidden in a function (the calibration <-> human circle of old)."""
    fake = tmp_path / "dexshare"
    (fake / "operators").mkdir(parents=True)
    (fake / "__init__.py").write_text("")
    (fake / "operators" / "__init__.py").write_text("")
    (fake / "operators" / "a.py").write_text("from dexshare.operators.b import f\n")
    (fake / "operators" / "b.py").write_text("def f():\n    from dexshare.operators.a import g\n")
    assert _cycles(fake) == [frozenset({"dexshare.operators.a", "dexshare.operators.b"})]
    (fake / "operators" / "b.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from dexshare.operators.a import g\n"
    )
    assert _cycles(fake) == []  # a type-only import does not run


# ----------------------------------------------------------------------------------- long parameter lists
MAX_PARAMETERS = 8
LONG_LIST_LAYERS = ("learn", "experiments", "operators")


def _long_parameter_lists(package: Path = PACKAGE) -> dict[str, int]:
    """``{"layer/module.py: name": count}`` of the functions over 8 parameters (``self``, ``cls`` not counted)."""
    found = {}
    for layer in LONG_LIST_LAYERS:
        for path in sorted((package / layer).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    a = node.args
                    names = [x.arg for x in (*a.posonlyargs, *a.args, *a.kwonlyargs)]
                    n = len(names) + (a.vararg is not None) + (a.kwarg is not None) - (names[:1] in (["self"], ["cls"]))
                    if n > MAX_PARAMETERS:
                        found[f"{path.relative_to(package)}: {node.name}"] = n
    return found


def test_long_parameter_lists_have_a_reason_in_the_architecture_page():
    page = (PACKAGE.parent / "docs" / "architecture.md").read_text()
    section = page.split("## Functions with more than 8 parameters", 1)[1]
    listed = {
        line.split("|")[1].strip().strip("`"): int(line.split("|")[2])
        for line in section.splitlines()
        if line.startswith("| `")
    }
    assert _long_parameter_lists() == listed  # each one listed with its count, and no stale entry


def test_the_parameter_check_can_fail(tmp_path):
    """Planted defect: a nine-parameter function in learn/ (a method's self is not counted)."""
    (tmp_path / "learn").mkdir()
    (tmp_path / "learn" / "m.py").write_text(
        "def nine(a, b, c, d, e, *, f, g, h, i):\n    pass\n\n\n"
        "class C:\n    def eight(self, a, b, c, d, e, f, g, h):\n        pass\n"
    )
    assert _long_parameter_lists(tmp_path) == {"learn/m.py: nine": 9}


# --------------------------------------------------------------------------------------------- dead code
def _unused_functions(package: Path, *elsewhere: Path) -> list[str]:
    """Module-level functions whose name appears nowhere but in their own definition (decorated ones, e.g. the
    CLI's commands, are registered by their decorator and left out)."""
    import re
    from collections import Counter

    sources = {p: p.read_text() for root in (package, *elsewhere) if root.is_dir() for p in sorted(root.rglob("*.py"))}
    words = Counter(re.findall(r"\w+", "\n".join(sources.values())))
    found = []
    for path in sorted(package.rglob("*.py")):
        for node in ast.parse(sources[path]).body:
            if isinstance(node, ast.FunctionDef) and not node.decorator_list and not node.name.startswith("__"):
                if words[node.name] <= 1:
                    found.append(f"{path.relative_to(package)}:{node.lineno}: {node.name}")
    return found


def test_no_dead_functions():
    root = PACKAGE.parent
    assert _unused_functions(PACKAGE, root / "tests", root / "examples") == []


def test_the_dead_code_check_can_fail(tmp_path):
    """Planted defect: a helper nothing calls (as ``wrap_quarter`` and ``finger_flexion`` were)."""
    fake = tmp_path / "dexshare"
    fake.mkdir()
    (fake / "m.py").write_text("def used():\n    return 1\n\n\ndef wrap_quarter(y):\n    return y\n\n\nX = used()\n")
    assert _unused_functions(fake) == ["m.py:5: wrap_quarter"]


@pytest.mark.parametrize("path", sorted(PACKAGE.rglob("*.py")), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_module_size(path):
    """No module over 600 lines (docs/architecture.md gives the reason for every one over 400)."""
    assert len(path.read_text().splitlines()) <= 600
