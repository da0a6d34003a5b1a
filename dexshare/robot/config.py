"""``RobotConfig``: the schema of ``robots/<name>/robot.yaml``."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from dexshare.errors import InvalidFieldError

ROBOT_KINDS = ("hand", "gripper", "arm")
SIDES = ("left", "right", "none")
FINGERS = ("thumb", "index", "middle", "ring", "pinky")
URDF_SOURCES = ("example-robot-data", "file", "package")
MODEL_FORMATS = ("urdf", "mjcf")
#: MediaPipe's 21 hand landmarks, in order; index i is keypoint i everywhere in dexshare.
KEYPOINT_NAMES = (
    "wrist",
    "thumb_cmc", "thumb_mcp", "thumb_ip", "thumb_tip",
    "index_finger_mcp", "index_finger_pip", "index_finger_dip", "index_finger_tip",
    "middle_finger_mcp", "middle_finger_pip", "middle_finger_dip", "middle_finger_tip",
    "ring_finger_mcp", "ring_finger_pip", "ring_finger_dip", "ring_finger_tip",
    "pinky_mcp", "pinky_pip", "pinky_dip", "pinky_tip",
)  # fmt: skip
#: Keypoint index of each fingertip.
FINGERTIP_KEYPOINTS = {"thumb": 4, "index": 8, "middle": 12, "ring": 16, "pinky": 20}


@dataclass(frozen=True)
class UrdfSource:
    """Where a robot's model comes from.

    Attributes:
        source: ``example-robot-data`` (``path`` is relative to that package's ``share/example-robot-data``),
            ``file`` (``path`` is relative to the folder of the robot.yaml, or absolute) or ``package`` (``path`` is
            relative to the installed Python package ``package``, e.g. ``ghand``: the ``[hands]`` extra).
        path: the model file.
        root_link: if set, only the subtree below this link (MJCF: body) is used (e.g. one hand of a humanoid).
        package: the Python package of ``source: package``.
        format: ``urdf`` or ``mjcf`` (an MJCF is turned into a URDF at load time; needs the ``[sim]`` extra).
        mirror: reflect the model through the x-z plane of its root (a left hand from a right one's model, or the
            other way): positions and meshes are mirrored, revolute axes turned so that the same ``q`` gives the
            mirrored pose.

    """

    source: Literal["example-robot-data", "file", "package"]
    path: str
    root_link: str | None = None
    package: str | None = None
    format: Literal["urdf", "mjcf"] = "urdf"
    mirror: bool = False

    def __post_init__(self) -> None:
        if self.source not in URDF_SOURCES:
            raise InvalidFieldError("urdf.source", self.source, "one of " + ", ".join(URDF_SOURCES))
        if not self.path:
            raise InvalidFieldError("urdf.path", self.path, "a non-empty path")
        if self.source == "package" and not self.package:
            raise InvalidFieldError("urdf.package", self.package, "the Python package that ships the model")
        if self.format not in MODEL_FORMATS:
            raise InvalidFieldError("urdf.format", self.format, "one of " + ", ".join(MODEL_FORMATS))


@dataclass(frozen=True)
class MimicSpec:
    """A passive joint driven through its leader: ``q[joint] = multiplier * q[leader] + offset``.

    Attributes:
        joint: the leader joint (the URDF's ``<mimic joint=...>``).
        multiplier, offset: the coupling [rad/rad, rad] (or [m/m, m]).

    """

    joint: str
    multiplier: float = 1.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        if not self.joint:
            raise InvalidFieldError("mimic.joint", self.joint, "the name of the leader joint")


@dataclass(frozen=True)
class FrameSpec:
    """A frame added to the model at load time (a fingertip a URDF lacks): a fixed child of ``parent``.

    Attributes:
        parent: the link it is fixed to.
        xyz: its position [m] in ``parent``'s frame (same orientation).

    """

    parent: str
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class RobotConfig:
    """A robot as dexshare uses it. Loaded from ``robot.yaml`` by :func:`dexshare.load_robot`.

    Attributes:
        name: registry name.
        kind: ``hand`` (dexterous hand), ``gripper`` (parallel gripper) or ``arm`` (arm with end effector).
        side: ``left`` or ``right`` for hands, ``none`` otherwise.
        urdf: where the URDF is.
        wrist_frame: the frame that follows the human wrist (the root of a floating hand, the arm's flange).
        palm_frame: the frame aligned with the human canonical wrist frame through ``human_frame_rpy``.
        fingertips: finger name (thumb, index, middle, ring, pinky) -> fingertip frame of the robot.
        keypoints: robot frame -> MediaPipe keypoint index it corresponds to (fingertips included).
        human_frame_rpy: roll, pitch, yaw [rad] of the human canonical wrist frame expressed in ``palm_frame``
            (the rotation R_palm_human, URDF convention R = Rz(yaw) Ry(pitch) Rx(roll)).
        scaling: robot length / human length, applied to human vectors before retargeting.
        action_joints: the joint order of ``q`` everywhere in dexshare; empty means all actuated joints in URDF
            order. Mimic (passive) joints are not listed: they follow their leader.
        frames: frames to add to the model (name -> parent link and offset), e.g. fingertips a URDF lacks.
        mimic: passive joint -> its coupling to a leader; adds to, or corrects, the URDF's ``<mimic>`` tags (a
            coupling the model file lacks, or a mimic tag that names its leader wrongly).
        description: free text.

    """

    name: str
    kind: Literal["hand", "gripper", "arm"]
    side: Literal["left", "right", "none"]
    urdf: UrdfSource
    wrist_frame: str
    palm_frame: str
    fingertips: dict[str, str] = field(default_factory=dict)
    keypoints: dict[str, int] = field(default_factory=dict)
    human_frame_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scaling: float = 1.0
    action_joints: tuple[str, ...] = ()
    frames: dict[str, FrameSpec] = field(default_factory=dict)
    mimic: dict[str, MimicSpec] = field(default_factory=dict)
    description: str = ""

    def __post_init__(self) -> None:
        if not self.name or "/" in self.name:
            raise InvalidFieldError("name", self.name, "a non-empty name without '/'")
        if self.kind not in ROBOT_KINDS:
            raise InvalidFieldError("kind", self.kind, "one of " + ", ".join(ROBOT_KINDS))
        if self.side not in SIDES:
            raise InvalidFieldError("side", self.side, "one of " + ", ".join(SIDES))
        if self.kind == "hand" and self.side == "none":
            raise InvalidFieldError("side", self.side, "left or right for a hand")
        for finger in self.fingertips:
            if finger not in FINGERS:
                raise InvalidFieldError(f"fingertips.{finger}", finger, "a finger name: " + ", ".join(FINGERS))
        if self.kind in ("hand", "gripper") and len(self.fingertips) < 2:
            raise InvalidFieldError("fingertips", self.fingertips, f"at least two fingertips for a {self.kind}")
        for frame, index in self.keypoints.items():
            if not 0 <= index < len(KEYPOINT_NAMES):
                raise InvalidFieldError(f"keypoints.{frame}", index, "a MediaPipe keypoint index in 0..20")
        if not self.scaling > 0:
            raise InvalidFieldError("scaling", self.scaling, "a positive number")
        if len(set(self.action_joints)) != len(self.action_joints):
            raise InvalidFieldError("action_joints", self.action_joints, "joint names without repeats")
        for joint in self.mimic:
            if joint in self.action_joints:
                raise InvalidFieldError(f"mimic.{joint}", joint, "a passive joint, not one of action_joints")
