"""Lazy re-exports (PEP 562): a package names its public objects without importing their heavy modules."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any


def lazy_exports(
    package: str, names: dict[str, str], namespace: dict[str, Any]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """Module-level ``__getattr__`` and ``__dir__`` that import ``names[attr]`` on first access of ``attr``.

    Args:
        package: the package's ``__name__`` (for error messages).
        names: public name -> module that defines it, or ``"module:attribute"`` where the public name differs
            from the attribute's name there.
        namespace: the package's ``globals()``; a resolved name is cached there.

    """

    def __getattr__(name: str) -> Any:
        target = names.get(name)
        if target is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        module, _, attr = target.partition(":")
        value = getattr(importlib.import_module(module), attr or name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(names))

    return __getattr__, __dir__
