"""The task's scripted expert as an operator (a perfect, hand-less teleoperator)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.operators.base import Operator, OperatorAction

if TYPE_CHECKING:
    from dexshare.sim import Task

__all__ = ["ExpertOperator"]


class ExpertOperator(Operator):
    """The task's scripted expert as an operator (a perfect, hand-less teleoperator; no keypoints).

    The expert is a policy of the observation (it decides from ``obs`` alone, moves measured from the observed
    wrist), so under shared control it keeps pursuing the goal from wherever the shared action took the robot.
    """

    name = "expert"

    def __init__(self, task: Task) -> None:
        super().__init__(task.action_size)
        self.expert = task.make_expert()

    def _reset(self, seed: int | None) -> None:
        self.expert.reset()

    def _act(self, obs: Any, info: Mapping[str, Any]) -> OperatorAction:
        action = self.expert.act(np.asarray(obs), dict(info))
        return OperatorAction(action, None, {"phase": self.expert.phase})
