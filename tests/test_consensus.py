"""``DiffusionBlender(consensus=n)``: the medoid of n blends per row (one of the agent's samples, never an average)."""

from __future__ import annotations

import numpy as np
import pytest
from _small_agents import small_data, small_diffusion

from dexshare.blend import ConfidenceBlender, DiffusionBlender
from dexshare.errors import InvalidFieldError


@pytest.fixture(scope="module")
def agent():
    return small_diffusion(200)


def test_consensus_one_is_the_single_blend_bit_for_bit(agent):
    s, a, _ = small_data()
    for g in (0.3, 1.0):
        one = DiffusionBlender(agent).blend(a[:5], s[:5], g, rng=np.random.default_rng(3))
        same = DiffusionBlender(agent, consensus=1).blend(a[:5], s[:5], g, rng=np.random.default_rng(3))
        assert np.array_equal(one.action, same.action) and "consensus" not in same.info


@pytest.mark.parametrize("gamma", [0.4, 1.0])
def test_the_result_is_the_medoid_of_the_n_candidates(agent, gamma):
    s, a, _ = small_data()
    n, B = 6, 4
    blender = DiffusionBlender(agent, consensus=n)
    res = blender.blend(a[:B], s[:B], gamma, rng=np.random.default_rng(7))
    # the same draws, one blend per candidate: the n candidates of every row
    cands = blender._blend_once(
        np.repeat(a[:B], n, 0), np.repeat(s[:B], n, 0), gamma, np.random.default_rng(7), False
    ).action.reshape(B, n, -1)
    x = agent.normalize_x(cands.reshape(B * n, -1)).reshape(B, n, -1)
    for b in range(B):
        total = np.linalg.norm(x[b][:, None] - x[b][None], axis=-1).sum(1)
        assert np.array_equal(res.action[b], cands[b, int(np.argmin(total))])
        assert not np.allclose(cands[b], cands[b, :1])  # the candidates differ: a real choice was made
    assert res.info["consensus"] == n and res.info["k"] == blender.k_of(gamma) and res.gamma == blender.k_of(gamma) / 50


def test_an_outlier_sample_is_never_chosen(agent, monkeypatch):
    s, a, _ = small_data()
    blender = DiffusionBlender(agent, consensus=5)
    real = blender._blend_once

    def with_outlier(a_h, cond, gamma, gen, single):
        out = real(a_h, cond, gamma, gen, single)
        act = out.action.copy()
        act[0] += 10.0 * (agent.action_norm.hi - agent.action_norm.lo)  # candidate 0 of row 0 far off
        return type(out)(act, out.gamma, out.info)

    monkeypatch.setattr(blender, "_blend_once", with_outlier)
    res = blender.blend(a[:2], s[:2], 1.0, rng=np.random.default_rng(0))
    # the sampler clips x0 to the demonstrations' range [-1, 1]: a real candidate; the outlier (or a mean with it) is
    # at least 3 beyond it
    assert np.all(np.abs(agent.normalize_x(res.action[:1])) <= 1.0 + 1e-6)


def test_per_row_gamma_and_k_zero_keep_the_human_action(agent):
    s, a, _ = small_data()
    blender = DiffusionBlender(agent, consensus=4)
    res = blender.blend(a[:3], s[:3], np.array([0.0, 0.5, 1.0]), rng=np.random.default_rng(1))
    assert np.array_equal(res.action[0], a[0]) and list(res.info["k"]) == [0, 25, 50]
    assert np.allclose(res.gamma, [0.0, 0.5, 1.0])
    zero = blender.blend(a[:2], s[:2], 0.0, rng=np.random.default_rng(1))
    assert np.array_equal(zero.action, a[:2])
    single = blender.blend(a[0], s[0], 1.0, rng=np.random.default_rng(1))
    assert single.action.shape == a[0].shape


def test_the_confidence_blender_passes_consensus_to_its_blend(agent):
    s, a, _ = small_data()
    res = ConfidenceBlender(agent, consensus=3, support_radius=None, z_low=0.0, z_high=1e-3, floor=0.5).blend(
        a[:2], s[:2], 1.0, rng=np.random.default_rng(0)
    )
    assert res.info["consensus"] == 3 and res.action.shape == a[:2].shape


@pytest.mark.parametrize("bad", [0, -2, 1.5, True, "8"])
def test_a_bad_consensus_is_a_named_error(agent, bad):
    with pytest.raises(InvalidFieldError, match="consensus"):
        DiffusionBlender(agent, consensus=bad)
    with pytest.raises(InvalidFieldError, match="consensus"):
        ConfidenceBlender(agent, consensus=bad)
