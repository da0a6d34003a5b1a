"""Efficacy on the real loop path: the operator people are, the shipped default arbitration, and a control.

One :class:`~dexshare.learn.loop.JointLearning` run per operator, as a user runs it: the task's prior of expert
demonstrations (:func:`~dexshare.learn.collect.collect_prior`), then rounds at the loop's default
(:data:`~dexshare.learn.collect.DEFAULT_ASSIST`), the `SimulatedHuman` behind the calibrated camera and the
retargeter. After the last round the operator is evaluated on the same held-out seeds alone (γ = 0) and at the
default. The assertions:

- the ``typical`` operator gains at least :data:`GAIN` (paired) on the default;
- **the control**: the same evaluation with the loop's agent replaced by one fitted on the same frames with the
  actions shuffled across them (the same action distribution, no knowledge of which action suits which
  state) must not show that gain: the gain comes from the agent's knowledge of the task, not from the blend
  filtering the human's action;
- the ``expert`` operator loses at most :data:`NO_HARM` (slow: a second loop).
"""

from __future__ import annotations

import numpy as np
import pytest

from dexshare.learn.collect import DEFAULT_ASSIST
from dexshare.stats import paired_difference

TASK = "gripper_drawer"
PRIOR = 20
FIT_STEPS = 4000
EVAL_EPISODES = 30
GAIN = 0.15
NO_HARM = 0.05


def _lifts(stats, alone) -> tuple[bool, float]:
    """The efficacy check: the paired gain over the operator alone on the same seeds is at least GAIN."""
    gain = paired_difference(stats.outcomes, alone.outcomes)["diff"]
    return gain >= GAIN, gain


@pytest.fixture(scope="module")
def prior(tmp_path_factory):
    from dexshare.learn.collect import collect_prior

    root = tmp_path_factory.mktemp("prior") / "prior"
    collect_prior(TASK, "simulated_human", "expert", PRIOR, root, progress=False)
    return root


def _loop(root, prior, skill):
    from dexshare.learn.loop import JointLearning, JointLearningConfig

    cfg = JointLearningConfig(
        task=TASK,
        operator="simulated_human",
        skill=skill,
        rounds=3,
        episodes=10,
        gamma=DEFAULT_ASSIST,
        retrain="refit",
        train_steps=FIT_STEPS,
        prior=str(prior),
        eval_gammas=(0.0,),
        eval_episodes=EVAL_EPISODES,
        eval_every_round=False,
    )
    jl = JointLearning(cfg, root, progress=False)
    return jl, jl.run()


def _shuffled_agent(jl, prior):
    """An agent fitted like the loop's on the same frames, with the actions permuted across all of them."""
    from dexshare.agents import DiffusionAgent
    from dexshare.datasets.reader import DexshareDataset
    from dexshare.learn.collect import prior_training_data, valid_training_data
    from dexshare.sim.bounds import action_box

    ps, pa, pends, _ = prior_training_data(prior, jl.task)
    s, a, ends, _ = valid_training_data(DexshareDataset(jl.dataset_dir))
    states, actions = np.concatenate([ps, s]), np.concatenate([pa, a])
    all_ends = np.concatenate([pends, ends + len(ps)])
    shuffled = actions[np.random.default_rng(0).permutation(len(actions))]
    agent = DiffusionAgent(jl.agent.config)
    agent.fit(states, shuffled, all_ends, steps=FIT_STEPS, action_bounds=action_box(jl.task))
    return agent


def test_the_default_lifts_a_typical_operator_on_the_loop_and_a_control_agent_does_not(tmp_path, prior):
    jl, res = _loop(tmp_path / "typical", prior, "typical")
    last = res.rounds[-1].eval
    alone, assisted = last[0.0], last[DEFAULT_ASSIST]
    ok, gain = _lifts(assisted, alone)
    msg = (
        f"typical operator: alone {alone.success_rate:.2f}, assisted {assisted.success_rate:.2f} "
        f"(paired {gain:+.2f}, mean gamma {assisted.gamma_mean:.2f}); arbitration {res.rounds[-1].arbitration}"
    )
    print(msg)
    assert ok, msg
    jl.agent = _shuffled_agent(jl, prior)  # the control: the same evaluation, an agent without the task's knowledge
    control = jl.evaluate(DEFAULT_ASSIST, EVAL_EPISODES, desc="control")
    control_ok, control_gain = _lifts(control, alone)
    print(f"control (shuffled actions): assisted {control.success_rate:.2f} (paired {control_gain:+.2f})")
    assert not control_ok, f"an agent that knows nothing of the task passes the efficacy check ({control_gain:+.2f})"


@pytest.mark.slow
def test_the_default_costs_an_expert_operator_nothing_on_the_loop(tmp_path, prior):
    _, res = _loop(tmp_path / "expert", prior, "expert")
    last = res.rounds[-1].eval
    alone, assisted = last[0.0], last[DEFAULT_ASSIST]
    loss = -paired_difference(assisted.outcomes, alone.outcomes)["diff"]
    msg = f"expert operator: alone {alone.success_rate:.2f}, assisted {assisted.success_rate:.2f} (loss {loss:+.2f})"
    print(msg)
    assert loss <= NO_HARM, msg
