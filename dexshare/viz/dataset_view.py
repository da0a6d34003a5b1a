"""Episodes of a recorded dexshare dataset as view arrays (what ``dexshare viz episode`` renders).

A hand dataset's actions are ``[dp (3), dr (3), q_fingers (nq)]`` (README, Conventions). The fingers are drawn
as recorded: ``action.human`` (the operator's a_h) on the white hand, ``action`` (the executed, shared action)
on the cyan one. The wrist poses are the actions' deltas integrated from the identity (``p' = p + dp``,
``R' = exp([dr]x) R``), each hand from its own actions: the dataset does not store the world pose the episode
started from, nor the task's objects, so neither is drawn (the result's ``info`` says so).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import InvalidViewInputError
from dexshare.geometry import apply_pose_delta

if TYPE_CHECKING:
    from dexshare.robot.model import RobotModel


@dataclass(frozen=True, eq=False)
class EpisodeArrays:
    """One dataset episode as the arrays :func:`~dexshare.viz.render_episode` takes.

    Attributes:
        q_human, q_shared: (T, nq) finger joints [rad] of ``action.human`` and ``action``.
        keypoints: (T, 21, 3) [m] with NaN rows where the operator had none, or ``None`` (no such feature).
        T_world_wrist, T_world_wrist_shared: (T, 4, 4) integrated wrist poses [m] (start at the identity).
        fps: the dataset's frame rate [Hz].
        info: what is not drawn and why; the episode's task, mode and success.

    """

    q_human: np.ndarray
    q_shared: np.ndarray
    keypoints: np.ndarray | None
    T_world_wrist: np.ndarray
    T_world_wrist_shared: np.ndarray
    fps: float
    info: dict[str, Any] = field(default_factory=dict)


def integrate_wrist(actions: np.ndarray) -> np.ndarray:
    """(T, 4, 4) wrist poses after each action's ``dp, dr`` (columns 0:3, 3:6), starting from the identity.

    Pose ``i`` is the identity moved by the deltas of actions ``0..i`` in turn
    (:func:`dexshare.geometry.apply_pose_delta`).
    """
    T = np.eye(4)
    out = np.empty((len(actions), 4, 4))
    for i, a in enumerate(np.asarray(actions, dtype=float)):
        T = apply_pose_delta(T, a[:6])
        out[i] = T
    return out


def load_episode(root: str | Path, episode: int, robot: RobotModel) -> EpisodeArrays:
    """Read episode ``episode`` of the dataset at ``root`` for a hand ``robot``.

    Raises:
        InvalidViewInputError: the robot is not a hand, or the dataset's action size is not ``6 + robot.nq``.
        EpisodeNotFoundError: no such episode (the message gives the valid range).

    """
    from dexshare.datasets import DexshareDataset

    if robot.kind != "hand":
        raise InvalidViewInputError(
            "robot", robot.name, f"a hand robot (viz episode draws [dp, dr, q_fingers] actions; {robot.kind} not yet)"
        )
    ds = DexshareDataset(root)
    names = ["action", "action.human"]
    has_kp = "observation.hand_keypoints" in ds.features
    data = ds.episode(episode, names)
    a, a_h = np.asarray(data["action"], dtype=float), np.asarray(data["action.human"], dtype=float)
    if a.ndim != 2 or a.shape[1] != 6 + robot.nq:
        raise InvalidViewInputError(
            "dataset action", a, f"(T, {6 + robot.nq}) = [dp, dr, q_fingers] actions of {robot.name}"
        )
    keypoints = ds.hand_keypoints(episode) if has_kp else None
    e = ds.episodes[episode]
    info = {
        "task": e.task,
        "mode": e.mode,
        "success": e.success,
        "robot_type": ds.robot_type,
        "not_drawn": "task objects and the world pose the episode started from (not stored in the dataset); "
        "wrist poses are the action deltas integrated from the identity",
    }
    return EpisodeArrays(
        q_human=a_h[:, 6:],
        q_shared=a[:, 6:],
        keypoints=keypoints,
        T_world_wrist=integrate_wrist(a_h),
        T_world_wrist_shared=integrate_wrist(a),
        fps=float(ds.fps),
        info=info,
    )
