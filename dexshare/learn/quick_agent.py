"""A diffusion agent trained in seconds on a few scripted-expert demonstrations (demos, examples, tests).

It is a real :class:`~dexshare.agents.DiffusionAgent` fitted on real MuJoCo rollouts of the task's scripted
expert, just small and briefly trained (a few hundred optimisation steps instead of the method's thousands), so
it has learnt the gist of the motion, not the task: an assistant good enough to show shared control, not one to
evaluate. :class:`QuickAgent` says how it was made.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from dexshare.errors import InvalidFieldError

if TYPE_CHECKING:
    from dexshare.agents import DiffusionAgent
    from dexshare.sim.base import Task


@dataclass(frozen=True)
class QuickAgent:
    """A quickly trained agent and how it was made.

    Attributes:
        agent: the fitted :class:`~dexshare.agents.DiffusionAgent` (state = task observation, action = task action).
        demos: expert episodes it was trained on.
        demo_successes: how many of them succeeded.
        samples: state-action pairs.
        steps: optimisation steps.
        loss_first, loss_last: the training loss at the start and the end.
        collect_s, train_s: wall time of collecting the demonstrations and of training [s].

    """

    agent: DiffusionAgent
    demos: int
    demo_successes: int
    samples: int
    steps: int
    loss_first: float
    loss_last: float
    collect_s: float
    train_s: float

    def describe(self) -> str:
        """One line: what the agent was trained on and for how long."""
        return (
            f"DiffusionAgent (K = {self.agent.steps}) trained for {self.steps} steps ({self.train_s:.1f} s) on "
            f"{self.demos} scripted-expert demonstrations ({self.demo_successes} successful, {self.samples} "
            f"samples); loss {self.loss_first:.3f} -> {self.loss_last:.3f}"
        )


def expert_demos(task: Task, episodes: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """(states (N, S), actions (N, D), episode ends (E,), successes) of the task's scripted expert."""
    states: list[np.ndarray] = []
    actions: list[np.ndarray] = []
    ends: list[int] = []
    wins = 0
    for e in range(episodes):
        expert = task.make_expert()
        obs, info = task.reset(seed + e)
        expert.reset()
        while True:
            a = np.asarray(expert.act(obs, info), dtype=float)
            states.append(np.asarray(obs, dtype=float))
            actions.append(a)
            obs, _r, terminated, truncated, info = task.step(a)
            if terminated or truncated:
                wins += int(bool(info["success"]))
                break
        ends.append(len(states))
    return np.asarray(states), np.asarray(actions), np.asarray(ends), wins


def train_quick_agent(
    task: Task, *, episodes: int = 3, steps: int = 400, seed: int = 0, hidden: int = 128
) -> QuickAgent:
    """Collect ``episodes`` scripted-expert demonstrations of ``task`` and fit a small diffusion agent for ``steps``.

    The task is used as given (its control rate is the agent's); it is left reset at the last demonstration.
    The agent keeps the task's action box (:func:`~dexshare.sim.bounds.action_box`).
    """
    from dexshare.agents import DiffusionAgent, DiffusionConfig
    from dexshare.sim.bounds import action_box

    for name, v in (("episodes", episodes), ("steps", steps)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise InvalidFieldError(name, v, "an integer >= 1")
    t0 = time.perf_counter()
    s, a, ends, wins = expert_demos(task, episodes, seed)
    t1 = time.perf_counter()
    agent = DiffusionAgent(DiffusionConfig(hidden=hidden, steps=steps, warmup_steps=min(50, steps // 4), seed=seed))
    res: Any = agent.fit(s, a, ends, action_bounds=action_box(task))
    t2 = time.perf_counter()
    return QuickAgent(agent, episodes, wins, len(s), steps, float(res.loss_first), float(res.loss_last), t1 - t0,
                      t2 - t1)  # fmt: skip
