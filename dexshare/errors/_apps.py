"""The exception tree, part: operator, loop, experiment, viz and teleop errors (see :mod:`dexshare.errors`)."""

from __future__ import annotations

from collections.abc import Iterable

from dexshare.errors._core import DexshareError, UnknownNameError


# ------------------------------------------------------------------------------------------------- operators
class OperatorError(DexshareError):
    """Base of the operators layer (``dexshare.operators``): an operator cannot be built or cannot act."""


class UnknownOperatorError(UnknownNameError, OperatorError):
    """No operator of that name is registered (also an :class:`UnknownNameError`, a ``LookupError``)."""

    kind = "operator"


class OperatorActionError(OperatorError, ValueError):
    """An operator produced (or was given) an action or keypoints of the wrong shape, or non-finite values."""

    def __init__(self, what: str, value: object, expected: str) -> None:
        self.what = what
        self.value = value
        self.expected = expected
        super().__init__(f"{what}: got {value}; expected {expected}")


class OperatorCalibrationError(OperatorError, ValueError):
    """An operator calibration cannot be fitted as asked, or was not fitted for a task; names the task."""

    def __init__(self, task: str, message: str) -> None:
        self.task = task
        super().__init__(f"task {task!r}: {message}")


class CalibrationTargetError(OperatorCalibrationError):
    """A calibration target success rate outside [0, 1]."""

    def __init__(self, task: str, target: object) -> None:
        self.target = target
        super().__init__(task, f"target success {target!r} is not a rate; valid: a number in [0, 1]")


class UnreachableTargetError(OperatorCalibrationError):
    """The target success is not between the successes measured at the two ends of the severity range."""

    def __init__(self, task: str, target: float, low: tuple[float, float], high: tuple[float, float]) -> None:
        self.target, self.low, self.high = target, low, high
        ends = f"severity {low[0]:g} gives {low[1]:.3f} and severity {high[0]:g} gives {high[1]:.3f}"
        super().__init__(task, f"target success {target:g} is unreachable: {ends}; valid: a target between them")


class OperatorNotCalibratedError(OperatorCalibrationError):
    """A calibrated skill level was asked for a task the calibration file does not hold."""

    def __init__(self, task: str, path: str, calibrated: list[str]) -> None:
        self.calibrated = calibrated
        have = ", ".join(calibrated) or "none"
        fix = f"run `dexshare calibrate operator --task {task} --write`, or use skill 'expert' or a SkillLevel"
        super().__init__(task, f"no operator calibration in {path} (calibrated: {have}); {fix}")


# ------------------------------------------------------------------------------- learn: joint-learning loop
class LoopError(DexshareError):
    """Base of the learn layer (``dexshare.learn``): the collection loop or Algorithm 1 cannot run as asked."""


class NoValidEpisodesError(LoopError, ValueError):
    """A dataset holds no valid (successful) episode to train an agent on."""

    def __init__(self, root: str, episodes: int) -> None:
        self.root = root
        self.episodes = episodes
        super().__init__(
            f"dataset {root} has no successful episode among its {episodes}; valid training data: episodes with "
            "success = true (collect more episodes, or with a more skilled operator; `dexshare train --all-episodes` "
            "fits on unlabelled ones, e.g. a dataset recorded by lerobot-record)"
        )


class PriorDatasetError(LoopError, ValueError):
    """A prior-demonstrations dataset given to the loop does not fit its task (or is the loop's own dataset)."""

    def __init__(self, root: str, task: str, problem: str, expected: str) -> None:
        self.root, self.task, self.problem, self.expected = root, task, problem, expected
        super().__init__(f"prior dataset {root} does not fit task {task!r}: {problem}; valid: {expected}")


# ------------------------------------------------------------------------------------------------ experiments
class ExperimentError(DexshareError):
    """Base of the experiments layer's errors (result files, the generated results page)."""


class ResultFileError(ExperimentError, ValueError):
    """A result file (``results/NAME.json``) cannot be read or is malformed."""

    def __init__(self, path: str, message: str) -> None:
        self.path = path
        super().__init__(f"{path}: {message}")


class ResultWithoutCommandError(ResultFileError):
    """A result file names no command: a figure that no command produced is not published."""

    def __init__(self, path: str) -> None:
        super().__init__(
            path,
            "names no command; a result file must hold the dexshare command that produced it "
            "(write it with `dexshare results run --name NAME -- <command>`)",
        )


class ResultCommandError(ExperimentError, RuntimeError):
    """The command of ``dexshare results run`` failed or printed no JSON line."""

    def __init__(self, command: list[str], message: str) -> None:
        self.command = list(command)
        super().__init__(f"`dexshare {' '.join(command)}`: {message}")


# ------------------------------------------------------------------------------------------------------- viz
class VizError(DexshareError):
    """Base of the viz layer (``dexshare.viz``): a view cannot draw what it was given, or its viewer is unreachable."""


class InvalidViewInputError(VizError, ValueError):
    """An array given to a view has the wrong shape or non-finite values; the message says what was expected."""

    def __init__(self, what: str, value: object, expected: str) -> None:
        self.what = what
        self.expected = expected
        shape = getattr(value, "shape", None)
        given = f"an array of shape {shape}" if shape is not None else repr(value)
        super().__init__(f"{what}: expected {expected}, got {given}")


class ViewerServerError(VizError, RuntimeError):
    """The meshcat server did not start, or does not answer a command."""


class BrowserError(VizError, RuntimeError):
    """Headless Chromium failed to render a page (the message carries its output)."""


# ---------------------------------------------------------------------------------------------------- teleop
class TeleopError(DexshareError):
    """Base of the teleop layer (``dexshare.teleop``): the live teleoperation loop cannot run as asked."""


class GammaCommandError(TeleopError, ValueError):
    """A control-ratio command typed at run time is not understood or not allowed; the message lists valid ones."""

    def __init__(self, command: str, problem: str, valid: Iterable[str]) -> None:
        self.command = command
        self.problem = problem
        self.valid = tuple(valid)
        super().__init__(f"gamma command {command!r}: {problem}; valid commands: {', '.join(self.valid)}")


class AgentRequiredError(TeleopError, ValueError):
    """A control ratio above 0 was asked for without an agent to share control with."""

    def __init__(self, gamma: object) -> None:
        self.gamma = gamma
        super().__init__(
            f"gamma = {gamma!r} needs an agent (the agent's share of the action); valid without --agent: gamma 0 "
            "(the human alone); or pass --agent CHECKPOINT (a folder saved by Agent.save)"
        )


class ReplayError(OperatorError, ValueError):
    """A recorded keypoint stream cannot be replayed (wrong shape, too short, asked past its end)."""


class ActionFeaturesMismatchError(TeleopError, ValueError):
    """A robot's action features are not the ones the teleoperator's retargeter produces; lists both, and fits."""

    def __init__(self, robot: str, expected: Iterable[str], produced: Iterable[str], fitting: Iterable[str]) -> None:
        self.robot = robot
        self.expected = tuple(expected)
        self.produced = tuple(produced)
        self.fitting = tuple(fitting)
        missing = [n for n in self.expected if n not in self.produced]
        extra = [n for n in self.produced if n not in self.expected]
        super().__init__(
            f"robot {robot!r} expects {len(self.expected)} action features, the retargeter produces "
            f"{len(self.produced)} (missing: {missing[:8] or 'none'}, unexpected: {extra[:8] or 'none'}); valid "
            f"retargeting robots for it: {', '.join(self.fitting) or '(none registered)'}"
        )


class AgentTaskMismatchError(TeleopError, ValueError):
    """An agent was trained for another task than the robot's (its state or action size differ); lists its tasks."""

    def __init__(self, agent: str, task: str, agent_dims: tuple[int, int], task_dims: tuple[int, int],
                 fitting: Iterable[str]) -> None:  # fmt: skip
        self.agent, self.task = agent, task
        self.agent_dims, self.task_dims = agent_dims, task_dims
        self.fitting = tuple(fitting)
        super().__init__(
            f"agent {agent} maps states ({agent_dims[0]},) to actions ({agent_dims[1]},), task {task!r} has states "
            f"({task_dims[0]},) and actions ({task_dims[1]},); valid: an agent trained on {task!r} (this agent fits: "
            f"{', '.join(self.fitting) or 'no registered task'})"
        )
