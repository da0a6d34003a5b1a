"""The dexshare exception tree.

Every error the SDK raises on bad input is a :class:`DexshareError`. Messages say what was given and, where
there is a finite set of valid choices, list them. Errors carry the data needed to debug them as attributes.

Layers add their own subclasses here, under the section of their layer, so that the whole tree is in one place.
"""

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
    """An optional dependency is not installed; the message says what to install."""

    def __init__(self, module: str, hint: str) -> None:
        self.module = module
        super().__init__(f"{module} is required for this feature but is not importable: {hint}")


# ---------------------------------------------------------------------------------------------------- robots
class UnknownRobotError(UnknownNameError):
    """No robot of that name is registered."""

    kind = "robot"


class RobotError(DexshareError):
    """A robot description (URDF + robot.yaml) cannot be used."""


class UrdfNotFoundError(RobotError, FileNotFoundError):
    """The URDF a robot config points to does not exist."""

    def __init__(self, path: str, *, hint: str = "") -> None:
        self.path = path
        super().__init__(f"URDF not found: {path}" + (f" ({hint})" if hint else ""))


class FrameNotFoundError(RobotError, LookupError):
    """A frame named by a robot config (or asked for by a caller) is not in the URDF."""

    def __init__(self, frame: str, valid: Iterable[str], *, robot: str = "") -> None:
        self.frame = frame
        self.valid = tuple(valid)
        where = f" of robot {robot!r}" if robot else ""
        super().__init__(f"frame {frame!r} not found in the URDF{where}; valid frames: {_choices(self.valid)}")


class JointNotFoundError(RobotError, LookupError):
    """A joint named by a robot config is not a movable joint of the URDF."""

    def __init__(self, joint: str, valid: Iterable[str], *, robot: str = "") -> None:
        self.joint = joint
        self.valid = tuple(valid)
        where = f" of robot {robot!r}" if robot else ""
        super().__init__(f"joint {joint!r} not found{where}; valid joints: {_choices(self.valid)}")


class InvalidJointsError(RobotError, ValueError):
    """A joint vector has the wrong shape or non-finite values."""
