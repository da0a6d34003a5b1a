"""The numpy inference path against the torch model it was exported from (to 1e-5)."""

import numpy as np
import pytest
import torch
from _small_agents import D, small_data

from dexshare.agents import DiffusionAgent, DiffusionConfig


@pytest.fixture(scope="module")
def agents():
    s, a, e = small_data()
    out = {}
    for name, cfg in {
        "default": DiffusionConfig(steps=150, batch_size=64),
        "float64_3layers": DiffusionConfig(steps=150, batch_size=64, layers=3, hidden=48, fast_dtype="float64"),
        "2layers_cosine": DiffusionConfig(steps=150, batch_size=64, layers=2, beta_schedule="cosine"),
    }.items():
        agent = DiffusionAgent(cfg)
        agent.fit(s, a, e)
        out[name] = agent
    return out


@pytest.mark.parametrize("name", ["default", "float64_3layers", "2layers_cosine"])
@pytest.mark.parametrize("deterministic", [False, True])
@pytest.mark.parametrize("batch", [1, 16])
def test_numpy_path_matches_torch(agents, name, deterministic, batch):
    agent = agents[name]
    s = small_data()[0][:batch]
    c = agent.normalize_cond(agent.check_state(s)[0])
    rng = np.random.default_rng(batch)
    x = rng.standard_normal((batch, D))
    ks = [1, 2, 25, agent.steps, rng.integers(0, agent.steps + 1, batch)]
    for k in ks:
        fast = agent.denoise(x, k, c, rng=3, deterministic=deterministic)
        ref = agent.denoise(x, k, c, rng=3, deterministic=deterministic, backend="torch")
        assert np.max(np.abs(fast - ref)) < 1e-5, (k, np.max(np.abs(fast - ref)))
        assert not np.allclose(fast, x)


def test_numpy_path_is_rebuilt_after_training(agents):
    agent = DiffusionAgent(DiffusionConfig(steps=20, hidden=16, batch_size=16))
    s, a, e = small_data()
    agent.fit(s, a, e)
    c = agent.normalize_cond(agent.check_state(s[:2])[0])
    x = np.zeros((2, D))
    before = agent.denoise(x, 25, c, rng=0)
    agent.finetune(s, a, e, steps=20)
    after = agent.denoise(x, 25, c, rng=0)
    ref = agent.denoise(x, 25, c, rng=0, backend="torch")
    assert not np.allclose(before, after) and np.max(np.abs(after - ref)) < 1e-5


def test_softplus_overflow_falls_back_to_the_safe_form():
    agent = DiffusionAgent(DiffusionConfig(steps=5, hidden=16, batch_size=16, clip_sample=False))
    s, a, e = small_data()
    agent.fit(s, a, e)
    with torch.no_grad():
        agent.inference_net.linears[0].weight.mul_(300.0)  # pre-activations far above float32 exp's range
    agent.version += 1
    c = agent.normalize_cond(agent.check_state(s[:4])[0])
    x = np.random.default_rng(0).standard_normal((4, D))
    fast = agent.denoise(x, 3, c, rng=1)
    ref = agent.denoise(x, 3, c, rng=1, backend="torch")
    assert np.all(np.isfinite(fast))
    assert np.max(np.abs(fast - ref) / np.maximum(1.0, np.abs(ref))) < 1e-5
