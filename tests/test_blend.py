import itertools

import numpy as np
import pytest
from _small_agents import D, S, random_actions, small_agents, small_data, small_diffusion

from dexshare.blend import BLENDERS, DiffusionBlender, IdentityBlender, LinearBlender, make_blender
from dexshare.errors import (
    IncompatibleAgentError,
    InvalidFieldError,
    InvalidGammaError,
    NonFiniteError,
    ShapeMismatchError,
    StateDimensionError,
    UnknownBlenderError,
)


@pytest.fixture(scope="module")
def agent():
    return small_diffusion()


@pytest.fixture(scope="module")
def data():
    return small_data()


def blenders(agent):
    return {
        "diffusion": DiffusionBlender(agent),
        "diffusion_ddim": DiffusionBlender(agent, deterministic=True),
        "linear": LinearBlender(agent),
    }


@pytest.mark.parametrize("name", ["diffusion", "diffusion_ddim", "linear"])
def test_gamma_zero_returns_human_action_bit_for_bit(agent, data, name):
    s = data[0]
    rng = np.random.default_rng(0)
    a_h = random_actions(agent, 8, rng) * 1.7  # also outside the data range
    b = blenders(agent)[name]
    r = b.blend(a_h, s[:8], 0.0, rng=1)
    assert r.action.dtype == np.float64 and np.array_equal(r.action, a_h)
    r1 = b.blend(a_h[3], s[3], 0.0, rng=1)
    assert r1.action.shape == (D,) and np.array_equal(r1.action, a_h[3])
    assert r.gamma == 0.0


def test_identity_blender_is_the_human(data):
    a_h = np.arange(8.0).reshape(2, 4)
    r = IdentityBlender().blend(a_h, data[0][:2], 0.7)
    assert np.array_equal(r.action, a_h) and r.action is not a_h and r.gamma == 0.7


@pytest.mark.parametrize("name", ["diffusion", "diffusion_ddim", "linear"])
def test_gamma_one_does_not_depend_on_human_action(agent, data, name):
    s = data[0][:16]
    rng = np.random.default_rng(1)
    a1, a2 = random_actions(agent, 16, rng), random_actions(agent, 16, rng) * -3.0
    b = blenders(agent)[name]
    r1 = b.blend(a1, s, 1.0, rng=42)
    r2 = b.blend(a2, s, 1.0, rng=42)
    assert np.array_equal(r1.action, r2.action)
    assert not np.allclose(r1.action, a1)


@pytest.mark.parametrize("name", ["diffusion", "linear"])
def test_distance_to_human_grows_with_gamma(agent, data, name):
    s = data[0]
    rng = np.random.default_rng(2)
    idx = rng.integers(0, len(s), 256)
    a_h = random_actions(agent, 256, rng)
    b = blenders(agent)[name]
    dist = [np.linalg.norm(b.blend(a_h, s[idx], g, rng=7).action - a_h, axis=1).mean() for g in (0, 0.25, 0.5, 0.75, 1)]
    assert dist[0] == 0.0
    assert all(x < y for x, y in itertools.pairwise(dist)), dist


def test_diffusion_k_mapping_and_effective_gamma(agent, data):
    b = DiffusionBlender(agent)
    assert b.steps == 50
    assert b.k_of(0.5) == 25 and b.k_of(0.01) == 1 and b.k_of(0.0099) == 0 and b.k_of(1.0) == 50
    r = b.blend(data[1][0], data[0][0], 0.33, rng=0)
    assert r.info["k"] == 17 and r.gamma == pytest.approx(17 / 50) and r.info["gamma_requested"] == 0.33


def test_blend_is_seedable(agent, data):
    s, a = data[0][:4], data[1][:4]
    for b in blenders(agent).values():
        assert np.array_equal(b.blend(a, s, 0.5, rng=3).action, b.blend(a, s, 0.5, rng=3).action)
        assert not np.array_equal(b.blend(a, s, 0.5, rng=3).action, b.blend(a, s, 0.5, rng=4).action)
    g1 = np.random.default_rng(9)
    g2 = np.random.default_rng(9)
    b = DiffusionBlender(agent)
    assert np.array_equal(b.blend(a, s, 0.5, rng=g1).action, b.blend(a, s, 0.5, rng=g2).action)


def test_ddim_reverse_is_deterministic_given_the_start(agent, data):
    """DDIM draws only the forward noise: the same x_k gives the same output whatever the reverse stream."""
    s = data[0][:4]
    c = agent.normalize_cond(agent.check_state(s)[0])
    x = np.random.default_rng(0).standard_normal((4, D))
    o1 = agent.denoise(x, 25, c, rng=1, deterministic=True)
    o2 = agent.denoise(x, 25, c, rng=2, deterministic=True)
    o3 = agent.denoise(x, 25, c, rng=2, deterministic=False)
    assert np.array_equal(o1, o2) and not np.allclose(o1, o3)


def test_per_row_gamma(agent, data):
    s, a = data[0][:4], data[1][:4] * 1.3
    g = np.array([0.0, 0.5, 1.0, 0.0])
    for b in (DiffusionBlender(agent), LinearBlender(agent)):
        r = b.blend(a, s, g, rng=0)
        assert np.array_equal(r.action[[0, 3]], a[[0, 3]])
        r2 = b.blend(a * -2.0, s, g, rng=0)
        assert np.array_equal(r.action[2], r2.action[2])  # γ = 1 row ignores a_h


def test_numpy_and_torch_blends_agree(agent, data):
    s, a = data[0][:8], data[1][:8]
    fast = DiffusionBlender(agent).blend(a, s, 0.5, rng=5).action
    ref = DiffusionBlender(agent, backend="torch").blend(a, s, 0.5, rng=5).action
    scale = agent.action_norm.scale
    assert np.max(np.abs(fast - ref) / scale) < 1e-5


def test_out_of_range_human_action_is_reported(agent, data):
    a = data[1][:3].copy()
    a[1] = agent.action_norm.hi * 3
    r = DiffusionBlender(agent).blend(a, data[0][:3], 0.5, rng=0)
    assert r.info["human_out_of_range"] == 1


@pytest.mark.parametrize("name", ["diffusion", "linear", "identity"])
def test_bad_inputs_raise_named_errors(agent, data, name):
    b = blenders(agent).get(name) or IdentityBlender(D)
    s, a = data[0][:2], data[1][:2]
    with pytest.raises(ShapeMismatchError):
        b.blend(np.zeros(D + 1), s[0], 0.5)
    with pytest.raises(ShapeMismatchError):
        b.blend(np.zeros((2, 2, D)), s, 0.5)
    bad = a.copy()
    bad[0, 1] = np.nan
    with pytest.raises(NonFiniteError):
        b.blend(bad, s, 0.5)
    for g in (-0.1, 1.5, float("nan"), True, "half", np.array([0.5, 0.5, 0.5])):
        with pytest.raises(InvalidGammaError):
            b.blend(a, s, g)
    if name != "identity":
        with pytest.raises(StateDimensionError):
            b.blend(a, np.zeros((2, S + 1)), 0.5)
        bad_s = s.copy()
        bad_s[1, 0] = np.inf
        with pytest.raises(NonFiniteError):
            b.blend(a, bad_s, 0.5)
        with pytest.raises(ShapeMismatchError):
            b.blend(a, s[:1].repeat(3, axis=0), 0.5)  # batch of 3 states for 2 actions


def test_error_messages_list_valid_choices(agent):
    with pytest.raises(StateDimensionError, match=r"valid shapes: \(6,\), \(B, 6\)"):
        DiffusionBlender(agent).blend(np.zeros(D), np.zeros(S + 2), 0.5)
    with pytest.raises(InvalidGammaError, match=r"\[0, 1\]"):
        LinearBlender(agent).blend(np.zeros(D), np.zeros(S), 2.0)


def test_incompatible_agents():
    agents = small_agents()
    with pytest.raises(IncompatibleAgentError, match="DiffusionAgent"):
        DiffusionBlender(agents["bc"])
    from dexshare.agents import DiffusionAgent

    with pytest.raises(IncompatibleAgentError, match="fitted"):
        DiffusionBlender(DiffusionAgent())
    with pytest.raises(IncompatibleAgentError):
        LinearBlender("not an agent")
    # every agent kind works with the linear blender
    s, a, _ = small_data()
    for ag in agents.values():
        ag.reset()
        r = LinearBlender(ag).blend(a[:3], s[:3], 0.5, rng=0)
        assert r.action.shape == (3, D) and np.all(np.isfinite(r.action))


def test_chunking_agent_is_refused_by_blenders():
    from dexshare.agents import DiffusionAgent, DiffusionConfig

    ag = DiffusionAgent(DiffusionConfig(steps=5, action_horizon=3, hidden=16, batch_size=16))
    ag.fit(*small_data())
    for cls in (DiffusionBlender, LinearBlender):
        with pytest.raises(IncompatibleAgentError, match="action_horizon"):
            cls(ag)


def test_registry(agent):
    assert BLENDERS.names() == ["confidence", "diffusion", "identity", "linear"]
    assert isinstance(make_blender("diffusion", agent), DiffusionBlender)
    assert isinstance(make_blender("identity"), IdentityBlender)
    with pytest.raises(UnknownBlenderError, match="confidence, diffusion, identity, linear"):
        make_blender("mean", agent)
    with pytest.raises(IncompatibleAgentError):
        make_blender("linear")


def test_linear_blender_keeps_a_history_agent_current():
    agents = small_agents()
    rnn = agents["bc_rnn"]
    s, a, _ = small_data()
    b = LinearBlender(rnn)
    b.reset()
    for t in range(3):
        assert np.array_equal(b.blend(a[t], s[t], 0.0).action, a[t])  # γ = 0: the human, but the agent saw s[t]
    with_history = b.blend(a[3], s[3], 1.0).action
    rnn.reset()
    for t in range(4):
        expected = rnn.act(s[t])
    assert np.array_equal(with_history, expected)
    with pytest.raises(ShapeMismatchError):
        LinearBlender(agents["bc"]).blend(a[:2], s[:3], 0.0)


def test_diffusion_agent_with_a_state_history_keeps_it_through_act_and_both_blenders():
    s, a, _ = small_data()
    hist = small_diffusion(150, obs_horizon=3)
    assert hist.stateful and not small_diffusion(20).stateful
    # act(current state) == act(the explicit window), the first state repeated at the episode start
    hist.reset()
    rng = np.random.default_rng
    got = [hist.act(s[t], rng(t), deterministic=True) for t in range(4)]
    windows = [s[[0, 0, 0]], s[[0, 0, 1]], s[[0, 1, 2]], s[[1, 2, 3]]]
    for t in range(4):
        assert np.allclose(got[t], hist.act(windows[t], rng(t), deterministic=True))
    # the diffusion blender feeds the history at k = 0 too (the human's action comes back unchanged)
    b = DiffusionBlender(hist, deterministic=True)
    b.reset()
    for t in range(2):
        assert np.array_equal(b.blend(a[t], s[t], 0.0).action, a[t])
    out = b.blend(a[2], s[2], 1.0, rng=5).action
    hist.reset()
    ref = DiffusionBlender(hist, deterministic=True).blend(a[2], s[[0, 1, 2]], 1.0, rng=5).action
    assert np.allclose(out, ref)
    # reset() starts a new episode; a wrong-sized state is refused and leaves the history as it was
    b.reset()
    b.blend(a[0], s[5], 0.0)
    with pytest.raises(StateDimensionError):
        b.blend(a[1], s[6, :-1], 0.5)
    with pytest.raises(NonFiniteError):
        hist.act(np.full(S, np.nan))
    assert np.array_equal(hist.observe(s[7]), s[[5, 5, 7]])
    # the linear blender keeps it current at γ = 0 (the agent is stateful)
    lb = LinearBlender(hist)
    lb.reset()
    lb.blend(a[0], s[0], 0.0)
    assert np.array_equal(hist.observe(s[1]), s[[0, 0, 1]])


def test_human_influence_is_one_minus_gamma_for_linear_and_bounded_for_diffusion(agent, data):
    from dexshare.blend import human_influence

    s, a, _ = data
    idx = np.arange(0, len(s), 40)
    for g in (0.0, 0.3, 1.0):
        np.testing.assert_allclose(human_influence(LinearBlender(agent), s[idx], a[idx], g), 1.0 - g, atol=1e-9)
    np.testing.assert_allclose(human_influence(IdentityBlender(D), s[idx], a[idx], 0.0), 1.0, atol=1e-12)
    diff = DiffusionBlender(agent)
    assert np.array_equal(human_influence(diff, s[idx], a[idx], 0.0, draws=2), np.ones(D))  # k = 0: a_h itself
    assert np.array_equal(human_influence(diff, s[idx], a[idx], 1.0, draws=2), np.zeros(D))  # k = K: a_h ignored
    mid = human_influence(diff, s[idx], a[idx], 0.5, draws=3)
    assert np.all(np.isfinite(mid)) and 0.0 < float(np.mean(mid)) < 1.0
    with pytest.raises(ShapeMismatchError):
        human_influence(diff, s[:3], a[:2], 0.5)
    with pytest.raises(InvalidGammaError):
        human_influence(diff, s[:2], a[:2], 1.5)


def test_share_table_maps_gamma_to_the_share_the_human_keeps(agent, data):
    from dexshare.blend.influence import human_influence, share_table

    s, a, _ = data
    idx = np.arange(0, len(s), 60)
    plain = DiffusionBlender(agent)
    table = share_table(plain, s[idx], a[idx], components=D)
    K = plain.steps
    assert table.shape == (K + 1,) and table[0] == 1.0 and table[K] == 0.0 and np.all(np.diff(table) <= 0)
    by_share = DiffusionBlender(agent, share_table=table)
    for g in (0.25, 0.5, 0.75):
        k = by_share.k_of(g)
        assert abs(table[k] - (1 - g)) == np.min(np.abs(table - (1 - g)))  # the nearest share
        res = by_share.blend(a[0], s[0], g, rng=0)
        assert res.info["k"] == k and res.gamma == pytest.approx(1.0 - table[k])
    assert by_share.k_of(0.0) == 0 and by_share.k_of(1.0) == K
    assert np.array_equal(by_share.k_of(np.array([0.0, 1.0])), [0, K])
    # measured share at the chosen k is near 1 - γ (the table is an average over the same states)
    k_half = by_share.k_of(0.5)
    got = float(np.mean(human_influence(plain, s[idx], a[idx], k_half / K, draws=1)))
    assert got == pytest.approx(table[k_half], abs=0.1)
    with pytest.raises(InvalidFieldError):
        DiffusionBlender(agent, share_table=table[::-1])
    with pytest.raises(InvalidFieldError):
        share_table(by_share, s[idx], a[idx])


# ---------------------------------------------------------------------------------------------- confidence
def test_confidence_blender_returns_the_human_action_where_it_is_one_the_agent_would_take(agent, data):
    from dexshare.blend import ConfidenceBlender

    s, a, _ = data
    blender = ConfidenceBlender(agent, z_low=1e6, z_high=2e6, floor=0.0)  # none is that far: weight 0
    r = blender.blend(a[:16], s[:16], 1.0, rng=0)
    assert np.array_equal(r.action, a[:16]) and np.all(r.info["weight"] == 0.0) and np.all(r.gamma == 0.0)
    single = blender.blend(a[0], s[0], 1.0, rng=0)
    assert isinstance(single.gamma, float) and np.array_equal(single.action, a[0])
    zero = ConfidenceBlender(agent).blend(a[:4] + 5.0, s[:4], 0.0, rng=0)
    assert np.array_equal(zero.action, a[:4] + 5.0)


def test_confidence_blender_takes_over_where_the_human_is_far_from_a_confident_agent(agent, data):
    from dexshare.blend import ConfidenceBlender

    s, a, _ = data
    # any distance: the full requested share (the support gate off: this is the ramp's test)
    blender = ConfidenceBlender(agent, z_low=0.0, z_high=1e-9, support_radius=None)
    far = a[:8] + 3.0 * agent.action_norm.scale
    r = blender.blend(far, s[:8], 0.5, rng=0)
    assert np.all(r.info["weight"] == 1.0) and np.allclose(r.gamma, 0.5)
    assert np.all(r.info["z"] > 0) and np.all(r.info["spread"] >= 0)
    cond = blender._condition(s[np.r_[0:8, 0:8]], 16)
    w = ConfidenceBlender(agent).weight(np.vstack([a[:8], far]), cond, np.random.default_rng(1))
    assert w["z"][8:].mean() > w["z"][:8].mean()  # the far actions are the less likely ones


def test_confidence_blender_floor_blends_a_close_human_action_at_the_light_share(agent, data):
    from dexshare.blend import ConfidenceBlender, DiffusionBlender

    s, a, _ = data
    blender = ConfidenceBlender(agent, z_low=1e6, z_high=2e6, floor=0.1, support_radius=None)  # the floor only
    r = blender.blend(a[:8], s[:8], 1.0, rng=0)
    assert np.allclose(r.info["weight"], 0.1) and np.allclose(r.gamma, 0.1)
    assert not np.array_equal(r.action, a[:8])  # k = round(0.1 K) = 5 > 0: blended, not passed through
    # the same as the diffusion blender at γ = 0.1 (the confidence samples are drawn first, from the same rng)
    gen = np.random.default_rng(0)
    blender._condition(s[:8], 8)  # the state history: unchanged with obs_horizon 1
    blender.weight(a[:8], blender._condition(s[:8], 8), gen)
    plain = DiffusionBlender(agent)._blend_cond(a[:8], blender._condition(s[:8], 8), np.full(8, 0.1), gen, False)
    assert np.allclose(r.action, plain.action)
    top = ConfidenceBlender(agent, z_low=0.0, z_high=1e-9, floor=0.1, support_radius=None)
    far = top.blend(a[:4] + 3.0, s[:4], 0.5, rng=0)
    assert np.allclose(far.gamma, 0.5)  # the ramp's top is the requested γ, floor or not


@pytest.mark.parametrize(
    "kwargs",
    [
        {"samples": 1},
        {"z_low": 3.0, "z_high": 2.0},
        {"z_low": -1.0},
        {"spread_floor": 0.0},
        {"z_high": float("nan")},
        {"floor": 1.0},
        {"floor": -0.1},
        {"floor": True},
    ],
)
def test_confidence_blender_refuses_bad_settings(agent, kwargs):
    from dexshare.blend import ConfidenceBlender

    with pytest.raises(InvalidFieldError):
        ConfidenceBlender(agent, **kwargs)
