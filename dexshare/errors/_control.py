"""The exception tree, part: agent, blender and simulation errors (see :mod:`dexshare.errors`)."""

from __future__ import annotations

from collections.abc import Iterable

from dexshare.errors._core import DexshareError, UnknownNameError


# ------------------------------------------------------------------------------ shared control: agents, blenders
class SharedControlError(DexshareError):
    """Base of the shared-control layers, agents (:class:`AgentError`) and blend (:class:`BlendError`).

    :class:`ShapeMismatchError` sits directly under it: both layers raise it.
    """


class AgentError(SharedControlError):
    """Base of the agents layer (``dexshare.agents``): an agent cannot be fitted, run, saved or loaded."""


class BlendError(SharedControlError):
    """Base of the blend layer (``dexshare.blend``): a blender or a control ratio cannot work as asked."""


class ShapeMismatchError(SharedControlError, ValueError):
    """An array (action, state, batch) has the wrong shape; the message gives the shapes that are accepted."""

    def __init__(self, name: str, shape: tuple[int, ...], expected: Iterable[str]) -> None:
        self.name = name
        self.shape = tuple(shape)
        self.expected = tuple(expected)
        super().__init__(f"{name} has shape {self.shape}; valid shapes: {', '.join(self.expected)}")


class StateDimensionError(ShapeMismatchError, AgentError):
    """A state's last dimension is not the state dimension the agent was fitted on."""


class NonFiniteError(AgentError, ValueError):
    """An input array holds NaN or infinite values (nothing is silently replaced)."""

    def __init__(self, name: str, count: int) -> None:
        self.name = name
        self.count = count
        super().__init__(f"{name} holds {count} non-finite value(s) (NaN or inf); valid: finite numbers only")


class InvalidGammaError(BlendError, ValueError):
    """A control ratio γ (the agent's share) is outside [0, 1] or not a number; it is never clipped."""

    def __init__(self, value: object, *, expected: str = "a finite number in [0, 1] (0 = human alone, 1 = agent)"):
        self.value = value
        super().__init__(f"control ratio gamma = {value!r} is invalid: expected {expected}")


class ArbitrationModelError(BlendError, ValueError):
    """A learned arbitration (e.g. the loop's outcome schedule) is missing, unreadable or holds impossible evidence.

    The loop never falls back to another setting.
    """

    def __init__(self, path: str, problem: str, *, expected: str) -> None:
        self.path = path
        self.problem = problem
        self.expected = expected
        super().__init__(f"arbitration {path}: {problem}; expected {expected}")


class StaleArbitrationError(ArbitrationModelError):
    """A learned arbitration was made for another task or another agent than the one it is asked to serve."""


class NotFittedError(AgentError, RuntimeError):
    """An agent was asked to act, sample or save before ``fit`` (or ``load``)."""


class IncompatibleAgentError(BlendError, TypeError):
    """A blender was given an agent it cannot use (the message says which agents or settings are valid)."""


class CheckpointError(AgentError):
    """An agent checkpoint folder (``config.json`` + ``model.safetensors``) cannot be read."""

    def __init__(self, message: str, *, path: str = "") -> None:
        self.path = path
        super().__init__(f"{path}: {message}" if path else message)


class CheckpointMismatchError(CheckpointError):
    """A checkpoint does not match what was expected: agent kind, config fields or tensor shapes."""


class CheckpointCorruptError(CheckpointError):
    """A checkpoint's files disagree (config and weights of different saves) or its weights are not finite."""


class DistributedTrainingError(AgentError, RuntimeError):
    """Data-parallel training cannot run as configured (e.g. a batch not divisible by the world size)."""


class UnknownAgentError(UnknownNameError, AgentError):
    """No agent of that kind is registered (also an :class:`UnknownNameError`, a ``LookupError``)."""

    kind = "agent"


class UnknownBlenderError(UnknownNameError, BlendError):
    """No blender of that name is registered (also an :class:`UnknownNameError`, a ``LookupError``)."""

    kind = "blender"


# ------------------------------------------------------------------------------------------------------- sim
class SimError(DexshareError):
    """Base of the simulation layer (``dexshare.sim``): a simulated task cannot do what was asked."""


class UnknownTaskError(UnknownNameError, SimError):
    """No simulated task of that name is registered (also an :class:`UnknownNameError`, a ``LookupError``)."""

    kind = "task"


class InvalidActionError(SimError, ValueError):
    """An action has the wrong shape, a non-finite value, or (with ``strict_actions``) is out of its bounds."""

    def __init__(self, message: str, *, task: str = "", action: object = None) -> None:
        self.task = task
        self.action = action
        super().__init__(f"task {task!r}: {message}" if task else message)


class TaskNotResetError(SimError, RuntimeError):
    """``step`` or ``render`` was called before ``reset``."""


class InvalidSeedError(SimError, ValueError):
    """A reset seed is not ``None`` or a non-negative integer."""


class ExpertInputError(SimError, ValueError):
    """A scripted expert was given an observation that is not a state of its task (NaN, object out of reach)."""

    def __init__(self, task: str, message: str) -> None:
        self.task = task
        super().__init__(f"task {task!r} expert: {message}")
