"""Scripted experts from privileged state: a sequence of phases, each a wrist goal pose and a finger command.

A :class:`Phase` gives, from the current ``info``, the goal wrist pose ``(p, R)`` and the finger command, and
says when it is done (goal reached and held for ``min_steps``, or its own ``until`` test). The expert moves the
*commanded* wrist pose (``info["T_world_wrist_cmd"]``) towards the goal at most ``speed`` x the action bounds
per step, so its actions always lie within bounds and are never clipped.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from dexshare.sim.base import Expert
from dexshare.sim.rotations import so3_log

Info = dict[str, Any]
PoseFn = Callable[[Info], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class Phase:
    """One step of a scripted plan.

    Attributes:
        name: what the expert is doing (``Expert.phase``).
        goal: info -> goal wrist pose (p (3,), R (3, 3)) in the world frame.
        fingers: info -> finger command (hand: 16 angles; gripper: width (1,)).
        tol: position [m] / rotation [rad] tolerance of "goal reached".
        min_steps: control steps the phase lasts at least (e.g. to let the fingers close).
        max_steps: the phase ends after this many steps even if the goal is not reached.
        until: optional extra test info -> bool that must hold for the phase to end.
        speed: fraction of the action bounds used per step.
        abort: optional test info -> bool; when it holds the plan goes to ``on_fail`` (e.g. re-approach).
        on_fail: index of the phase to go to on ``abort`` or when ``max_steps`` elapse (default: the next one).

    """

    name: str
    goal: PoseFn
    fingers: Callable[[Info], np.ndarray]
    tol: float = 0.005
    min_steps: int = 0
    max_steps: int = 200
    until: Callable[[Info], bool] | None = None
    speed: float = 0.9
    abort: Callable[[Info], bool] | None = None
    on_fail: int | None = None


class PhaseExpert(Expert):
    """An :class:`Expert` that runs a list of :class:`Phase` built by ``plan(info)`` at the first ``act``.

    Args:
        plan: info of the first step -> the phases of the episode.
        max_dp, max_dr: the task's action bounds.

    """

    def __init__(self, plan: Callable[[Info], Sequence[Phase]], max_dp: float, max_dr: float) -> None:
        self._plan_fn = plan
        self.max_dp = max_dp
        self.max_dr = max_dr
        self.reset()

    def reset(self) -> None:
        """Forget the previous episode."""
        self.phases: list[Phase] = []
        self.index = 0
        self.steps_in_phase = 0
        self.phase = "idle"

    def _advance(self, to: int | None = None) -> None:
        self.index = self.index + 1 if to is None else to
        self.steps_in_phase = 0
        self.phase = self.phases[self.index].name if self.index < len(self.phases) else "done"

    def act(self, obs: np.ndarray, info: Info) -> np.ndarray:
        """The next action from the commanded wrist pose and the privileged state in ``info``."""
        if not self.phases:
            self.phases = list(self._plan_fn(info))
            self.index, self.steps_in_phase = 0, 0
            self.phase = self.phases[0].name
        T_cmd = np.asarray(info["T_world_wrist_cmd"])
        p_cmd, R_cmd = T_cmd[:3, 3], T_cmd[:3, :3]
        while True:
            ph = self.phases[min(self.index, len(self.phases) - 1)]
            p_goal, R_goal = ph.goal(info)
            err_p = p_goal - p_cmd
            err_r = so3_log(R_goal @ R_cmd.T)
            if self.index >= len(self.phases):
                break
            reached = np.linalg.norm(err_p) <= ph.tol and np.linalg.norm(err_r) <= 10 * ph.tol
            done = reached and self.steps_in_phase >= ph.min_steps and (ph.until is None or ph.until(info))
            if done:
                self._advance()
                continue
            if self.steps_in_phase >= ph.max_steps or (ph.abort is not None and ph.abort(info)):
                self._advance(ph.on_fail)
                continue
            break
        self.steps_in_phase += 1
        dp = _limit_norm(err_p, ph.speed * self.max_dp)
        dr = _limit_norm(err_r, ph.speed * self.max_dr)
        return np.concatenate([dp, dr, np.asarray(ph.fingers(info), dtype=float).reshape(-1)])


def _limit_norm(v: np.ndarray, bound: float) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v * (bound / n) if n > bound else v.copy()


def const(value: Any) -> Callable[[Info], np.ndarray]:
    """A finger command that does not depend on the state."""
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    return lambda info: arr


def fixed(p: Any, R: Any) -> PoseFn:
    """A goal pose that does not depend on the state."""
    p, R = np.array(p, dtype=float), np.array(R, dtype=float)
    return lambda info: (p, R)
