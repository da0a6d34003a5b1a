"""A small 2-D shared-control task for the tests: a point must reach a goal around an obstacle.

The point starts on the left, the goal is on the right, a disk obstacle sits in between and walls bound the
corridor above and below it, so the way round is a gap on either side of the disk. An episode fails when the
point touches the disk or a wall, or runs out of time. The state is the position p (2,) [m]; the action is
the displacement of one step (2,) [m], limited per component to ``A_MAX`` by the task's actuator (the task
clips it, as a motor saturates; every pilot and blender used here stays inside the limit anyway).

Everything is vectorised over a batch of B episodes: ``states (B, 2)``, ``actions (B, 2)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

A_MAX = 0.04  # actuator limit per component and step [m]
GOAL = np.array([0.9, 0.0])
GOAL_RADIUS = 0.06
OBSTACLE = np.array([0.5, 0.0])
OBSTACLE_RADIUS = 0.2
WALL_Y = 0.42  # walls at y = +-WALL_Y
GAP_Y = (OBSTACLE_RADIUS + WALL_Y) / 2.0  # the middle of the gaps between the disk and the walls
SWITCH_X = 0.55  # where the expert's target slides from the gap to the goal
X_MIN, X_MAX = -0.05, 1.0
HORIZON = 45


def random_starts(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 2) start positions on the left of the obstacle."""
    return np.stack([rng.uniform(0.0, 0.1, n), rng.uniform(-0.25, 0.25, n)], axis=1)


def expert(p: np.ndarray) -> np.ndarray:
    """The scripted expert (B, 2) -> (B, 2): steps of length ``A_MAX`` towards a moving target.

    The target slides smoothly (a sigmoid in x) from the middle of the gap on the start's side of the disk
    to the goal, so the expert's action is a smooth function of the state except on the line y = 0 before
    the disk, where it chooses a side.
    """
    p = np.atleast_2d(p)
    side = np.where(p[:, 1] >= 0.0, 1.0, -1.0)
    gap = np.stack([np.full(len(p), OBSTACLE[0] + 0.1), side * GAP_Y], axis=1)
    w = 1.0 / (1.0 + np.exp(-(p[:, 0] - SWITCH_X) / 0.04))
    target = (1.0 - w)[:, None] * gap + w[:, None] * GOAL[None, :]
    d = target - p
    return A_MAX * d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)


@dataclass
class Rollout:
    """Outcome of a batch of episodes."""

    success: np.ndarray  # (B,) bool
    crashed: np.ndarray  # (B,) bool
    steps: np.ndarray  # (B,) steps taken


def crashed(p: np.ndarray) -> np.ndarray:
    """(B,) whether positions touch the obstacle or leave the corridor."""
    hit = np.linalg.norm(p - OBSTACLE, axis=1) < OBSTACLE_RADIUS
    out = (np.abs(p[:, 1]) > WALL_Y) | (p[:, 0] < X_MIN) | (p[:, 0] > X_MAX)
    return hit | out


def rollout(pilot, starts: np.ndarray, assist=None, horizon: int = HORIZON) -> Rollout:
    """Run B episodes; ``pilot(states) -> actions``; ``assist(a_h, states) -> executed actions`` or None."""
    p = starts.copy()
    B = len(p)
    done = np.zeros(B, bool)
    success = np.zeros(B, bool)
    crash = np.zeros(B, bool)
    steps = np.zeros(B, int)
    pilot.reset(B)
    for _ in range(horizon):
        a_h = pilot(p)
        a = a_h if assist is None else assist(a_h, p)
        a = np.clip(a, -A_MAX, A_MAX)
        p = np.where(done[:, None], p, p + a)
        steps += ~done
        c = crashed(p) & ~done
        s = (np.linalg.norm(p - GOAL, axis=1) < GOAL_RADIUS) & ~done & ~c
        crash |= c
        success |= s
        done |= c | s
        if done.all():
            break
    return Rollout(success, crash, steps)


def expert_demos(rng: np.random.Generator, n: int, noise: float = 0.015) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` expert demonstrations (states, actions, episode_ends), successful ones only.

    The executed action is the expert's plus Gaussian noise (DART-style, so the demos visit states near the
    expert's path); the recorded label is the expert's action in the visited state.
    """
    states, actions, ends = [], [], []
    total = 0
    while len(ends) < n:
        p = random_starts(rng, 1)
        ep_s, ep_a = [], []
        for _ in range(HORIZON):
            a = expert(p)
            ep_s.append(p[0].copy())
            ep_a.append(a[0].copy())
            p = p + np.clip(a + noise * rng.standard_normal(a.shape), -A_MAX, A_MAX)
            if crashed(p)[0]:
                break
            if np.linalg.norm(p[0] - GOAL) < GOAL_RADIUS:
                total += len(ep_s)
                states += ep_s
                actions += ep_a
                ends.append(total)
                break
    return np.array(states), np.array(actions), np.array(ends)


class NoisyPilot:
    """A pilot that takes a uniform random action (within the actuator limit) with probability ``eps``."""

    def __init__(self, policy, eps: float, rng: np.random.Generator) -> None:
        self.policy, self.eps, self.rng = policy, eps, rng

    def reset(self, batch: int) -> None:
        pass

    def __call__(self, p: np.ndarray) -> np.ndarray:
        a = self.policy(p)
        rand = self.rng.uniform(-A_MAX, A_MAX, a.shape)
        use = self.rng.random(len(a)) < self.eps
        return np.where(use[:, None], rand, a)


class LaggyPilot:
    """A pilot that repeats its previous action with probability ``p`` (a slow or laggy operator)."""

    def __init__(self, policy, p: float, rng: np.random.Generator) -> None:
        self.policy, self.p, self.rng = policy, p, rng
        self.prev: np.ndarray | None = None

    def reset(self, batch: int) -> None:
        self.prev = None

    def __call__(self, p: np.ndarray) -> np.ndarray:
        a = self.policy(p)
        if self.prev is not None:
            lag = self.rng.random(len(a)) < self.p
            a = np.where(lag[:, None], self.prev, a)
        self.prev = a.copy()
        return a
