"""The agent's support set and the confidence blender's support gate (an extrapolating agent does not take over)."""

from __future__ import annotations

import numpy as np
import pytest
from _small_agents import S, small_data, small_diffusion

from dexshare.agents import DiffusionAgent, DiffusionConfig, load_agent
from dexshare.blend import ConfidenceBlender
from dexshare.errors import (
    CheckpointMismatchError,
    IncompatibleAgentError,
    InvalidFieldError,
    NotFittedError,
    UnknownChoiceError,
)


@pytest.fixture(scope="module")
def agent():
    return small_diffusion(200)


def test_support_distance_is_the_rms_distance_to_the_nearest_training_condition(agent):
    s, _, _ = small_data()
    assert agent.support is not None and agent.support.shape == (len(s), S)  # fewer rows than support_size
    cond = agent.normalize_cond(s[:5])
    assert np.allclose(agent.support_distance(cond), 0.0, atol=1e-3)  # training states: on the support
    far = cond + 0.5
    brute = np.sqrt(((far[:, None, :] - agent.support[None].astype(float)) ** 2).mean(-1)).min(1)
    assert np.allclose(agent.support_distance(far), brute, atol=1e-6) and np.all(brute > 0)


def test_the_support_is_subsampled_evenly_and_survives_a_checkpoint(tmp_path):
    s, a, e = small_data()
    agent = DiffusionAgent(DiffusionConfig(steps=10, hidden=16, batch_size=16, support_size=50))
    agent.fit(s, a, e)
    assert agent.support.shape == (50, S)
    agent.save(tmp_path / "ck")
    back = load_agent(tmp_path / "ck")
    assert np.array_equal(back.support, agent.support)
    q = agent.normalize_cond(s[::7] + 0.1)
    assert np.array_equal(back.support_distance(q), agent.support_distance(q))


def test_an_agent_without_a_support_set_is_refused_by_the_gate_only(tmp_path):
    s, a, e = small_data()
    bare = DiffusionAgent(DiffusionConfig(steps=10, hidden=16, batch_size=16, support_size=0))
    bare.fit(s, a, e)
    assert bare.support is None
    with pytest.raises(NotFittedError, match="support_size"):
        bare.support_distance(bare.normalize_cond(s[:2]))
    with pytest.raises(IncompatibleAgentError, match="support_radius=None"):
        ConfidenceBlender(bare)
    ConfidenceBlender(bare, support_radius=None).blend(a[:2], s[:2], 1.0, rng=0)  # the gate off: usable
    bare.save(tmp_path / "bare")
    assert load_agent(tmp_path / "bare").support is None


def test_a_checkpoint_with_a_malformed_support_is_a_named_error(agent, tmp_path):
    import torch

    good_e = torch.zeros(3, dtype=torch.int64)
    for bad in (
        {"extra.support": torch.zeros(3, S + 1), "extra.support_episode": good_e},  # wrong width
        {"extra.support": torch.zeros(3, S)},  # the episodes missing
        {"extra.support": torch.zeros(3, S), "extra.support_episode": torch.tensor([0, 2, 1])},  # out of order
    ):
        with pytest.raises(CheckpointMismatchError, match=r"extra\.support"):
            agent._restore(bad, tmp_path / "ck")


@pytest.mark.parametrize("radius", [0.0, -1.0, float("nan"), True, "0.8"])
def test_bad_support_radii_are_refused(agent, radius):
    with pytest.raises(InvalidFieldError, match="support_radius"):
        ConfidenceBlender(agent, support_radius=radius)


def test_the_gate_passes_the_human_through_off_the_support_and_is_a_no_op_on_it(agent):
    s, a, _ = small_data()
    far_human = a[:8] + 3.0 * agent.action_norm.scale  # far from the agent's samples: the ramp's top
    kw = {"z_low": 0.0, "z_high": 1e-9, "floor": 0.05}
    on = ConfidenceBlender(agent, support_radius=0.8, support_episodes=1, **kw)
    off = ConfidenceBlender(agent, support_radius=None, **kw)
    near = on.blend(far_human, s[:8], 1.0, rng=0)
    assert np.allclose(near.info["support"], 1.0) and np.allclose(near.info["weight"], 1.0)
    assert np.allclose(near.action, off.blend(far_human, s[:8], 1.0, rng=0).action)  # on the support: no change
    # a state the agent never saw (every normalised dimension 2 beyond the data): the gate closes
    unseen = s[:8] + 2.0 * agent.state_norm.scale
    r = on.blend(far_human, unseen, 1.0, rng=0)
    assert np.all(r.info["support_distance"] >= 0.8) and np.all(r.info["support"] == 0.0)
    assert np.all(r.info["weight"] == 0.0) and np.all(r.gamma == 0.0)
    assert np.array_equal(r.action, far_human)  # off the support: the human action, bit for bit (no floor share)
    # half way into the ramp (d = 0.6 R): half the weight, the floor included
    s_mid = agent.support_distance(agent.normalize_cond(unseen)) / 0.6
    mid = ConfidenceBlender(
        agent, support_radius=float(s_mid.min()), support_episodes=1, z_low=1e6, z_high=2e6, floor=0.1
    )
    w = mid.blend(far_human, unseen, 1.0, rng=0).info
    assert np.allclose(w["weight"], 0.1 * w["support"]) and np.any((w["support"] > 0) & (w["support"] < 1))
    assert np.allclose(off.blend(far_human, unseen, 1.0, rng=0).gamma, 1.0)  # without the gate: a takeover


def test_support_over_m_episodes_is_the_distance_of_the_m_th_nearest_demonstration(agent):
    s, _, e = small_data()
    assert agent.support_episode is not None and agent.support_episode.max() == len(e) - 1
    q = agent.normalize_cond(s[::9] + 0.05)
    per = np.stack(
        [
            np.sqrt(((q[:, None, :] - agent.support[agent.support_episode == i][None]) ** 2).mean(-1)).min(1)
            for i in range(len(e))
        ],
        axis=1,
    )
    for m in (1, 2, len(e)):
        assert np.allclose(agent.support_distance(q, m), np.sort(per, axis=1)[:, m - 1], atol=1e-6)
    assert np.all(np.isinf(agent.support_distance(q, len(e) + 1)))  # fewer demonstrations than m: no support
    with pytest.raises(InvalidFieldError):
        agent.support_distance(q, 0)


def test_an_agent_trained_on_fewer_than_m_episodes_never_takes_part(agent):
    s, a, e = small_data()
    gate = ConfidenceBlender(agent, support_episodes=len(e) + 1, z_low=0.0, z_high=1e-9)
    far_human = a[:6] + 3.0 * agent.action_norm.scale
    r = gate.blend(far_human, s[:6], 1.0, rng=0)
    assert np.array_equal(r.action, far_human) and np.all(r.gamma == 0.0)
    with pytest.raises(InvalidFieldError, match="support_episodes"):
        ConfidenceBlender(agent, support_episodes=0)


def test_bench_assist_arms_spell_the_gate():
    from dexshare.experiments.assist import parse_arms

    arms = parse_arms("0,confidence@0.5x3,confidence@off,confidence/0.1@1.2,1")
    assert arms == ("0", "confidence@0.5x3", "confidence@off", "confidence/0.1@1.2", "1")
    for bad in ("confidence@0", "confidence@0.5x0", "confidence@0.5x1.5", "confidence@x3"):
        with pytest.raises((InvalidFieldError, UnknownChoiceError)):
            parse_arms(bad)
