"""``Retargeter``: the plug point that turns human hand keypoints into robot joints (and actions)."""

from __future__ import annotations

import abc
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import HandednessError, InvalidFieldError, UnknownChoiceError
from dexshare.hand.keypoints import HandKeypoints, check_hand_geometry
from dexshare.retarget.objectives import hand_methods
from dexshare.retarget.solver import SOLVER_ALIASES, SOLVERS, SolverConfig

if TYPE_CHECKING:
    from dexshare.robot.model import RobotModel

#: The methods of the robots that are not dexterous hands (a gripper, an arm with a gripper).
OTHER_METHODS = ("gripper", "arm")
#: The built-in methods: the hand methods of :data:`~dexshare.retarget.objectives.HAND_OBJECTIVES`, then
#: ``OTHER_METHODS``. ``RetargetConfig`` also accepts hand methods registered later.
METHODS = (*hand_methods(), *OTHER_METHODS)


@dataclass(frozen=True)
class RetargetConfig:
    """How to retarget.

    Attributes:
        method: ``vector``, ``position``, ``dexpilot`` (dexterous hands; any name registered in
            :data:`~dexshare.retarget.objectives.HAND_OBJECTIVES`), ``gripper`` (parallel grippers), ``arm`` (an arm
            with a gripper: wrist delta -> end-effector target -> arm IK),
        solver: ``lm`` (batched Levenberg-Marquardt on the robot's chains, default) or ``placo``; ``gn``, a
            deprecated alias of ``lm``, is accepted and stored as ``lm``.
        mirror: mirror keypoints of the other hand instead of raising :class:`HandednessError`.
        scaling: robot length / human length; ``None`` takes ``robot.yaml``'s ``scaling``.
        solver_config: iterations, tolerance, smoothness and self-collision weights.
        self_collision: keep fingertips of different fingers ``solver_config.collision_margin`` apart.
        pinch_on_m, pinch_off_m: DexPilot hysteresis: a thumb-finger pair starts pinching when the human tips are
            closer than ``pinch_on_m`` and stops when they are farther than ``pinch_off_m`` [m].
        pinch_distance_m: target distance [m] between the robot's tip frames of a pinching pair.
        pinch_weight: weight of a pinching pair's term relative to the others.
        R_world_ref: (3, 3) rotation from the keypoints' reference frame (the camera, for an estimator) to the
            robot's world frame, applied to the wrist delta ``[dp, dr]``; ``None`` is the identity.
        translation_scale: robot metres per human metre of wrist motion.
        fresh_starts: on a frame with no previous answer (the first, or after ``reset()``), a hand retargeter also
            solves from this many more starts (the joint ranges at even fractions) and keeps, finger by finger,
            the best fit; 0 starts from the neutral pose alone.
        fresh_restarts, restart_error_m: on such a frame, while a finger's best fit still leaves one of its terms
            farther than ``restart_error_m`` [m] from its target (another branch of its inverse kinematics, or a
            joint held at a limit), up to ``fresh_restarts`` more starts spread over the joint box
            (:func:`~dexshare.retarget.multistart.restart_seeds`), the best fit kept finger by finger; 0 none.

    """

    method: str = "vector"
    solver: str = "lm"
    mirror: bool = False
    scaling: float | None = None
    solver_config: SolverConfig = field(default_factory=SolverConfig)
    self_collision: bool = False
    pinch_on_m: float = 0.03
    pinch_off_m: float = 0.045
    pinch_distance_m: float = 0.0
    pinch_weight: float = 5.0
    R_world_ref: tuple[tuple[float, float, float], ...] | None = None
    translation_scale: float = 1.0
    fresh_starts: int = 3
    fresh_restarts: int = 12
    restart_error_m: float = 2e-3

    def __post_init__(self) -> None:
        methods = (*hand_methods(), *OTHER_METHODS)
        if self.method not in methods:
            raise UnknownChoiceError("retargeting method", self.method, methods)
        if self.solver in SOLVER_ALIASES:
            new = SOLVER_ALIASES[self.solver]
            warnings.warn(f"solver={self.solver!r} is deprecated; use solver={new!r}", DeprecationWarning, stacklevel=3)
            object.__setattr__(self, "solver", new)
        if self.solver not in SOLVERS:
            raise UnknownChoiceError("solver", self.solver, SOLVERS)
        if self.scaling is not None and not (np.isfinite(self.scaling) and self.scaling > 0):
            raise InvalidFieldError("scaling", self.scaling, "a positive number or None")
        if not 0 < self.pinch_on_m < self.pinch_off_m:
            raise InvalidFieldError("pinch_on_m", self.pinch_on_m, f"0 < pinch_on_m < pinch_off_m={self.pinch_off_m}")
        if not (np.isfinite(self.pinch_distance_m) and self.pinch_distance_m >= 0):
            raise InvalidFieldError("pinch_distance_m", self.pinch_distance_m, "a distance >= 0 [m]")
        if not (np.isfinite(self.pinch_weight) and self.pinch_weight > 0):
            raise InvalidFieldError("pinch_weight", self.pinch_weight, "a positive weight")
        if self.R_world_ref is not None:
            R = np.asarray(self.R_world_ref, dtype=float)
            if R.shape != (3, 3) or not np.all(np.isfinite(R)) or not np.allclose(R @ R.T, np.eye(3), atol=1e-6):
                raise InvalidFieldError("R_world_ref", self.R_world_ref, "None or a 3x3 rotation matrix")
            if np.linalg.det(R) < 0:
                raise InvalidFieldError("R_world_ref", self.R_world_ref, "a proper rotation (det +1), not a reflection")
        if not (np.isfinite(self.translation_scale) and self.translation_scale > 0):
            raise InvalidFieldError("translation_scale", self.translation_scale, "a positive scale")
        if not 0 <= self.fresh_starts <= 16:
            raise InvalidFieldError("fresh_starts", self.fresh_starts, "an integer in 0..16")
        if not (isinstance(self.fresh_restarts, int) and 0 <= self.fresh_restarts <= 64):
            raise InvalidFieldError("fresh_restarts", self.fresh_restarts, "an integer in 0..64")
        if not (np.isfinite(self.restart_error_m) and self.restart_error_m > 0):
            raise InvalidFieldError("restart_error_m", self.restart_error_m, "a distance > 0 [m]")


@dataclass(frozen=True)
class RetargetResult:
    """One retargeted frame.

    Attributes:
        q: (nq,) joints in ``robot.joint_names`` order, always inside the joint limits.
        error: (T,) per-target error [m]: distance between each robot vector and its target.
        targets: the names of the targets, in ``error`` order (``frame`` or ``frame-origin``).
        action: the action of README "Conventions" (``[dp, dr, q_fingers]`` for a hand, ``[dp, dr, width]``
            for a gripper or an arm's gripper); ``dp, dr`` are zero on the first frame and after a reset.
        info: facts about the solve (iterations, converged, cost, pinch state, flags).

    """

    q: np.ndarray
    error: np.ndarray
    targets: tuple[str, ...]
    action: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)


class Retargeter(abc.ABC):
    """Keypoints -> robot joints. Subclasses implement :meth:`_retarget` on canonical, side-checked keypoints.

    :meth:`retarget` takes a :class:`HandKeypoints` (any frame; converted to the canonical wrist frame) or a
    (21, 3) array, taken as canonical-wrist-frame keypoints of the robot's own side.
    """

    def __init__(self, robot: RobotModel, config: RetargetConfig) -> None:
        self.robot = robot
        self.config = config
        self.scaling = float(config.scaling if config.scaling is not None else robot.config.scaling)
        #: the side of human hand the robot follows (right for grippers and arms).
        self.side = robot.side if robot.side in ("left", "right") else "right"
        from dexshare.retarget.wrist import WristDelta

        R_world_ref = None if config.R_world_ref is None else np.asarray(config.R_world_ref, dtype=float)
        self.wrist = WristDelta(R_world_ref, config.translation_scale)
        self.q = robot.neutral()

    @property
    def method(self) -> str:
        """The retargeting method."""
        return self.config.method

    def _prepare(self, keypoints: HandKeypoints | np.ndarray) -> HandKeypoints:
        kp = keypoints if isinstance(keypoints, HandKeypoints) else HandKeypoints(np.asarray(keypoints), side=self.side)  # type: ignore[arg-type]
        check_hand_geometry(kp)
        if kp.side != self.side:
            if not self.config.mirror:
                raise HandednessError(kp.side, self.side, hint=f"robot {self.robot.name!r}")
            kp = kp.to_wrist().mirrored()
        return kp.to_wrist()

    def retarget(self, keypoints: HandKeypoints | np.ndarray) -> RetargetResult:
        """Retarget one frame of keypoints (warm-started at, and smoothed towards, the previous answer).

        Raises:
            InvalidKeypointsError: NaN, inf or wrong shape; degenerate keypoints (``DegenerateKeypointsError``)
                or not a hand's size in metres (``KeypointScaleError``): see
                :func:`~dexshare.hand.keypoints.check_hand_geometry`.
            HandednessError: keypoints of the other hand and ``mirror=False``, or keypoints whose geometry is
                the other side's (``GeometricHandednessError``).

        """
        return self._retarget(self._prepare(keypoints))

    @abc.abstractmethod
    def _retarget(self, kp: HandKeypoints) -> RetargetResult:
        """Retarget canonical-wrist-frame keypoints of the robot's side."""

    def reset(self, q: np.ndarray | None = None) -> None:
        """Forget the previous frame: warm start and smoothness restart at ``q`` (default: the neutral pose)."""
        self.q = self.robot.neutral() if q is None else self.robot.check_q(q).copy()
        self.wrist.reset()

    def hold(self) -> RetargetResult:
        """The last command again, flagged ``tracking_lost`` (for frames without a hand), with a zero wrist delta."""
        return self._result(self.q, np.zeros(0), (), np.zeros(6), {"tracking_lost": True, "held": True})

    def action_for(self, q: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """The action of README "Conventions" for joints ``q`` and a wrist delta ``[dp, dr]`` (6)."""
        return np.concatenate([np.asarray(delta, dtype=float), self._action_tail(self.robot.check_q(q))])

    def _result(
        self, q: np.ndarray, error: np.ndarray, targets: tuple[str, ...], delta: np.ndarray, info: dict[str, Any]
    ) -> RetargetResult:
        return RetargetResult(q.copy(), error, targets, np.concatenate([delta, self._action_tail(q)]), info)

    def _action_tail(self, q: np.ndarray) -> np.ndarray:
        """The part of the action after ``[dp, dr]``: the finger joints (hands) or the width (grippers)."""
        return q.copy()
