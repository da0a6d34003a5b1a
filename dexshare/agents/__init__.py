"""Assistive agents and baselines: the diffusion policy of the method, BC and BC-RNN.

All share the :class:`Agent` API: ``fit(states, actions, episode_ends)``, ``finetune(...)``,
``act(state, rng)``, ``reset()``, ``save(dir)`` and ``Agent.load(dir)`` (safetensors + a JSON config).
torch is imported only when a network is built or trained.
"""

from __future__ import annotations

from dexshare.agents.base import AGENTS, Agent, TrainConfig, TrainResult, load_agent
from dexshare.agents.bc import BCAgent, BCConfig, BCRNNAgent, BCRNNConfig
from dexshare.agents.diffusion import DiffusionAgent, DiffusionConfig
from dexshare.agents.normalizer import MinMaxNormalizer
from dexshare.agents.schedule import NoiseSchedule

__all__ = [
    "AGENTS",
    "Agent",
    "BCAgent",
    "BCConfig",
    "BCRNNAgent",
    "BCRNNConfig",
    "DiffusionAgent",
    "DiffusionConfig",
    "MinMaxNormalizer",
    "NoiseSchedule",
    "TrainConfig",
    "TrainResult",
    "load_agent",
]
