"""The action boxes of a task: where a uniform random action is drawn, and every action it accepts unclipped."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from dexshare.sim.base import Task

__all__ = ["action_bounds", "action_box"]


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


def action_box(task: Task) -> tuple[np.ndarray, np.ndarray]:
    """(low (D,), high (D,)): the per-component box of every action the task accepts without clipping it.

    This is :func:`action_bounds` with the three rotation components widened to ``±max_dr``: the
    task accepts ``|dr| <= max_dr``, so one axis alone may reach ``max_dr`` (a yaw-only turn), while
    ``action_bounds`` keeps each axis within ``max_dr / √3`` (the cube inside that ball, which a uniform random
    action uses). Translation within ``±max_dp`` per axis and the fingers within their limits, as there. A box
    cannot hold the ball's norm bound: an action with several large rotation components inside this box can
    still have ``|dr| > max_dr``, which the task then scales down (``info["clipped"]``).
    """
    low, high = action_bounds(task)
    low, high = low.copy(), high.copy()
    r = float(task.spec.max_dr)
    low[3:6], high[3:6] = -r, r
    return low, high
