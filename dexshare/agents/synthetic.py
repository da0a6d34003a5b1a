"""Synthetic demonstrations for benchmarks and checks: random smooth trajectories (no simulator).

Each episode is a smooth random curve in state space (a sum of a few random sinusoids per dimension, random
phases and frequencies); the action at step t is a fixed random linear map of the state change to t + 1
plus a fixed nonlinearity of the state, so it is a deterministic, learnable function of (s_t, s_t+1). The
dimensions default to a dexterous-hand rig: 22-D actions (``[dp, dr, q_fingers]``) and 38-D states.
"""

from __future__ import annotations

import numpy as np


def smooth_demos(
    episodes: int = 10, length: int = 300, state_dim: int = 38, action_dim: int = 22, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(states (N, S), actions (N, D), episode_ends (E,)) with N = episodes * length."""
    rng = np.random.default_rng(seed)
    mix = rng.standard_normal((state_dim, action_dim)) / np.sqrt(state_dim)
    bend = rng.standard_normal((state_dim, action_dim)) / np.sqrt(state_dim)
    t = np.arange(length + 1)[:, None, None] / length
    states, actions = [], []
    for _ in range(episodes):
        freq = rng.uniform(0.3, 2.0, (1, state_dim, 3))
        phase = rng.uniform(0, 2 * np.pi, (1, state_dim, 3))
        amp = rng.uniform(0.2, 1.0, (1, state_dim, 3))
        s = (amp * np.sin(2 * np.pi * freq * t + phase)).sum(axis=-1)  # (length + 1, S)
        a = 10.0 * np.diff(s, axis=0) @ mix + 0.1 * np.tanh(s[:-1] @ bend)
        states.append(s[:-1])
        actions.append(a)
    ends = np.arange(1, episodes + 1) * length
    return np.concatenate(states), np.concatenate(actions), ends
