"""The exception tree, part: the root and the generic errors every layer uses (see :mod:`dexshare.errors`)."""

from __future__ import annotations

from collections.abc import Iterable


def _choices(valid: Iterable[object]) -> str:
    items = sorted(str(v) for v in valid)
    return ", ".join(items) if items else "(none)"


class DexshareError(Exception):
    """Root of every error raised by dexshare."""


# ---------------------------------------------------------------------------------------------- configuration
class ConfigError(DexshareError, ValueError):
    """A configuration (YAML file or dataclass) is invalid."""

    def __init__(self, message: str, *, source: str | None = None) -> None:
        self.source = source
        super().__init__(f"{source}: {message}" if source else message)


class MissingFieldError(ConfigError):
    """A required configuration field is absent."""

    def __init__(self, field: str, required: Iterable[str], *, source: str | None = None) -> None:
        self.field = field
        self.required = tuple(required)
        super().__init__(f"missing required field {field!r}; required fields: {_choices(self.required)}", source=source)


class UnknownFieldError(ConfigError):
    """A configuration field is not part of the schema (often a typo)."""

    def __init__(self, field: str, valid: Iterable[str], *, source: str | None = None) -> None:
        self.field = field
        self.valid = tuple(valid)
        super().__init__(f"unknown field {field!r}; valid fields: {_choices(self.valid)}", source=source)


class InvalidFieldError(ConfigError):
    """A configuration field has a value of the wrong type or out of its valid range."""

    def __init__(self, field: str, value: object, expected: str, *, source: str | None = None) -> None:
        self.field = field
        self.value = value
        self.expected = expected
        super().__init__(f"field {field!r} = {value!r} is invalid: expected {expected}", source=source)


# ------------------------------------------------------------------------------------------------- registries
class UnknownNameError(DexshareError, LookupError):
    """A name was looked up in a registry that does not hold it."""

    kind = "name"

    def __init__(self, name: str, valid: Iterable[str]) -> None:
        self.name = name
        self.valid = tuple(valid)
        super().__init__(f"unknown {self.kind} {name!r}; valid choices: {_choices(self.valid)}")


class DuplicateNameError(DexshareError, ValueError):
    """A name was registered twice in the same registry."""

    def __init__(self, kind: str, name: str) -> None:
        self.name = name
        super().__init__(f"{kind} {name!r} is already registered")


class UnknownChoiceError(DexshareError, ValueError):
    """An argument takes one of a fixed set of values and got another."""

    def __init__(self, what: str, value: object, valid: Iterable[object]) -> None:
        self.what = what
        self.value = value
        self.valid = tuple(valid)
        super().__init__(f"unknown {what} {value!r}; valid choices: {_choices(self.valid)}")


class MissingDependencyError(DexshareError, ImportError):
    """An optional dependency is not installed; the message says what to install.

    ``extra`` is the ``pip install 'dexshare[EXTRA]'`` extra that brings it, where one does (see
    :mod:`dexshare.extras`).
    """

    def __init__(self, module: str, hint: str, *, extra: str | None = None) -> None:
        self.module = module
        self.extra = extra
        super().__init__(f"{module} is required for this feature but is not importable: {hint}")


# ------------------------------------------------------------------------------------------------ output files
class OutputNotWritableError(DexshareError, PermissionError):
    """An output file or folder cannot be written; checked before any work starts."""

    def __init__(self, path: str, reason: str, *, what: str = "output") -> None:
        self.path, self.reason = path, reason
        super().__init__(f"{what} {path} is not writable: {reason}; valid: a writable folder (existing or creatable)")
