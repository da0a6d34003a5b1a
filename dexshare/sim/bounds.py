"""The action box of a task: the bounds a uniform random action (and every clip) uses."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from dexshare.sim.base import Task

__all__ = ["action_bounds"]


def action_bounds(task: Task) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of a uniform random action in the task's action space (docs/sim.md, "Actions").

    dp within ±max_dp, dr within ±max_dr/√3 per axis (so |dr| <= max_dr), fingers within the robot's joint
    limits (hand) or width in [0, 0.08] m (gripper).
    """
    spec = task.spec
    D = task.action_size
    dr = spec.max_dr / math.sqrt(3.0)
    lo = np.r_[np.full(3, -spec.max_dp), np.full(3, -dr)]
    hi = np.r_[np.full(3, spec.max_dp), np.full(3, dr)]
    if D == 7:
        return np.r_[lo, 0.0], np.r_[hi, 0.08]
    from dexshare.robot import load_robot

    robot = load_robot(spec.robot)
    return np.r_[lo, robot.lower[: D - 6]], np.r_[hi, robot.upper[: D - 6]]
