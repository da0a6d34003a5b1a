"""Efficacy of the confidence blender on the collection path: ``collect_episodes``, SDK operators (slow).

The loop's default (:data:`~dexshare.learn.collect.DEFAULT_ASSIST`, the outcome schedule) is tested on the loop
itself by ``tests/test_loop_efficacy.py``. Here: one MuJoCo task (``gripper_pick_place``), an agent fitted on
scripted-expert episodes (the task's action box, the loop's state history, a shortened fit), blended by
:func:`~dexshare.learn.collect.make_assist` of ``"confidence"`` (the confidence-reading diffusion blender, one
sample per step), and the same held-out seeds in every arm (paired). The
struggling operator is the scripted expert behind a :class:`~dexshare.operators.base.NoisyPilot` (ε = 0.6,
random actions uniform in the task's action box); the good operator is the scripted expert itself. The
assertions: assistance lifts the struggling operator by at least 0.2, the same measurement with the
:class:`~dexshare.blend.IdentityBlender` in the blender's place does not, and the good operator loses at most
0.05; and an agent fitted on 3 SimulatedHuman demonstrations (the loop's round-0 regime) costs the calibrated
``typical`` operator at most 0.05.
"""

from __future__ import annotations

import numpy as np
import pytest

from dexshare.blend import ConfidenceBlender, FixedRatio, IdentityBlender
from dexshare.learn.collect import EVAL_SEED_OFFSET, collect_episodes, make_assist

pytestmark = pytest.mark.slow

TASK = "gripper_pick_place"
DEMOS = 20
FIT_STEPS = 4000
EPISODES = 30
EPSILON = 0.6
SEEDS = [EVAL_SEED_OFFSET + i for i in range(EPISODES)]


@pytest.fixture(scope="module")
def setup():
    from dexshare.agents import DiffusionAgent, DiffusionConfig
    from dexshare.learn.loop import AGENT_OBS_HORIZON
    from dexshare.learn.quick_agent import expert_demos
    from dexshare.sim import make
    from dexshare.sim.bounds import action_box

    task = make(TASK)
    s, a, ends, _ = expert_demos(task, DEMOS, 0)
    agent = DiffusionAgent(DiffusionConfig(obs_horizon=AGENT_OBS_HORIZON, steps=FIT_STEPS, seed=0))
    agent.fit(s, a, ends, action_bounds=action_box(task))
    return task, agent


def _success(task, operator, blender) -> np.ndarray:
    recs = collect_episodes(task, operator, blender, FixedRatio(1.0), EPISODES, seeds=SEEDS, progress=False)
    return np.array([r.success for r in recs], dtype=float)


def _operators(task):
    from dexshare.operators.base import NoisyPilot
    from dexshare.operators.expert import ExpertOperator
    from dexshare.sim.bounds import action_bounds

    low, high = action_bounds(task)
    return NoisyPilot(ExpertOperator(task), EPSILON, low, high, seed=0), ExpertOperator(task)


def _lifts(paired_gain: float) -> bool:
    """The efficacy check: assistance lifts the struggling pilot's success by at least 0.2 on the same seeds."""
    return paired_gain >= 0.2


def test_assistance_lifts_a_struggling_operator_and_costs_a_good_one_nothing(setup):
    task, agent = setup
    struggling, good = _operators(task)
    alone = _success(task, struggling, IdentityBlender(task.action_size))
    default = make_assist("confidence", agent, consensus=1)[0]
    assert isinstance(default, ConfidenceBlender) and default.consensus == 1
    assisted = _success(task, struggling, default)
    gain = float(np.mean(assisted - alone))
    msg = f"noisy pilot: alone {alone.mean():.2f}, assisted {assisted.mean():.2f} (paired gain {gain:+.2f})"
    print(msg)
    assert _lifts(gain), msg
    # Planted defect: the assisted arm's blender replaced by IdentityBlender (no assistance). The same check must
    # reject it: its paired gain is that of the operator alone against itself.
    unassisted_gain = float(np.mean(_success(task, struggling, IdentityBlender(task.action_size)) - alone))
    assert not _lifts(unassisted_gain), f"a blender that does not assist passes the check ({unassisted_gain:+.2f})"
    good_alone = _success(task, good, IdentityBlender(task.action_size))
    good_assisted = _success(task, good, default)
    loss = float(np.mean(good_alone - good_assisted))
    good_msg = f"expert: alone {good_alone.mean():.2f}, assisted {good_assisted.mean():.2f}"
    print(good_msg)
    assert loss <= 0.05, good_msg


def test_an_early_agent_from_three_demonstrations_costs_a_decent_operator_nothing():
    """The loop's round-0 regime: an agent trained on a few episodes, the calibrated ``typical`` operator.

    Such an agent fails alone and is confidently wrong near its few demonstrations; the confidence blender's
    support gate keeps it out where fewer than 3 of them passed near the state. Without the gate
    (``confidence@off``) the same measurement takes this operator to about 0: the assertion fails.
    """
    from dexshare.experiments.assist import AssistConfig, run_assist

    arm = "confidence"  # one sample per step
    cfg = AssistConfig(task=TASK, skill="typical", arms=("0", arm), episodes=EPISODES, demos=3)
    res = run_assist(cfg)
    alone, assisted = (r for r in res["arms"])
    msg = f"typical operator: alone {alone['success']:.2f}, assisted {assisted['success']:.2f} (3 demonstrations)"
    print(msg)
    assert assisted["vs_operator_alone"]["diff"] >= -0.05, msg
