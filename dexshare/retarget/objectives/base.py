"""``HandObjective``: the cost terms of one hand-retargeting method, on the robot's keypoint frames.

A method is a list of residual terms ``w (p_a(q) - p_b(q) - v)`` (:class:`ObjectiveTerm`): ``p_a`` is a robot
keypoint frame, ``p_b`` another frame or a constant point (robot root frame), and the target
``v = s R_palm_human (h_plus - h_minus)`` comes from two human keypoints ``h`` (canonical wrist frame; ``h_minus``
may be left out). Besides its terms a method may adjust targets and weights frame by frame
(:meth:`HandObjective.adjust`, DexPilot's pinch projection) and gives the inverse mapping that round-trip tests
use (:meth:`HandObjective.human_keypoints`). :class:`~dexshare.retarget.hand.HandRetargeter` turns the terms into
the solver's :class:`~dexshare.retarget.solver.Terms` and runs every method the same way.

All methods share one :class:`HandCorrespondence`: the robot's moving keypoint frames (``robot.yaml``
``keypoints``), each with its MediaPipe index, its finger and the finger's base on both sides.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from dexshare.errors import RetargetError

if TYPE_CHECKING:
    from dexshare.hand.keypoints import HandKeypoints
    from dexshare.retarget.base import RetargetConfig

#: MediaPipe indices of the fingertips (thumb, index, middle, ring, pinky).
TIP_INDICES = frozenset({4, 8, 12, 16, 20})


def keypoint_weight(index: int) -> float:
    """The weight of a per-keypoint term: 1 for a fingertip, 0.5 for the other keypoints of a finger."""
    return 1.0 if index in TIP_INDICES else 0.5


class KeypointFrame(NamedTuple):
    """One robot keypoint frame that moves with the joints, and its human counterpart.

    Attributes:
        frame: the robot frame (``robot.yaml`` ``keypoints``).
        keypoint: its MediaPipe keypoint index.
        finger: the finger of that keypoint (``thumb``, ``index``, ...).
        base_keypoint: the MediaPipe index of the finger's base keypoint (thumb CMC, finger MCPs).
        p_base: (3,) [m] the finger's base on the robot, in its root frame at the neutral pose: the origin of the
            first movable joint of the chain to ``frame``.

    """

    frame: str
    keypoint: int
    finger: str
    base_keypoint: int
    p_base: np.ndarray


@dataclass(frozen=True, eq=False)
class HandCorrespondence:
    """The robot-human keypoint correspondence that every hand method builds its terms on.

    Attributes:
        robot: the robot's name (for messages).
        entries: the moving robot keypoint frames, in ``robot.yaml`` order.
        frames: the distinct frames of ``entries``, in order: term frame indices point into it.
        scaling: robot length / human length.
        R_palm_human: (3, 3) rotation from the human canonical wrist frame to the robot's palm (root) frame.
        offset: (3,) [m] robot root frame: the mean over the fingers of ``p_base - scaling * R_palm_human @ h_base``,
            ``h_base`` the ``human_hand`` model's finger bases at its neutral pose (maps human positions to robot
            positions).
        human_neutral: (21, 3) [m] the ``human_hand`` model's keypoints at its neutral pose (canonical wrist frame;
            mirrored to a left hand for a left robot; read-only, copy before changing).

    """

    robot: str
    entries: tuple[KeypointFrame, ...]
    frames: tuple[str, ...]
    scaling: float
    R_palm_human: np.ndarray
    offset: np.ndarray
    human_neutral: np.ndarray

    def frame_index(self, frame: str) -> int:
        """Index of ``frame`` in :attr:`frames`."""
        return self.frames.index(frame)

    @property
    def tips(self) -> dict[str, KeypointFrame]:
        """The fingertip entries by finger (the last one of a finger if ``robot.yaml`` maps several)."""
        return {e.finger: e for e in self.entries if e.keypoint in TIP_INDICES}


class ObjectiveTerm(NamedTuple):
    """One residual term ``weight * (P[a] - (P[b] if b >= 0 else origin) - v)`` of a hand method.

    Attributes:
        name: the term's name in ``RetargetResult.targets``.
        a: index in :attr:`HandCorrespondence.frames` of the term's point.
        b: index of its origin frame, or -1 for the constant ``origin``.
        origin: (3,) [m] constant origin (robot root frame), used where ``b == -1``.
        weight: the term's weight.
        plus, minus: human keypoint indices of the target ``v = s R_palm_human (h[plus] - h[minus])``; ``minus``
            -1 leaves ``h[minus]`` out.

    """

    name: str
    a: int
    b: int
    origin: np.ndarray
    weight: float
    plus: int
    minus: int


class HandObjective(abc.ABC):
    """One hand-retargeting method: its terms, an optional per-frame adjustment, and the inverse mapping.

    Subclasses implement :meth:`build_terms` and :meth:`human_keypoints`; they override :meth:`adjust` and
    :meth:`reset` where the method has per-frame state. Register a subclass under a method name in
    :data:`dexshare.retarget.objectives.HAND_OBJECTIVES` to make ``load_retargeter(robot, name)`` use it.

    Args:
        correspondence: the robot-human keypoint correspondence.
        config: the retargeting configuration (method options such as the DexPilot pinch thresholds).

    Raises:
        RetargetError: the method cannot be built for this robot (for example it needs a fingertip that
            ``robot.yaml`` does not map).

    """

    def __init__(self, correspondence: HandCorrespondence, config: RetargetConfig) -> None:
        self.correspondence = correspondence
        self.config = config
        #: the method's terms, in the solver's order.
        self.terms: tuple[ObjectiveTerm, ...] = tuple(self.build_terms())
        if not self.terms:
            raise RetargetError(f"robot {correspondence.robot!r}: method {config.method!r} has no terms")

    @abc.abstractmethod
    def build_terms(self) -> list[ObjectiveTerm]:
        """The method's terms (called once, by the constructor)."""

    def adjust(
        self, kp: HandKeypoints, targets: np.ndarray, weights: np.ndarray, info: dict[str, Any]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Targets (T, 3) [m] and weights (T,) for this frame's solve; may add facts about the frame to ``info``.

        The default keeps both (and returns the arrays it was given: it must not change them in place).
        """
        return targets, weights

    @abc.abstractmethod
    def human_keypoints(self, P: np.ndarray) -> np.ndarray:
        """Human keypoints (21, 3) [m] (canonical wrist frame) whose targets the robot reaches exactly.

        Args:
            P: (len(frames), 3) [m] the robot's keypoint frames (:attr:`HandCorrespondence.frames`) in its root
                frame, at the joints to map back.

        """

    def reset(self) -> None:  # noqa: B027 - a no-op unless the method carries state between frames
        """Forget the state carried from frame to frame (nothing, unless the method has some)."""
