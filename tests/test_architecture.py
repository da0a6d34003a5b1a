"""The layers import only downwards: a module of a layer imports only its own layer and the layers below it.

The order is the data flow of the SDK (docs/architecture.md). Every ``import dexshare.X`` / ``from dexshare.X
import ...`` in the package is parsed, including imports inside functions and ``TYPE_CHECKING`` blocks.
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


@pytest.mark.parametrize("path", sorted(PACKAGE.rglob("*.py")), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_module_size(path):
    """No module over 600 lines (docs/architecture.md gives the reason for every one over 400)."""
    assert len(path.read_text().splitlines()) <= 600
