"""Honest efficacy check: a diffusion agent trained on expert demos rescues noisy and laggy pilots.

The 2-D task (tests/_point_task.py): reach a goal around a disk between two walls. Pilots are the scripted
expert corrupted by a uniform random action with probability ε (noisy) or by repeating the previous action
with probability p (laggy). Each condition runs the same 400 seeded start positions; the claim asserted is
that diffusion blending at γ = 0.5 raises the success rate by at least 30 percentage points, with the lower
end of the 95 % confidence interval of the difference (two independent proportions, normal approximation)
at or above 30 pp, so the difference is not luck.

The agent is the default DiffusionAgent (K = 50, lr 1e-3 constant after warm-up, 10,000 steps); with 4,000
steps it is not good enough (assisted success ~54 %).
"""

from __future__ import annotations

import _point_task as T
import numpy as np
import pytest

from dexshare.agents import DiffusionAgent, DiffusionConfig
from dexshare.blend import DiffusionBlender

EPISODES = 400
EPSILON = 0.5  # noisy pilot: random action probability
LAG = 0.95  # laggy pilot: repeat probability


@pytest.fixture(scope="module")
def agent() -> DiffusionAgent:
    states, actions, ends = T.expert_demos(np.random.default_rng(0), 40)
    agent = DiffusionAgent(DiffusionConfig())
    agent.fit(states, actions, ends)
    return agent


def _rate_gap(base: np.ndarray, assisted: np.ndarray) -> tuple[float, float]:
    p0, p1 = base.mean(), assisted.mean()
    se = np.sqrt(p0 * (1 - p0) / len(base) + p1 * (1 - p1) / len(assisted))
    return float(p1 - p0), float(p1 - p0 - 1.96 * se)


@pytest.mark.parametrize("pilot_kind", ["noisy", "laggy"])
def test_diffusion_assistance_rescues_pilot(agent, pilot_kind):
    starts = T.random_starts(np.random.default_rng(123), EPISODES)
    blender = DiffusionBlender(agent)

    def pilot(seed: int):
        rng = np.random.default_rng(seed)
        if pilot_kind == "noisy":
            return T.NoisyPilot(T.expert, EPSILON, rng)
        return T.LaggyPilot(T.expert, LAG, rng)

    base = T.rollout(pilot(7), starts)
    blend_rng = np.random.default_rng(11)
    assisted = T.rollout(pilot(7), starts, assist=lambda a_h, p: blender.blend(a_h, p, 0.5, rng=blend_rng).action)
    gap, lower = _rate_gap(base.success, assisted.success)
    msg = f"{pilot_kind}: alone {base.success.mean():.3f}, assisted {assisted.success.mean():.3f}, gap {gap:.3f}"
    print(msg + f", 95% CI lower end {lower:.3f}")
    assert gap >= 0.30, msg
    assert lower >= 0.30, msg + f", 95% CI lower end {lower:.3f}"
