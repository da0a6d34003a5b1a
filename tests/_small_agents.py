"""Small, quickly trained agents for the shared-control unit tests (real torch training, few steps)."""

from __future__ import annotations

import numpy as np

from dexshare.agents import BCAgent, BCConfig, BCRNNAgent, BCRNNConfig, DiffusionAgent, DiffusionConfig
from dexshare.agents.synthetic import smooth_demos

S, D = 6, 4


def small_data(seed: int = 0):
    return smooth_demos(episodes=4, length=60, state_dim=S, action_dim=D, seed=seed)


def small_diffusion(steps: int = 300, **kw) -> DiffusionAgent:
    agent = DiffusionAgent(DiffusionConfig(steps=steps, finetune_steps=50, hidden=64, batch_size=64, **kw))
    agent.fit(*small_data())
    return agent


def small_agents() -> dict[str, object]:
    s, a, e = small_data()
    bc = BCAgent(BCConfig(steps=200, finetune_steps=20, hidden=32, batch_size=64))
    bc.fit(s, a, e)
    rnn = BCRNNAgent(BCRNNConfig(steps=100, finetune_steps=20, hidden=32, batch_size=32, seq_len=4))
    rnn.fit(s, a, e)
    return {"diffusion": small_diffusion(200), "bc": bc, "bc_rnn": rnn}


def random_actions(agent, n: int, rng: np.random.Generator) -> np.ndarray:
    """Actions drawn uniformly over the agent's fitted action range."""
    return rng.uniform(agent.action_norm.lo, agent.action_norm.hi, (n, agent.action_dim))
