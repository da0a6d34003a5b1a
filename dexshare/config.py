"""Frozen-dataclass configs loaded from YAML.

A config is a ``@dataclass(frozen=True)`` whose ``__post_init__`` validates its fields (cross-field checks
included) and raises :class:`~dexshare.errors.InvalidFieldError`. YAML only ever loads *into* such a class
through :func:`from_mapping`, which rejects unknown fields (listing the valid ones), reports missing required
fields, and converts lists to tuples and nested mappings to nested configs. There is no expression language.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from dexshare.errors import ConfigError, InvalidFieldError, MissingFieldError, UnknownFieldError

C = TypeVar("C")


def _convert(value: Any, hint: Any, field: str, source: str | None) -> Any:
    """Convert a YAML value to the annotated type ``hint``, or raise :class:`InvalidFieldError`."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if hint is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(value, arg, field, source)
            except InvalidFieldError as exc:
                errors.append(exc.expected)
        raise InvalidFieldError(field, value, " or ".join(errors), source=source)
    if origin is typing.Literal:
        if value not in args:
            raise InvalidFieldError(field, value, "one of " + ", ".join(repr(a) for a in args), source=source)
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise InvalidFieldError(field, value, "a list", source=source)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{field}[{i}]", source) for i, v in enumerate(value))
        if args and len(args) != len(value):
            raise InvalidFieldError(field, value, f"a list of {len(args)} items", source=source)
        return tuple(_convert(v, a, f"{field}[{i}]", source) for i, (v, a) in enumerate(zip(value, args, strict=True)))
    if origin in (dict, Mapping) or hint is dict:
        if not isinstance(value, Mapping):
            raise InvalidFieldError(field, value, "a mapping", source=source)
        kt, vt = args if args else (Any, Any)
        return {
            _convert(k, kt, f"{field} key", source): _convert(v, vt, f"{field}.{k}", source) for k, v in value.items()
        }
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        if isinstance(value, hint):
            return value
        if not isinstance(value, Mapping):
            raise InvalidFieldError(field, value, f"a mapping for {hint.__name__}", source=source)
        return from_mapping(hint, value, source=source, prefix=f"{field}.")
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InvalidFieldError(field, value, "a number", source=source)
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise InvalidFieldError(field, value, "an integer", source=source)
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise InvalidFieldError(field, value, "true or false", source=source)
        return value
    if hint is str:
        if not isinstance(value, str):
            raise InvalidFieldError(field, value, "a string", source=source)
        return value
    if isinstance(hint, type) and not isinstance(value, hint):
        raise InvalidFieldError(field, value, f"a {hint.__name__}", source=source)
    return value


def from_mapping(cls: type[C], data: Mapping[str, Any], *, source: str | None = None, prefix: str = "") -> C:
    """Build the frozen dataclass ``cls`` from a mapping, validating field names and types.

    Raises:
        UnknownFieldError: a key is not a field of ``cls`` (the valid fields are listed).
        MissingFieldError: a field without a default is absent.
        InvalidFieldError: a value has the wrong type, or ``cls.__post_init__`` rejects it.

    """
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    if not isinstance(data, Mapping):
        raise ConfigError(f"expected a mapping for {cls.__name__}, got {type(data).__name__}", source=source)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    hints = typing.get_type_hints(cls)
    for key in data:
        if key not in fields:
            raise UnknownFieldError(prefix + str(key), [prefix + n for n in fields], source=source)
    required = [
        n for n, f in fields.items() if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]
    kwargs = {}
    for name in fields:
        if name not in data:
            if name in required:
                raise MissingFieldError(prefix + name, [prefix + r for r in required], source=source)
            continue
        kwargs[name] = _convert(data[name], hints[name], prefix + name, source)
    try:
        return cls(**kwargs)
    except InvalidFieldError as exc:
        if exc.source is None and source is not None:
            raise InvalidFieldError(exc.field, exc.value, exc.expected, source=source) from None
        raise


def load_yaml(cls: type[C], path: str | Path) -> C:
    """Load a YAML file into the frozen dataclass ``cls`` (see :func:`from_mapping`)."""
    import yaml

    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ConfigError("config file does not exist", source=str(path)) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"not valid YAML: {exc}", source=str(path)) from None
    if data is None:
        data = {}
    return from_mapping(cls, data, source=str(path))


def to_dict(config: Any) -> dict[str, Any]:
    """A JSON/YAML-ready dict of a config dataclass (tuples become lists)."""

    def plain(v: Any) -> Any:
        if isinstance(v, tuple):
            return [plain(x) for x in v]
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        return v

    return {k: plain(v) for k, v in dataclasses.asdict(config).items()}
