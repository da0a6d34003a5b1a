"""The dexshare exception tree.

Every error the SDK raises on bad input is a :class:`DexshareError`. Messages say what was given and, where
there is a finite set of valid choices, list them. Errors carry the data needed to debug them as attributes.

Each layer has one base class, so that a caller catches one layer's errors with one ``except``; a registry miss
(``UnknownRobotError``...) is both an :class:`UnknownNameError` (a ``LookupError``) and a class of its layer.
The generic classes are raised by every layer. Each class also keeps a builtin base (``ValueError``,
``LookupError``, ``FileNotFoundError``...), so ``except ValueError`` works too.

Layers add their own subclasses here, under the section and the base of their layer, so that the whole tree is in
one place. The list below is generated (``python tests/test_errors.py`` prints it; a test checks it):

- generic, raised by every layer: DexshareError, UnknownNameError, DuplicateNameError, UnknownChoiceError,
  MissingDependencyError, OutputNotWritableError
- ``ConfigError`` (configuration files and dataclasses, any layer): ConfigError, MissingFieldError,
  UnknownFieldError, InvalidFieldError
- ``RobotError`` (dexshare.robot): RobotError, UnknownRobotError, UrdfNotFoundError, FrameNotFoundError,
  JointNotFoundError, InvalidJointsError
- ``HandError`` (dexshare.hand): HandError, InvalidKeypointsError, DegenerateKeypointsError, KeypointScaleError,
  HandednessError, GeometricHandednessError, HandModelNotFoundError, ModelDownloadError, HandModelFormatError,
  ResultTakenError, VideoSourceError, CalibrationError
- ``RetargetError`` (dexshare.retarget): RetargetError, UnknownRetargetMethodError
- ``SharedControlError`` (dexshare.agents and dexshare.blend: AgentError, BlendError, and what both raise):
  SharedControlError, ShapeMismatchError
- ``AgentError`` (dexshare.agents): AgentError, StateDimensionError, NonFiniteError, NotFittedError,
  CheckpointError, CheckpointMismatchError, CheckpointCorruptError, DistributedTrainingError, UnknownAgentError
- ``BlendError`` (dexshare.blend): BlendError, InvalidGammaError, IncompatibleAgentError, UnknownBlenderError
- ``SimError`` (dexshare.sim): SimError, UnknownTaskError, InvalidActionError, TaskNotResetError, ExpertInputError,
  InvalidSeedError
- ``DatasetError`` (dexshare.datasets): DatasetError, DatasetNotFoundError, DatasetCorruptError, DatasetLockedError,
  DatasetMismatchError, UnknownFeatureError, MissingFeatureError, InvalidFrameError, EpisodeStateError,
  EpisodeNotFoundError
- ``OperatorError`` (dexshare.operators): OperatorError, UnknownOperatorError, OperatorActionError,
  OperatorCalibrationError, CalibrationTargetError, UnreachableTargetError, OperatorNotCalibratedError, ReplayError
- ``LoopError`` (dexshare.learn): LoopError, NoValidEpisodesError
- ``ExperimentError`` (dexshare.experiments): ExperimentError, ResultFileError, ResultWithoutCommandError,
  ResultCommandError
- ``VizError`` (dexshare.viz): VizError, InvalidViewInputError, ViewerServerError, BrowserError
- ``TeleopError`` (dexshare.teleop): TeleopError, GammaCommandError, AgentRequiredError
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


# ---------------------------------------------------------------------------------------------------- robots
class RobotError(DexshareError):
    """Base of the robot layer (``dexshare.robot``): a robot description (URDF + robot.yaml) cannot be used."""


class UnknownRobotError(UnknownNameError, RobotError):
    """No robot of that name is registered (also an :class:`UnknownNameError`, a ``LookupError``)."""

    kind = "robot"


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


class ExpertInputError(SimError, ValueError):
    """A scripted expert was given an observation that is not a state of its task (NaN, object out of reach)."""

    def __init__(self, task: str, message: str) -> None:
        self.task = task
        super().__init__(f"task {task!r} expert: {message}")


class InvalidSeedError(SimError, ValueError):
    """A reset seed is not ``None`` or a non-negative integer."""


# ------------------------------------------------------------------------------------ hand and retargeting
class HandError(DexshareError):
    """Base of the hand layer (``dexshare.hand``): keypoints, estimators, filters or the calibration failed."""


class InvalidKeypointsError(HandError, ValueError):
    """Hand keypoints have the wrong shape or non-finite values (expected (21, 3) finite [m])."""


class DegenerateKeypointsError(InvalidKeypointsError):
    """Hand keypoints do not span a hand (all at one point, or palm points collinear): no frame can be fitted."""


class KeypointScaleError(InvalidKeypointsError):
    """Hand keypoints are not of a human hand's size in metres (e.g. given in millimetres)."""


class HandednessError(HandError, ValueError):
    """Keypoints of one hand were given to a robot (or a frame fit) of the other side without mirroring."""

    def __init__(self, given: str, expected: str, *, hint: str = "") -> None:
        self.given = given
        self.expected = expected
        super().__init__(
            f"got {given} hand keypoints for a {expected} hand; valid choices: {expected} keypoints, or "
            f"mirror=True to mirror them" + (f" ({hint})" if hint else "")
        )


class GeometricHandednessError(HandednessError):
    """Keypoints labelled as one side have the other side's geometry (their chirality says so)."""

    def __init__(self, label: str, geometric: str, score_m: float) -> None:
        self.score_m = score_m
        super().__init__(
            geometric,
            label,
            hint=f"the keypoints are labelled {label} but their geometry is a {geometric} hand: fitted as a {label} "
            f"hand the fingers bend {abs(score_m) * 100:.1f} cm out of the palm instead of into it",
        )


class HandModelNotFoundError(HandError, FileNotFoundError):
    """No MediaPipe hand-landmarker model bundle was found; the message names every place looked at."""

    def __init__(self, looked: Iterable[str]) -> None:
        self.looked = tuple(looked)
        super().__init__(
            "no MediaPipe hand model (hand_landmarker.task) found; looked at, in order: " + "; ".join(self.looked)
        )


class ModelDownloadError(HandError, OSError):
    """Downloading the hand model failed (network error or checksum mismatch)."""


class HandModelFormatError(HandError, ValueError):
    """The hand model file is not a MediaPipe ``.task`` bundle (a zip archive holding the landmarker models)."""


class ResultTakenError(HandError, RuntimeError):
    """A pending MediaPipe result was converted already (``PendingResult.take()`` gives it once)."""


class VideoSourceError(HandError, OSError):
    """A video file, camera or image folder cannot be opened or read."""

    def __init__(self, source: str, message: str, *, frame: int | None = None) -> None:
        self.source = source
        self.frame = frame
        where = f" at frame {frame}" if frame is not None else ""
        super().__init__(f"{source}{where}: {message}")


class RetargetError(DexshareError):
    """Base of the retargeting layer (``dexshare.retarget``): a retargeter cannot be built or run for this robot."""


class UnknownRetargetMethodError(UnknownNameError, RetargetError):
    """No hand retargeting method (objective) of that name is registered."""

    kind = "hand retargeting method"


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


# -------------------------------------------------------------------------------------------------- datasets
class DatasetError(DexshareError):
    """Base of the datasets layer (``dexshare.datasets``): a LeRobot v3.0 dataset cannot be written or read."""


class DatasetNotFoundError(DatasetError, FileNotFoundError):
    """The folder does not hold a dataset (no ``meta/info.json``)."""

    def __init__(self, root: str, *, hint: str = "") -> None:
        self.root = root
        super().__init__(f"no dataset at {root} (meta/info.json is missing)" + (f"; {hint}" if hint else ""))


class DatasetCorruptError(DatasetError):
    """The files of a dataset disagree with each other (the message says which and how)."""

    def __init__(self, root: str, problem: str) -> None:
        self.root = root
        self.problem = problem
        super().__init__(f"dataset {root} is inconsistent: {problem}")


class DatasetLockedError(DatasetError):
    """Another writer holds the dataset's lock; only one writer may append at a time."""

    def __init__(self, root: str) -> None:
        self.root = root
        super().__init__(f"dataset {root} is open for writing by another DatasetWriter (lock file .dexshare.lock)")


class DatasetMismatchError(DatasetError, ValueError):
    """An existing dataset was reopened with a different fps, robot type or feature set."""

    def __init__(self, root: str, what: str, existing: object, given: object) -> None:
        self.root = root
        self.what = what
        self.existing = existing
        self.given = given
        super().__init__(f"dataset {root} has {what} {existing!r}, but the writer was given {given!r}")


class UnknownFeatureError(DatasetError, KeyError):
    """A frame or query names a feature the dataset does not have."""

    def __init__(self, feature: str, valid: Iterable[str]) -> None:
        self.feature = feature
        self.valid = tuple(valid)
        super().__init__(f"unknown feature {feature!r}; valid features: {_choices(self.valid)}")

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0])


class MissingFeatureError(DatasetError, ValueError):
    """A frame lacks a feature that every frame of the dataset must have."""

    def __init__(self, feature: str, required: Iterable[str]) -> None:
        self.feature = feature
        self.required = tuple(required)
        super().__init__(f"frame lacks feature {feature!r}; every frame needs: {_choices(self.required)}")


class InvalidFrameError(DatasetError, ValueError):
    """A frame value has the wrong shape or type, or is not finite."""

    def __init__(self, feature: str, value: object, expected: str) -> None:
        self.feature = feature
        self.value = value
        self.expected = expected
        super().__init__(f"feature {feature!r}: got {value}; expected {expected}")


class EpisodeStateError(DatasetError, RuntimeError):
    """A writer call came out of order (ending an empty episode, writing after close)."""


class EpisodeNotFoundError(DatasetError, IndexError):
    """An episode index is outside the dataset."""

    def __init__(self, index: object, total: int) -> None:
        self.index = index
        self.total = total
        valid = f"0 .. {total - 1}" if total else "(none: the dataset has no episodes)"
        super().__init__(f"episode {index!r} does not exist; valid episode indices: {valid}")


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
            "success = true (collect more episodes, or with a more skilled operator)"
        )


# ------------------------------------------------------------------ hand calibration, operator replay
class CalibrationError(HandError, ValueError):
    """A vision-noise calibration cannot be measured or read (the message says how to make one)."""


class ReplayError(OperatorError, ValueError):
    """A recorded keypoint stream cannot be replayed (wrong shape, too short, asked past its end)."""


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
