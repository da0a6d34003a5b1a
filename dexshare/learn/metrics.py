"""Collection metrics: one record per attempt, success, horizon and collection speed.

**Operator time and collection speed.** An attempt costs the operator ``steps / control_hz`` seconds of
teleoperation plus a reset time ``reset_time_s`` (default :data:`RESET_TIME_S` = 10 s: putting the scene
back and getting ready, paid once per attempt, successful or not). Collection speed is the number of
successful episodes per hour of that operator time::

    speed = successes / (Σ steps / control_hz + attempts · reset_time_s) · 3600   [episodes / h]
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from dexshare.errors import InvalidFieldError
from dexshare.stats import wilson_interval

__all__ = ["RESET_TIME_S", "CollectionStats", "EpisodeRecord", "collection_speed", "summarize"]

RESET_TIME_S = 10.0
"""Operator time charged per attempt for resetting the scene [s] (see the module docstring)."""


@dataclass(frozen=True)
class EpisodeRecord:
    """One attempt of :func:`collect_episodes`.

    Attributes:
        seed: the task (and operator) seed of the attempt.
        success: whether the task's goal was reached.
        steps: control steps taken.
        gamma_mean: mean effective γ over the steps.
        wall_s: wall time of the attempt [s] (simulation, operator and blending).
        operator_time_s: steps / control_hz + reset time [s].
        mode: ``human`` (γ = 0 at every step) or ``shared``.
        round: the joint-learning round.
        clipped_steps: steps whose shared action the task clipped to its bounds (``info["clipped"]``).
        dataset_index: the committed episode's index in the dataset, or None (not recorded).

    """

    seed: int
    success: bool
    steps: int
    gamma_mean: float
    wall_s: float
    operator_time_s: float
    mode: str
    round: int
    clipped_steps: int = 0
    dataset_index: int | None = None


def collection_speed(successes: int, total_steps: int, attempts: int, control_hz: float, reset_time_s: float) -> float:
    """Successful episodes per hour of operator time (steps at the control rate + a reset per attempt)."""
    if control_hz <= 0 or reset_time_s < 0:
        raise InvalidFieldError("control_hz / reset_time_s", (control_hz, reset_time_s), "control_hz > 0, reset >= 0")
    hours = (total_steps / control_hz + attempts * reset_time_s) / 3600.0
    return successes / hours if hours > 0 else 0.0


@dataclass(frozen=True)
class CollectionStats:
    """Summary of a set of attempts.

    Attributes:
        episodes: attempts.
        successes: successful attempts.
        success_rate: successes / episodes.
        horizon: mean steps of the successful attempts (None if none succeeded).
        collection_speed: successful episodes per hour of operator time.
        operator_time_s: total operator time [s].
        gamma_mean: mean effective γ over all steps.
        clipped_steps: steps whose action was clipped by the task.
        wilson95: the Wilson 95 % interval of ``success_rate``.
        outcomes: each attempt's success, in attempt order (attempts on the same seeds in the same order pair
            two sets position by position: :func:`~dexshare.stats.paired_difference`).

    """

    episodes: int
    successes: int
    success_rate: float
    horizon: float | None
    collection_speed: float
    operator_time_s: float
    gamma_mean: float
    clipped_steps: int
    wilson95: tuple[float, float] = (0.0, 1.0)
    outcomes: tuple[bool, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return asdict(self)


def _rounded(interval: tuple[float, float]) -> tuple[float, float]:
    return (round(interval[0], 4), round(interval[1], 4))


def summarize(
    records: Sequence[EpisodeRecord], control_hz: float, reset_time_s: float = RESET_TIME_S
) -> CollectionStats:
    """The :class:`CollectionStats` of ``records``."""
    n = len(records)
    wins = [r for r in records if r.success]
    steps = sum(r.steps for r in records)
    return CollectionStats(
        episodes=n,
        successes=len(wins),
        success_rate=len(wins) / n if n else 0.0,
        horizon=float(np.mean([r.steps for r in wins])) if wins else None,
        collection_speed=collection_speed(len(wins), steps, n, control_hz, reset_time_s),
        operator_time_s=steps / control_hz + n * reset_time_s,
        gamma_mean=float(sum(r.gamma_mean * r.steps for r in records) / steps) if steps else 0.0,
        clipped_steps=sum(r.clipped_steps for r in records),
        wilson95=_rounded(wilson_interval(len(wins), n)),
        outcomes=tuple(bool(r.success) for r in records),
    )
