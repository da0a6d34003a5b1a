"""The outcome schedule: a per-task γ chosen from the labelled attempts that collection itself records.

A real rig knows, after every attempt, whether it succeeded and at which γ it was collected. The
:class:`OutcomeSchedule` keeps, for each candidate share ("arm", ascending from γ = 0, the operator alone),
the attempts and successes recorded at it, and picks the γ of every next attempt from them:

- **The ladder** (how far the share may grow): arm 0 is always open; arm j opens once arm j − 1 has
  ``min_trials`` attempts and its success rate is at least arm 0's minus ``margin``. Assistance only grows past
  a share that did not hurt the operator, so a weak agent is held at the share where it started to cost.
- **The attempt's γ**: the highest open arm while it has fewer than ``min_trials`` attempts (it is being
  tried); otherwise the :attr:`~OutcomeSchedule.chosen` arm.
- **The choice** (:attr:`~OutcomeSchedule.chosen`, also what an evaluation uses): among the arms with at least
  ``min_trials`` attempts (arm 0 always counts), the highest posterior mean success (s + 1) / (n + 2) (a
  uniform Beta prior); ties go to the smaller share.

It is a :class:`~dexshare.blend.ControlRatio`: :meth:`~OutcomeSchedule.reset` (the start of an attempt)
fixes the attempt's γ, :meth:`~OutcomeSchedule.end_episode` records its outcome at that γ. Evidence from
elsewhere (the loop's round 0, the operator alone) enters with :meth:`~OutcomeSchedule.observe`.

- **A new agent** (:meth:`~OutcomeSchedule.new_agent`, when the loop starts collecting with the agent of
  its latest training): the evidence of the assisted
  shares was gathered with the agent before, so it is weighed by ``decay`` (the operator alone's is kept).
  A share whose weighed attempts fall below ``min_trials`` is tried again, so a share that hurt an early,
  weak agent is not closed to the better ones that follow. Counts are therefore weights, not integers.

A schedule belongs to one task and one agent: :meth:`~OutcomeSchedule.save` writes the task's name and the
agent's weights digest (:meth:`~dexshare.agents.Agent.weights_digest`) beside the evidence, and
:meth:`~OutcomeSchedule.load` refuses a file made for another task or agent
(:class:`~dexshare.errors.StaleArbitrationError`), or one that is missing or holds impossible evidence
(:class:`~dexshare.errors.ArbitrationModelError`).
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dexshare.blend.ratio import ControlRatio
from dexshare.errors import ArbitrationModelError, InvalidFieldError, InvalidGammaError, StaleArbitrationError
from dexshare.paths import write_json_atomic

__all__ = [
    "SCHEDULE_ARMS",
    "SCHEDULE_DECAY",
    "SCHEDULE_FILE",
    "SCHEDULE_MARGIN",
    "SCHEDULE_MIN_TRIALS",
    "OutcomeSchedule",
]

SCHEDULE_ARMS = (0.0, 0.25, 0.5, 0.75)
"""The candidate shares of the default schedule, γ = 0 (the operator alone) first. The largest is below 1, so
the operator always keeps part of the control: the schedule assists, it never replaces the operator."""

SCHEDULE_MIN_TRIALS = 3
"""Attempts an arm needs before it can be chosen and before the next arm opens."""

SCHEDULE_MARGIN = 0.1
"""How far below the operator alone an arm's success rate may fall and still open the next arm."""

SCHEDULE_DECAY = 0.5
"""The weight the assisted shares' evidence keeps when a new agent takes over."""

SCHEDULE_FILE = "arbitration.json"
"""The schedule's file name in a loop's run folder."""

FORMAT = "dexshare.outcome_schedule/1"


class OutcomeSchedule(ControlRatio):
    """γ per attempt from the outcomes of the attempts recorded so far (see the module docstring).

    Args:
        arms: candidate shares, strictly ascending, in [0, 1], the first 0 (the operator alone), at least 2.
        min_trials: attempts an arm needs to be chosen and to open the next arm (>= 1).
        margin: the success-rate margin of the ladder, in [0, 1].
        decay: the weight the assisted shares' evidence keeps at :meth:`new_agent`, in [0, 1].

    """

    def __init__(
        self,
        arms: Sequence[float] = SCHEDULE_ARMS,
        *,
        min_trials: int = SCHEDULE_MIN_TRIALS,
        margin: float = SCHEDULE_MARGIN,
        decay: float = SCHEDULE_DECAY,
    ) -> None:
        values = [float(a) for a in arms]
        if (
            len(values) < 2
            or values[0] != 0.0
            or any(not 0.0 <= a <= 1.0 for a in values)
            or any(b <= a for a, b in itertools.pairwise(values))
        ):
            raise InvalidFieldError("arms", tuple(arms), "at least 2 shares, strictly ascending in [0, 1], the first 0")
        if isinstance(min_trials, bool) or not isinstance(min_trials, int) or min_trials < 1:
            raise InvalidFieldError("min_trials", min_trials, "an integer >= 1")
        if isinstance(margin, bool) or not isinstance(margin, (int, float)) or not 0.0 <= margin <= 1.0:
            raise InvalidFieldError("margin", margin, "a number in [0, 1]")
        if isinstance(decay, bool) or not isinstance(decay, (int, float)) or not 0.0 <= decay <= 1.0:
            raise InvalidFieldError("decay", decay, "a number in [0, 1]")
        self.arms = tuple(values)
        self.min_trials = min_trials
        self.margin = float(margin)
        self.decay = float(decay)
        self.trials = np.zeros(len(values), dtype=np.float64)
        self.successes = np.zeros(len(values), dtype=np.float64)
        self._current: int | None = None

    # ------------------------------------------------------------------------------------------ evidence
    def _arm(self, gamma: float) -> int:
        g = float(gamma)
        if g not in self.arms:
            raise InvalidGammaError(gamma, expected=f"one of the schedule's arms {list(self.arms)}")
        return self.arms.index(g)

    def _record(self, j: int, success: bool) -> None:
        self.trials[j] += 1
        self.successes[j] += bool(success)

    def _tried(self, j: int) -> bool:
        """Whether arm ``j`` has ``min_trials`` (weighed) attempts."""
        return bool(self.trials[j] >= self.min_trials - 1e-9)

    def observe(self, gamma: float, success: bool) -> None:
        """Record one attempt collected at share ``gamma`` (one of :attr:`arms`) and whether it succeeded."""
        self._record(self._arm(gamma), success)

    def new_agent(self) -> None:
        """A new agent takes over: the assisted shares' evidence is weighed by ``decay``."""
        self.trials[1:] *= self.decay
        self.successes[1:] *= self.decay

    def rate(self, j: int) -> float:
        """Arm ``j``'s success rate (NaN without attempts)."""
        return float(self.successes[j] / self.trials[j]) if self.trials[j] else float("nan")

    def posterior_mean(self, j: int) -> float:
        """Arm ``j``'s posterior mean success under a uniform prior, (s + 1) / (n + 2)."""
        return float((self.successes[j] + 1) / (self.trials[j] + 2))

    # --------------------------------------------------------------------------------------------- policy
    @property
    def open_arms(self) -> int:
        """How many arms (from γ = 0 up) the ladder has opened."""
        n = 1
        base = self.rate(0) if self.trials[0] else 1.0
        while n < len(self.arms):
            j = n - 1
            if not self._tried(j) or self.rate(j) < base - self.margin:
                break
            n += 1
        return n

    @property
    def chosen_index(self) -> int:
        """The index of :attr:`chosen`."""
        best, value = 0, self.posterior_mean(0)
        for j in range(1, self.open_arms):
            if self._tried(j) and self.posterior_mean(j) > value:
                best, value = j, self.posterior_mean(j)
        return best

    @property
    def chosen(self) -> float:
        """The share with the best evidence so far (what an evaluation of the schedule uses)."""
        return self.arms[self.chosen_index]

    def next_index(self) -> int:
        """The arm of the next attempt: the highest open arm while it is being tried, else :attr:`chosen`."""
        top = self.open_arms - 1
        if top > 0 and not self._tried(top):
            return top
        return self.chosen_index

    @property
    def gamma(self) -> float:
        """The current attempt's γ (after :meth:`reset`), else the next attempt's."""
        return self.arms[self.next_index() if self._current is None else self._current]

    def reset(self) -> None:
        """The start of an attempt: fix its γ."""
        self._current = self.next_index()

    def end_episode(self, success: bool) -> None:
        """The end of an attempt: record its outcome at the γ it was collected at."""
        self._record(self.next_index() if self._current is None else self._current, success)
        self._current = None

    # ------------------------------------------------------------------------------------------------- I/O
    def to_dict(self) -> dict[str, Any]:
        """The arms, their evidence and the choice, JSON-ready."""
        return {
            "arms": list(self.arms),
            "trials": [float(t) for t in self.trials],
            "successes": [float(s) for s in self.successes],
            "min_trials": self.min_trials,
            "margin": self.margin,
            "decay": self.decay,
            "open_arms": self.open_arms,
            "chosen": self.chosen,
        }

    def save(self, path: str | Path, *, task: str, agent_digest: str) -> Path:
        """Write the schedule for ``task`` and the agent with weights digest ``agent_digest`` (atomically)."""
        doc = {"format": FORMAT, "task": task, "agent_weights_digest": agent_digest} | self.to_dict()
        return write_json_atomic(path, doc, indent=1)

    @classmethod
    def load(cls, path: str | Path, *, task: str, agent_digest: str) -> OutcomeSchedule:
        """The schedule saved at ``path``, refused unless it was made for ``task`` and that agent."""
        p = Path(path)
        try:
            doc = json.loads(p.read_text(encoding="utf-8"))
        except FileNotFoundError:
            expected = f"a {SCHEDULE_FILE} saved by the loop"
            raise ArbitrationModelError(str(p), "no such file", expected=expected) from None
        except (OSError, ValueError) as e:
            raise ArbitrationModelError(str(p), f"unreadable ({e})", expected="a JSON schedule") from None
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            got = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
            raise ArbitrationModelError(str(p), f"format {got!r}", expected=f"format {FORMAT!r}")
        if doc.get("task") != task:
            raise StaleArbitrationError(str(p), f"made for task {doc.get('task')!r}", expected=f"task {task!r}")
        if doc.get("agent_weights_digest") != agent_digest:
            raise StaleArbitrationError(
                str(p),
                f"made for the agent with weights {str(doc.get('agent_weights_digest'))[:16]}...",
                expected=f"the agent with weights {agent_digest[:16]}...",
            )
        try:
            sched = cls(doc["arms"], min_trials=doc["min_trials"], margin=doc["margin"], decay=doc["decay"])
            trials = [float(t) for t in doc["trials"]]
            wins = [float(s) for s in doc["successes"]]
        except (KeyError, TypeError, ValueError, InvalidFieldError) as e:
            raise ArbitrationModelError(str(p), f"malformed ({e})", expected="arms, trials, successes") from None
        bad = (
            len(trials) != len(sched.arms)
            or len(wins) != len(sched.arms)
            or not all(math.isfinite(x) for x in (*trials, *wins))
            or any(not (0 <= s <= t) for s, t in zip(wins, trials, strict=True))
        )
        if bad:
            raise ArbitrationModelError(
                str(p), f"evidence trials={trials} successes={wins}", expected="0 <= successes <= trials per arm"
            )
        sched.trials[:] = trials
        sched.successes[:] = wins
        return sched
