"""The action box an assistive agent is fitted with for a task (``Agent.fit(..., action_bounds=...)``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from dexshare.sim.base import Task

__all__ = ["agent_action_bounds"]


def agent_action_bounds(task: Task) -> tuple[np.ndarray, np.ndarray]:
    """(low (D,), high (D,)): the per-component box of every action the task accepts without clipping it.

    :func:`~dexshare.sim.bounds.action_bounds` with the three rotation components widened to ``±max_dr``: the
    task accepts ``|dr| <= max_dr``, so one axis alone may reach ``max_dr`` (a yaw-only turn), while
    ``action_bounds`` keeps each axis within ``max_dr / √3`` (the cube inside that ball, which a uniform random
    action uses). Translation within ``±max_dp`` per axis and the fingers within their limits, as there. A box
    cannot hold the ball's norm bound: an action with several large rotation components inside this box can
    still have ``|dr| > max_dr``, which the task then scales down (``info["clipped"]``).
    """
    from dexshare.sim.bounds import action_bounds

    low, high = action_bounds(task)
    low, high = low.copy(), high.copy()
    r = float(task.spec.max_dr)
    low[3:6], high[3:6] = -r, r
    return low, high
