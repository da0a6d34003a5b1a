"""Parallel-gripper retargeter: the human thumb-index aperture -> the distance between the gripper's fingers.

``width = (d - closed_m) / (open_m - closed_m) * max_width`` for the human thumb-tip to index-tip distance
``d`` [m], saturated to ``[0, max_width]`` (``info["saturated"]`` says when); ``max_width`` is the distance
between the fingers at the finger joint's upper limit. The action is ``[dp, dr, width]``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from dexshare.errors import RetargetError
from dexshare.hand.keypoints import HandKeypoints
from dexshare.retarget.base import RetargetConfig, Retargeter, RetargetResult

if TYPE_CHECKING:
    from dexshare.robot.model import RobotModel

#: Human thumb-index tip distances [m] taken as fully closed and fully open.
CLOSED_M = 0.02
OPEN_M = 0.10


def aperture_fraction(d: float) -> tuple[float, bool]:
    """The opening fraction in [0, 1] for a human thumb-index tip distance ``d`` [m], and whether it saturated."""
    u = (d - CLOSED_M) / (OPEN_M - CLOSED_M)
    return min(max(u, 0.0), 1.0), not 0.0 <= u <= 1.0


class GripperRetargeter(Retargeter):
    """Thumb-index aperture -> gripper width (see the module docstring)."""

    def __init__(self, robot: RobotModel, config: RetargetConfig) -> None:
        if robot.kind != "gripper" or robot.nq != 1:
            raise RetargetError(f"robot {robot.name!r} is not a 1-DoF gripper; valid: a robot of kind gripper")
        super().__init__(robot, config)
        tips = list(robot.config.fingertips.values())[:2]
        self._tips = tips
        p_lo = robot.frame_positions(robot.lower, tips)
        p_hi = robot.frame_positions(robot.upper, tips)
        self.min_width = float(np.linalg.norm(p_lo[0] - p_lo[1]))
        self.max_width = float(np.linalg.norm(p_hi[0] - p_hi[1]))
        self._per_unit = (self.max_width - self.min_width) / float(robot.upper[0] - robot.lower[0])

    def width(self, q: np.ndarray) -> float:
        """The distance [m] between the finger frames at ``q``."""
        p = self.robot.frame_positions(q, self._tips)
        return float(np.linalg.norm(p[0] - p[1]))

    def _retarget(self, kp: HandKeypoints) -> RetargetResult:
        d = float(np.linalg.norm(kp.positions[4] - kp.positions[8]))
        u, saturated = aperture_fraction(d)
        target = self.min_width + u * (self.max_width - self.min_width)
        q = np.array([self.robot.lower[0] + (target - self.min_width) / self._per_unit])
        q = np.clip(q, self.robot.lower, self.robot.upper)
        self.q = q
        error = np.array([abs(self.width(q) - target)])
        delta, info = self.wrist.step(kp.T_ref_wrist)
        info.update(method="gripper", human_aperture_m=d, saturated=saturated)
        return self._result(q, error, ("width",), delta, info)

    def _action_tail(self, q: np.ndarray) -> np.ndarray:
        return np.array([self.width(q)])
