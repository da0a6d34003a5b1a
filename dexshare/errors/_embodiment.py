"""The exception tree, part: robot, hand and retargeting errors (see :mod:`dexshare.errors`)."""

from __future__ import annotations

from collections.abc import Iterable

from dexshare.errors._core import DexshareError, UnknownNameError, _choices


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


class RobotDescriptionError(RobotError, ValueError):
    """A robot description file (URDF or MJCF) cannot be used; ``.path`` is the file, ``.element`` the element."""

    def __init__(self, path: str, element: str, message: str) -> None:
        self.path = str(path)
        self.element = element
        super().__init__(f"{self.path}: {element}: {message}")


class KinematicLoopError(RobotDescriptionError):
    """The URDF's links do not form a tree: a link has two parent joints, or a joint chain closes on itself."""


class MimicCycleError(RobotDescriptionError):
    """Mimic joints follow each other in a cycle, so no actuated joint drives them."""


class MimicLeaderNotFoundError(RobotDescriptionError, LookupError):
    """A mimic joint follows a joint that is not in the robot (``robot.yaml`` ``mimic`` can name the right one)."""


class JointLimitsError(RobotDescriptionError):
    """A movable joint has no finite limits (a ``continuous`` joint, or a ``revolute`` one without ``<limit>``)."""


class MeshNotFoundError(RobotDescriptionError, FileNotFoundError):
    """A mesh that the robot description names does not resolve to a file."""


class MjcfFeatureError(RobotDescriptionError):
    """An MJCF model uses a feature the MJCF-to-URDF extraction cannot express (ball or free joints...)."""


class NoFingertipCandidatesError(RobotDescriptionError):
    """``robots init``: the URDF has no leaf link at the end of a chain of movable joints to call a fingertip."""


class HandSideMismatchError(RobotError, ValueError):
    """A hand's ``side`` disagrees with its geometry (where its thumb and index sit in the human frame)."""

    def __init__(self, robot: str, declared: str, geometric: str, *, source: str = "", hint: str = "") -> None:
        self.robot = robot
        self.declared = declared
        self.geometric = geometric
        where = f"{source}: " if source else ""
        super().__init__(
            f"{where}robot {robot!r} is declared side: {declared} but its geometry is a {geometric} hand"
            + (f" ({hint})" if hint else "")
            + f"; valid choices: side: {geometric}, or a human_frame_rpy that puts the index on the "
            f"{'radial (+y)' if declared == 'right' else 'ulnar (-y)'} side"
        )


class PassiveJointError(RobotError, ValueError):
    """A joint command names a passive (mimic) joint: it follows its leader and cannot be commanded."""

    def __init__(self, joint: str, leader: str, *, robot: str = "", actuated: Iterable[str] = ()) -> None:
        self.joint = joint
        self.leader = leader
        self.actuated = tuple(actuated)
        where = f" of robot {robot!r}" if robot else ""
        super().__init__(
            f"joint {joint!r}{where} is passive (it mimics {leader!r}); command {leader!r} instead; "
            f"actuated joints: {_choices(self.actuated)}"
        )


class RobotYamlExistsError(RobotError, FileExistsError):
    """``dexshare robots init`` would overwrite an existing ``robot.yaml`` (pass ``--force`` to replace it)."""

    def __init__(self, path: str) -> None:
        self.path = str(path)
        super().__init__(f"{self.path} exists; valid choices: another --out, or --force to overwrite it")


class HandPackageNotFoundError(RobotError, ModuleNotFoundError):
    """The Python package that ships a robot's model (``urdf.source: package``) is not installed."""

    def __init__(self, package: str, robot: str = "") -> None:
        self.package = package
        where = f" (robot {robot!r})" if robot else ""
        super().__init__(
            f"the package {package!r} that ships this robot's model{where} is not installed; "
            f"pip install 'dexshare[hands]' (or pip install {package})"
        )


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


# ------------------------------------------------------------------ hand calibration, operator replay
class CalibrationError(HandError, ValueError):
    """A vision-noise calibration cannot be measured or read (the message says how to make one)."""
