import json
import subprocess
import sys

import numpy as np
import pytest
from _small_agents import D, S, small_agents, small_data

from dexshare.agents import (
    AGENTS,
    Agent,
    BCAgent,
    BCRNNAgent,
    BCRNNConfig,
    DiffusionAgent,
    DiffusionConfig,
    NoiseSchedule,
    load_agent,
)
from dexshare.agents._arrays import active_frames, future_windows, history_windows, smooth_episodes
from dexshare.agents.schedule import make_betas
from dexshare.errors import (
    CheckpointError,
    CheckpointMismatchError,
    InvalidFieldError,
    NonFiniteError,
    NotFittedError,
    ShapeMismatchError,
    StateDimensionError,
    UnknownAgentError,
)


@pytest.fixture(scope="module")
def agents():
    return small_agents()


def test_defaults_follow_the_method_supplement():
    c = DiffusionConfig()
    assert (c.diffusion_steps, c.beta_schedule, c.beta_start, c.beta_end) == (50, "sigmoid", 1e-4, 0.1)
    assert c.layers == 4 and c.ema_decay > 0
    # the two departures (docs/agents.md): width 256, not 128, and lr 3e-3, not 1e-3 (underfitted otherwise)
    assert (c.hidden, c.lr) == (256, 3e-3)
    assert (c.obs_horizon, c.action_horizon) == (1, 1)
    betas = make_betas("sigmoid", 50, 1e-4, 0.1)
    assert betas[0] == pytest.approx(1e-4, abs=3e-4) and betas[-1] == pytest.approx(0.1, abs=3e-4)
    assert np.all(np.diff(betas) > 0)


def test_schedule_tables_invert_an_exact_noise_estimate():
    """With the true noise, x0_hat = x0 and DDIM maps the forward marginal at k to the one at k - 1."""
    sch = NoiseSchedule(make_betas("sigmoid", 50, 1e-4, 0.1))
    rng = np.random.default_rng(0)
    x0, eps = rng.uniform(-1, 1, (5, 3)), rng.standard_normal((5, 3))
    for k in (1, 7, 25, 50):
        xk = sch.diffuse(x0, k, eps)
        assert np.allclose(sch.a[k] * xk - sch.b[k] * eps, x0)
        c0, ck, _ = sch.coefficients(True)
        assert np.allclose(c0[k] * x0 + ck[k] * xk, sch.diffuse(x0, k - 1, eps))
        c0, ck, sig = sch.coefficients(False)  # DDPM posterior mean is a convex-like mix, variance beta_tilde
        ab, abp = sch.alpha_bar[k], sch.alpha_bar[k - 1]
        assert sig[k] ** 2 == pytest.approx((1 - abp) / (1 - ab) * sch.betas[k - 1])
    assert sch.alpha_bar[-1] < 0.1


def test_config_validation():
    for bad in (
        {"diffusion_steps": 0},
        {"layers": 1},
        {"beta_start": 0.2, "beta_end": 0.1},
        {"beta_schedule": "quadratic"},
        {"fast_dtype": "float16"},
        {"lr": 0.0},
        {"batch_size": 0},
        {"ema_decay": 1.0},
        {"obs_horizon": 0},
        {"num_threads": -1},
        {"cond_noise": -0.1},
        {"cond_noise": 2.0},
        {"cond_noise": True},
        {"action_smoothing": 4},
        {"action_smoothing": -1},
        {"action_smoothing": 2.0},
        {"idle_window": 1},
        {"idle_window": -2},
        {"idle_window": 10.0},
        {"idle_keep": -1},
        {"idle_move_m": 0.0},
        {"idle_turn_rad": float("nan")},
        {"idle_fingers": True},
    ):
        with pytest.raises(InvalidFieldError):
            DiffusionConfig(**bad)
    with pytest.raises(InvalidFieldError):
        BCRNNConfig(seq_len=0)
    with pytest.raises(InvalidFieldError):
        DiffusionAgent(BCRNNConfig())


def test_cond_noise_perturbs_the_training_condition_only_when_asked():
    import torch

    s, a, e = small_data()
    clean = DiffusionAgent(DiffusionConfig(steps=20, hidden=32, batch_size=16))
    clean.fit(s, a, e)
    noisy = DiffusionAgent(DiffusionConfig(steps=20, hidden=32, batch_size=16, cond_noise=0.3))
    noisy.fit(s, a, e)
    gen = torch.Generator().manual_seed(0)
    assert "cond_noise" not in clean._extras(gen, 16)  # the default draws nothing extra
    extra = noisy._extras(torch.Generator().manual_seed(0), 4096)["cond_noise"]
    assert extra.shape == (4096, noisy.cond_dim) and abs(float(extra.std()) - 0.3) < 0.01
    data = noisy._dataset(s, a, e)
    batch = {k: torch.as_tensor(v[:16], dtype=torch.float32) for k, v in data.items()}
    batch |= {k: v for k, v in noisy._extras(torch.Generator().manual_seed(1), 16).items() if k != "cond_noise"}
    net = noisy._net
    base = float(noisy._loss(net, batch))
    assert float(noisy._loss(net, batch | {"cond_noise": torch.zeros(16, noisy.cond_dim)})) == base
    assert float(noisy._loss(net, batch | {"cond_noise": torch.full((16, noisy.cond_dim), 0.5)})) != base


def test_smooth_episodes_is_a_centred_average_that_never_crosses_an_episode():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(23, 3))
    ends = np.array([9, 10, 23])
    out = smooth_episodes(x, ends, 5)
    begin = 0
    for end in ends:
        for t in range(begin, end):
            r = min(2, t - begin, end - 1 - t)
            assert np.allclose(out[t], x[t - r : t + r + 1].mean(axis=0))
        begin = end
    assert np.allclose(out[[0, 8, 9, 10, 22]], x[[0, 8, 9, 10, 22]])  # first/last rows, a 1-row episode
    assert np.allclose(smooth_episodes(np.ones((7, 2)), np.array([7]), 5), 1.0)
    assert smooth_episodes(x, ends, 1) is x and smooth_episodes(x, ends, 0) is x


@pytest.mark.parametrize("cls, cfg", [(BCAgent, None), (DiffusionAgent, DiffusionConfig)])
def test_action_smoothing_trains_on_the_smoothed_actions_and_leaves_the_data_alone(cls, cfg):
    from dexshare.agents import BCConfig

    s, a, e = small_data()
    a = a + np.random.default_rng(1).normal(0.0, 0.2, a.shape)  # jitter to smooth away
    kept = a.copy()
    make = cfg or BCConfig
    smoothed = cls(make(steps=20, hidden=32, batch_size=16, action_smoothing=5))
    smoothed.fit(s, a, e)
    assert np.array_equal(a, kept)  # the caller's actions are not changed
    by_hand = cls(make(steps=20, hidden=32, batch_size=16))
    by_hand.fit(s, smooth_episodes(a, np.asarray(e), 5), e)
    raw = cls(make(steps=20, hidden=32, batch_size=16))
    raw.fit(s, a, e)
    assert np.allclose(smoothed.action_norm.lo, by_hand.action_norm.lo)
    assert not np.allclose(smoothed.action_norm.lo, raw.action_norm.lo)
    probe = s[:7]
    assert np.allclose(smoothed.act(probe, rng=0, deterministic=True), by_hand.act(probe, rng=0, deterministic=True))
    smoothed.finetune(s, a, e, steps=5)
    by_hand.finetune(s, smooth_episodes(a, np.asarray(e), 5), e, steps=5)
    assert np.allclose(smoothed.act(probe, rng=0, deterministic=True), by_hand.act(probe, rng=0, deterministic=True))


@pytest.mark.parametrize("kind", ["diffusion", "bc", "bc_rnn"])
def test_fit_reduces_loss_and_acts(agents, kind):
    s, a, e = small_data()
    agent = agents[kind]
    agent.reset()
    out = agent.act(s[:5], rng=0)
    assert out.shape == (5, D) and np.all(np.isfinite(out))
    agent.reset()
    assert agent.act(s[0], rng=0).shape == (D,)
    fresh = AGENTS.get(kind)(agent.config)
    r = fresh.fit(s, a, e)
    assert r.loss_last < r.loss_first and r.samples == len(s) and r.episodes == len(e) and r.world_size == 1


@pytest.mark.parametrize("kind", ["diffusion", "bc", "bc_rnn"])
def test_save_load_gives_identical_outputs(agents, kind, tmp_path):
    s = small_data()[0][:7]
    agent = agents[kind]
    agent.save(tmp_path / kind)
    assert sorted(p.name for p in (tmp_path / kind).iterdir()) == ["config.json", "model.safetensors"]
    loaded = Agent.load(tmp_path / kind)
    assert type(loaded) is type(agent) and loaded.config == agent.config
    for ag in (agent, loaded):
        ag.reset()
    for _ in range(3):  # several steps: BC-RNN's history too
        assert np.array_equal(agent.act(s, rng=5), loaded.act(s, rng=5))
    assert np.array_equal(load_agent(tmp_path / kind).state_norm.lo, agent.state_norm.lo)
    assert type(agent).load(tmp_path / kind, expected_config=agent.config).config == agent.config


def test_diffusion_save_load_sampling_identical(agents, tmp_path):
    agent = agents["diffusion"]
    agent.save(tmp_path / "d")
    loaded = DiffusionAgent.load(tmp_path / "d")
    s = small_data()[0][:3]
    for backend in ("numpy", "torch"):
        assert np.array_equal(agent.sample(s, 4, rng=1, backend=backend), loaded.sample(s, 4, rng=1, backend=backend))
    assert agent.sample(s[0], 4, rng=1).shape == (4, D) and agent.sample(s, 4, rng=1).shape == (3, 4, D)


def test_checkpoint_mismatches_raise_named_errors(agents, tmp_path):
    agent = agents["diffusion"]
    path = agent.save(tmp_path / "ckpt")
    with pytest.raises(CheckpointMismatchError, match="'diffusion'"):
        BCAgent.load(path)
    with pytest.raises(CheckpointMismatchError, match="hidden"):
        DiffusionAgent.load(path, expected_config=DiffusionConfig())
    meta = json.loads((path / "config.json").read_text())
    meta["config"]["hidden"] = 96  # the tensors no longer match the config
    (path / "config.json").write_text(json.dumps(meta))
    with pytest.raises(CheckpointMismatchError, match="tensors do not match"):
        Agent.load(path)
    meta["config"]["hiden"] = 96
    (path / "config.json").write_text(json.dumps(meta))
    with pytest.raises(CheckpointMismatchError, match="unknown field 'hiden'"):
        Agent.load(path)
    meta["kind"] = "gpt"
    (path / "config.json").write_text(json.dumps(meta))
    with pytest.raises(UnknownAgentError, match="bc, bc_rnn, diffusion"):
        Agent.load(path)
    with pytest.raises(CheckpointError):
        Agent.load(tmp_path / "nothing_here")
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "config.json").write_text("{not json")
    with pytest.raises(CheckpointError, match="not valid JSON"):
        Agent.load(tmp_path / "junk")


def test_bad_inputs_raise_named_errors(agents):
    s, a, _e = small_data()
    agent = agents["diffusion"]
    with pytest.raises(NotFittedError):
        DiffusionAgent().act(s[0])
    with pytest.raises(NotFittedError):
        BCAgent().save("/tmp/never")
    with pytest.raises(StateDimensionError):
        agent.act(np.zeros(S + 1))
    with pytest.raises(ShapeMismatchError):
        agent.act(np.zeros((2, 3, S)))
    with pytest.raises(NonFiniteError):
        agent.act(np.full(S, np.nan))
    with pytest.raises(ShapeMismatchError):
        agent.fit(s, a[:-1])
    with pytest.raises(ShapeMismatchError):
        agent.fit(s[:, 0], a)
    bad = a.copy()
    bad[3, 1] = np.inf
    with pytest.raises(NonFiniteError):
        agent.fit(s, bad)
    for ends in ([10, 5, len(s)], [10, 20], [0, len(s)], [1.5, len(s)]):
        with pytest.raises(ShapeMismatchError, match="episode_ends"):
            agent.fit(s, a, ends)
    with pytest.raises(StateDimensionError):
        agent.finetune(np.zeros((10, S + 1)), np.zeros((10, D)))
    with pytest.raises(ShapeMismatchError):
        agent.finetune(np.zeros((10, S)), np.zeros((10, D + 1)))
    with pytest.raises(ShapeMismatchError):
        agent.sample(s[0], 0)


def test_finetune_continues_from_current_weights(tmp_path):
    s, a, e = small_data()
    agent = DiffusionAgent(DiffusionConfig(steps=100, finetune_steps=30, hidden=32, batch_size=32))
    agent.fit(s[:120], a[:120], [60, 120])
    before = {k: v.clone() for k, v in agent._net.state_dict().items()}
    norm_lo = agent.state_norm.lo.copy()
    r = agent.finetune(s, a, e)
    assert r.steps == 30 and agent.steps_trained == 130 and agent.rounds == 1
    assert np.array_equal(agent.state_norm.lo, norm_lo)  # the normaliser is kept...
    assert 0.0 < r.info["states_out_of_range"] <= 1.0  # ...and samples outside its range are reported
    after = agent._net.state_dict()
    assert any(not np.allclose(before[k].numpy(), after[k].numpy()) for k in before)
    # continuing (finetune) is not the same as refitting from scratch on the same data
    scratch = DiffusionAgent(agent.config)
    scratch.fit(s, a, e, steps=30)
    assert not np.allclose(scratch._net.linears[0].weight.detach().numpy(), after["linears.0.weight"].numpy())
    agent.save(tmp_path / "ft")
    assert Agent.load(tmp_path / "ft").rounds == 1


def test_windows_respect_episode_boundaries():
    x = np.arange(10.0)[:, None]
    ends = np.array([4, 10])
    h = history_windows(x, ends, 3)[:, :, 0]
    assert h[0].tolist() == [0, 0, 0] and h[2].tolist() == [0, 1, 2] and h[4].tolist() == [4, 4, 4]
    assert h[5].tolist() == [4, 4, 5]
    f = future_windows(x, ends, 3)[:, :, 0]
    assert f[2].tolist() == [2, 3, 3] and f[3].tolist() == [3, 3, 3] and f[8].tolist() == [8, 9, 9]


def test_history_and_chunking(tmp_path):
    s, a, e = small_data()
    cfg = DiffusionConfig(steps=50, hidden=32, batch_size=32, obs_horizon=2, action_horizon=3)
    agent = DiffusionAgent(cfg)
    agent.fit(s, a, e)
    hist = s[:2]
    assert agent.act(hist, rng=0).shape == (3, D)
    assert agent.act(np.stack([s[:2], s[2:4]]), rng=0).shape == (2, 3, D)
    assert agent.sample(hist, 5, rng=0).shape == (5, 3, D)
    agent.reset()  # a single current state: the agent keeps the history (the first state repeated)
    assert np.allclose(agent.act(s[0], rng=0, deterministic=True), agent.act(s[[0, 0]], rng=0, deterministic=True))
    with pytest.raises(ShapeMismatchError):
        agent.act(s[:3])  # an explicit history of the wrong length
    agent.save(tmp_path / "h")
    assert np.array_equal(Agent.load(tmp_path / "h").act(hist, rng=1), agent.act(hist, rng=1))


def test_bc_rnn_uses_its_history_and_reset(agents):
    s = small_data()[0]
    rnn: BCRNNAgent = agents["bc_rnn"]
    rnn.reset()
    first = rnn.act(s[10], rng=0)
    rnn.reset()
    for t in range(3):
        rnn.act(s[t], rng=0)
    later = rnn.act(s[10], rng=0)
    assert not np.allclose(first, later)
    rnn.reset()
    assert np.array_equal(rnn.act(s[10], rng=0), first)
    with pytest.raises(ShapeMismatchError, match="reset"):
        rnn.act(s[:2], rng=0)
    rnn.reset()


def test_import_does_not_pull_torch():
    code = "import sys, dexshare.agents, dexshare.blend; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "False"


def test_a_constant_action_dimension_decodes_to_its_constant(tmp_path):
    # The normaliser used to give a constant dimension the range v +- 1, so any residue of the model decoded to
    # a command there (a roll the demonstrations never made). It must decode to the constant exactly.
    from dexshare.agents import MinMaxNormalizer

    x = np.random.default_rng(0).normal(size=(50, 3))
    x[:, 1] = 0.25
    norm = MinMaxNormalizer.fit(x)
    assert norm.constant.tolist() == [False, True, False]
    y = np.random.default_rng(1).normal(size=(20, 3)) * 3.0
    out = norm.unnormalize(y)
    assert np.all(out[:, 1] == 0.25)
    np.testing.assert_allclose(norm.unnormalize(norm.normalize(x)), x, atol=1e-12)
    assert np.all(norm.normalize(x)[:, 1] == 0.0)
    s, a, e = small_data()
    a = a.copy()
    a[:, 1] = 0.0
    agent = DiffusionAgent(DiffusionConfig(steps=50, hidden=32, batch_size=64))
    agent.fit(s, a, e)
    acts = agent.act(s[:8], rng=0)
    assert np.all(acts[:, 1] == 0.0) and np.any(acts[:, 0] != 0.0)
    agent.save(tmp_path / "ckpt")
    again = load_agent(tmp_path / "ckpt")
    assert np.all(again.act(s[:8], rng=0)[:, 1] == 0.0)


def test_a_barely_varying_state_dimension_is_normalised_over_at_least_the_floor():
    from dexshare.agents import MinMaxNormalizer

    x = np.random.default_rng(0).normal(size=(40, 2))
    x[:, 1] = 0.02 + 1e-4 * x[:, 1]  # a resting object's height: varies by a tenth of a millimetre
    wide = MinMaxNormalizer.fit(x, min_half_range=0.05)
    assert np.all(wide.scale >= 0.05) and not np.any(wide.constant)
    assert abs(wide.normalize(np.array([0.0, 0.03]))[1]) < 1.0  # 1 cm off stays a small input
    assert abs(MinMaxNormalizer.fit(x).normalize(np.array([0.0, 0.03]))[1]) > 10.0
    s, a, e = small_data()
    agent = DiffusionAgent(DiffusionConfig(steps=20, hidden=16, batch_size=32, state_min_range=0.05))
    agent.fit(s, a, e)
    assert np.all(agent.state_norm.scale >= 0.05)
    with pytest.raises(InvalidFieldError, match="state_min_range"):
        DiffusionConfig(state_min_range=-1.0)


def _pausing_episode(rng, move=20, hold=30, jitter=0.0):
    """[dp, dr, 2 fingers]: ``move`` frames moving 1 cm a frame, ``hold`` frames holding, then ``move`` more."""
    a = np.zeros((2 * move + hold, 8))
    a[:move, 0] = a[move + hold :, 2] = 0.01
    a[move:, 6:] = 1.0  # the fingers close at the start of the hold and stay closed
    return a + jitter * rng.standard_normal(a.shape)


def test_active_frames_drops_a_pause_but_its_first_frames_and_keeps_every_move():
    rng = np.random.default_rng(0)
    a = _pausing_episode(rng)
    ends = np.array([len(a)])
    keep = active_frames(a, ends, 10, move_m=0.02, turn_rad=0.1, fingers=0.05, keep=2)
    moving = np.r_[np.arange(0, 20), np.arange(50, 70)]
    assert keep[moving].all()  # a wrist move of 1 cm a frame is never a pause
    # a hold frame starts a pause once the 10 frames before it have the fingers it keeps (frame 30 on: the 10
    # frames after the fingers close are kept, the hand still closing) up to frame 41, whose window holds one
    # 1 cm move (under the 2 cm); of that run 30 .. 41 the first two stay
    dropped = np.flatnonzero(~keep)
    assert dropped.tolist() == list(range(32, 42))
    assert active_frames(a, ends, 0, move_m=0.02, turn_rad=0.1, fingers=0.05, keep=2).all()
    # planted defect check: a criterion on single-frame actions would drop nothing under tracker jitter
    noisy = _pausing_episode(rng, jitter=0.004)
    keep_noisy = active_frames(noisy, ends, 10, move_m=0.02, turn_rad=0.1, fingers=0.05, keep=2)
    assert 5 <= int((~keep_noisy[20:50]).sum()) <= 11 and keep_noisy[moving[:15]].all()


def test_active_frames_never_crosses_an_episode_and_keeps_each_episodes_finish():
    rng = np.random.default_rng(0)
    a = np.concatenate([_pausing_episode(rng), np.zeros((12, 8))])  # a second episode: all still
    ends = np.array([70, 82])
    keep = active_frames(a, ends, 10, move_m=0.02, turn_rad=0.1, fingers=0.05, keep=0)
    assert keep[73:].all()  # fewer than 10 frames left in the episode: kept
    assert not keep[70:73].any()  # the second episode's own pause, judged within it (keep 0)
    assert keep[:20].all()


@pytest.mark.parametrize("cls, cfg", [(BCAgent, None), (DiffusionAgent, DiffusionConfig)])
def test_idle_window_trains_on_the_active_frames_with_their_demonstrated_history(cls, cfg):
    from dexshare.agents import BCConfig

    rng = np.random.default_rng(0)
    a = np.concatenate([_pausing_episode(rng), _pausing_episode(rng)])
    s = np.cumsum(a[:, :3], axis=0)
    s = np.concatenate([s, a[:, 6:]], axis=1)
    e = np.array([70, 140])
    make = cfg or BCConfig
    extra = {"obs_horizon": 2} if cls is DiffusionAgent else {}
    filtered = cls(make(steps=5, hidden=16, batch_size=8, idle_window=10, **extra))
    res = filtered.fit(s, a, e)
    keep = active_frames(a, e, 10, move_m=0.02, turn_rad=0.1, fingers=0.05, keep=2)
    assert res.info["idle_frames_dropped"] == pytest.approx(1.0 - keep.mean()) and 0 < res.info["idle_frames_dropped"]
    plain = cls(make(steps=5, hidden=16, batch_size=8, **extra))
    assert "idle_frames_dropped" not in plain.fit(s, a, e).info
    # the samples trained on are the rows of the whole-episode dataset at the kept frames (history included)
    full = filtered._dataset(filtered.state_norm.normalize(s), filtered.action_norm.normalize(a), e)
    captured = {}
    original = filtered._loop

    def spy(train_net, net, opt, sched, gen, data, n, *rest):
        captured.update(data=data, n=n)
        return original(train_net, net, opt, sched, gen, data, n, *rest)

    small = cls(make(steps=5, hidden=16, batch_size=8, idle_window=10, **extra))
    with pytest.raises(InvalidFieldError, match="idle_window"):  # not the SDK's [dp, dr, fingers] layout
        small.fit(s[:, :3], a[:, :4], e)
    filtered._loop = spy
    filtered.finetune(s, a, e, steps=2)
    assert captured["n"] == int(keep.sum())
    for k, v in full.items():
        assert np.allclose(captured["data"][k].numpy(), v[keep].astype(np.float32))
