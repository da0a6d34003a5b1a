"""How a policy learned from demonstrations fails, and what in the demonstrations explains it.

The measurements behind ``dexshare bench autonomy``'s diagnostic columns:

- :func:`phase_labels`: the task's scripted expert's phase (``approach``, ``close``, ``lift``, ...) for every
  recorded observation, a label read from the scene alone (the experts are policies of the observation), so the
  same labels describe a demonstration and an agent's rollout;
- :func:`demonstration_stats`: what a set of demonstrations is made of: frames, episode length, the share of
  near-zero wrist moves, the share of frames inside a pause of the demonstrator
  (:func:`~dexshare.agents._arrays.active_frames`), and the share of frames per phase;
- :func:`failure_table`: for a set of evaluated episodes, how each one ended (``success``, ``timeout`` at the
  horizon, ``left_task``: an object left the task's space) and, for the failures, the phase each ended in and
  the phase it spent most of its steps in (a stall shows as a timeout that stayed in one phase);
- :func:`action_error`: the agent's action error on demonstration frames it was not trained on, in the agent's
  normalised action units (the demonstrations' range is [-1, 1]), the wrist and the finger parts apart.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import ExpertInputError

if TYPE_CHECKING:
    from dexshare.agents import Agent
    from dexshare.sim import Task

__all__ = [
    "NEAR_ZERO_MOVE_M",
    "PAUSE_WINDOW",
    "action_error",
    "demonstration_stats",
    "failure_table",
    "phase_labels",
]

NEAR_ZERO_MOVE_M = 1e-3
"""A wrist move below this norm [m per control step] counts as near zero."""
PAUSE_WINDOW = 10
"""The window [frames] :func:`demonstration_stats` finds the demonstrator's pauses with (thresholds: the
:class:`~dexshare.agents.TrainConfig` defaults of ``idle_move_m``, ``idle_turn_rad``, ``idle_fingers``)."""


def phase_labels(task: Task, states: np.ndarray) -> list[str]:
    """The task expert's phase for every observation (T, S); ``left_task`` where the expert refuses the scene."""
    expert = task.make_expert()
    expert.reset()
    out = []
    for obs in np.asarray(states, dtype=np.float64):
        try:
            expert.act(obs, {})
            out.append(str(expert.phase))
        except ExpertInputError:
            out.append("left_task")
    return out


def _shares(labels: Sequence[str]) -> dict[str, float]:
    n = max(len(labels), 1)
    return {k: round(v / n, 3) for k, v in sorted(Counter(labels).items())}


def _split(x: np.ndarray, ends: np.ndarray) -> list[np.ndarray]:
    return np.split(np.asarray(x), np.asarray(ends)[:-1])


def demonstration_stats(task: Task, states: np.ndarray, actions: np.ndarray, ends: np.ndarray) -> dict[str, Any]:
    """What the demonstrations (N, S) / (N, D) with episode ends (E,) are made of (see the module docstring)."""
    from dexshare.agents import TrainConfig
    from dexshare.agents._arrays import active_frames

    a = np.asarray(actions, dtype=np.float64)
    ends = np.asarray(ends, dtype=np.int64)
    lengths = np.diff(np.concatenate([[0], ends]))
    cfg = TrainConfig()
    active = active_frames(
        a,
        ends,
        PAUSE_WINDOW,
        move_m=cfg.idle_move_m,
        turn_rad=cfg.idle_turn_rad,
        fingers=cfg.idle_fingers,
        keep=0,
    )
    labels = [p for ep in _split(states, ends) for p in phase_labels(task, ep)]
    return {
        "frames": int(a.shape[0]),
        "episodes": int(ends.size),
        "mean_steps": round(float(lengths.mean()), 1),
        "near_zero_moves": round(float(np.mean(np.linalg.norm(a[:, :3], axis=1) < NEAR_ZERO_MOVE_M)), 3),
        "pause_frames": round(float(1.0 - active.mean()), 3),
        "phase_share": _shares(labels),
    }


def failure_table(task: Task, episodes: Sequence[tuple[np.ndarray, bool, bool]]) -> dict[str, Any]:
    """How evaluated episodes ended: ``episodes`` holds ``(states (T, S), success, left_task)`` per episode.

    Returns ``outcomes`` (counts of ``success``, ``timeout``, ``left_task``), ``failed_in`` (the phase each
    failure ended in, counted), ``stalled_in`` (for each failure, the phase it spent most steps in, counted)
    and ``phase_share`` (the share of all evaluated steps per phase).
    """
    outcomes: Counter[str] = Counter({"success": 0, "timeout": 0, "left_task": 0})
    failed_in: Counter[str] = Counter()
    stalled_in: Counter[str] = Counter()
    every: list[str] = []
    for states, success, left in episodes:
        labels = phase_labels(task, states)
        every += labels
        if success:
            outcomes["success"] += 1
            continue
        outcomes["left_task" if left else "timeout"] += 1
        if labels:
            failed_in[labels[-1]] += 1
            stalled_in[Counter(labels).most_common(1)[0][0]] += 1
    return {
        "outcomes": dict(outcomes),
        "failed_in": dict(sorted(failed_in.items())),
        "stalled_in": dict(sorted(stalled_in.items())),
        "phase_share": _shares(every),
    }


def action_error(agent: Agent, states: np.ndarray, actions: np.ndarray, ends: np.ndarray, seed: int = 0) -> dict:
    """The agent's RMS action error on demonstration frames, in its normalised action units.

    Each episode is replayed in order (the agent's state history follows the demonstration: ``reset`` at its
    start); the agent's deterministic action for each state is compared with the demonstrated one.
    ``wrist`` is the RMS over the six wrist components, ``fingers`` over the rest, ``all`` over every
    component the demonstrations vary in.
    """
    assert agent.action_norm is not None
    rng = np.random.default_rng(seed)
    err = []
    for s_ep, a_ep in zip(_split(states, ends), _split(actions, ends), strict=True):
        agent.reset()
        pred = np.stack([agent.act(s, rng, deterministic=True) for s in s_ep])
        err.append(agent.action_norm.normalize(pred) - agent.action_norm.normalize(a_ep))
    e = np.concatenate(err)
    keep = ~np.asarray(agent.action_norm.constant)
    fingers = keep.copy()
    fingers[:6] = False
    return {
        "all": round(float(np.sqrt(np.mean(e[:, keep] ** 2))), 4),
        "wrist": round(float(np.sqrt(np.mean(e[:, :6][:, keep[:6]] ** 2))), 4),
        "fingers": round(float(np.sqrt(np.mean(e[:, fingers] ** 2))), 4) if fingers.any() else 0.0,
        "frames": int(e.shape[0]),
    }
