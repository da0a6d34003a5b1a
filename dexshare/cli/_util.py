"""Helpers shared by the CLI modules."""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable
from typing import Any, TypeVar

import click

from dexshare.errors import DexshareError

F = TypeVar("F", bound=Callable[..., Any])


def dexshare_errors(func: F) -> F:
    """Turn a :class:`DexshareError` into a one-line CLI error (exit code 1) instead of a traceback."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except DexshareError as exc:
            raise click.ClickException(f"{type(exc).__name__}: {exc}") from exc

    return wrapper  # type: ignore[return-value]


def print_json(obj: Any) -> None:
    """Print ``obj`` as one JSON line on stdout."""
    sys.stdout.write(json.dumps(obj, sort_keys=False, default=float) + "\n")
    sys.stdout.flush()


def one_core() -> None:
    """Restrict numerical libraries to one thread (benchmarks report single-core figures)."""
    try:
        import threadpoolctl

        threadpoolctl.threadpool_limits(1)
    except ImportError:  # pragma: no cover - threadpoolctl ships with scipy's wheels' users; optional here
        pass
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)


def unit_numbers(text: str, error: Callable[[str], Exception]) -> tuple[float, ...]:
    """The comma-separated numbers of ``text``, each in [0, 1].

    Raises ``error(part)`` for the first part that is not one (an empty part included).
    """
    out = []
    for part in (p.strip() for p in text.split(",")):
        try:
            v = float(part)
        except ValueError:
            raise error(part) from None
        if not 0.0 <= v <= 1.0:
            raise error(part)
        out.append(v)
    return tuple(out)
