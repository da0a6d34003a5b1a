"""The agent's action box: the sampler clips by the task's bounds, not by the demonstrations' range."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest
from _small_agents import D, small_data

from dexshare.agents import DiffusionAgent, DiffusionConfig, load_agent
from dexshare.blend import DiffusionBlender
from dexshare.errors import CheckpointMismatchError, InvalidFieldError, ShapeMismatchError

GAMMAS = (0.04, 0.1, 0.25, 0.5, 0.75, 1.0)


def lopsided_data():
    """Demos whose dim 0 spans [-0.05, 1] and dim 1 [-1.3, 0.4] (partly outside the box), dim 3 constant."""
    s, a, e = small_data()
    a = a.copy()
    u = (a[:, 0] - a[:, 0].min()) / np.ptp(a[:, 0])
    a[:, 0] = -0.05 + 1.05 * u
    v = (a[:, 1] - a[:, 1].min()) / np.ptp(a[:, 1])
    a[:, 1] = -1.3 + 1.7 * v
    a[:, 3] = 0.25
    return s, a, e


BOX = (np.full(D, -1.0), np.full(D, 1.0))


@pytest.fixture(scope="module")
def boxed():
    s, a, e = lopsided_data()
    agent = DiffusionAgent(DiffusionConfig(steps=300, hidden=64, batch_size=64))
    res = agent.fit(s, a, e, action_bounds=BOX)
    return agent, res


@pytest.mark.parametrize("backend", ["numpy", "torch"])
@pytest.mark.parametrize("deterministic", [False, True])
def test_blend_of_an_in_box_action_never_leaves_the_box(boxed, backend, deterministic):
    agent, _ = boxed
    s = small_data()[0]
    blender = DiffusionBlender(agent, backend=backend, deterministic=deterministic)
    rng = np.random.default_rng(0)
    idx = rng.integers(0, len(s), 64)
    a_h = rng.uniform(-1.0, 1.0, (64, D))
    for g in GAMMAS:
        out = blender.blend(a_h, s[idx], g, rng=rng).action
        assert np.all(out >= -1.0) and np.all(out <= 1.0), (g, out.min(), out.max())
    alone = agent.sample(s[idx[:8]], n=16, rng=1, backend=backend)
    assert np.all(alone >= -1.0) and np.all(alone <= 1.0)
    assert np.all(np.abs(agent.act(s[idx], rng=2)) <= 1.0)


def test_a_human_action_outside_the_demo_range_but_inside_the_box_survives_a_small_k(boxed):
    agent, _ = boxed
    s = small_data()[0]
    blender = DiffusionBlender(agent)
    assert blender.k_of(0.04) == 2
    a_h = np.zeros((200, D))
    a_h[:, 0] = -0.5  # demos span [-0.05, 1] on dim 0; the box is [-1, 1]
    out = blender.blend(a_h, s[np.arange(200) % len(s)], 0.04, rng=0).action
    assert np.mean(out[:, 0]) < -0.4, np.mean(out[:, 0])
    assert np.min(out[:, 0]) < -0.05


def test_the_clip_box_is_the_normalised_action_box(boxed):
    agent, res = boxed
    low, high = agent.clip_box()
    norm = agent.action_norm
    assert np.allclose(norm.unnormalize(low)[[0, 1, 2]], -1.0) and np.allclose(norm.unnormalize(high)[[0, 1, 2]], 1.0)
    assert low[0] < -1.0 and high[0] == pytest.approx(1.0)  # dim 0: the box reaches below the demos
    assert low[1] > -1.0  # dim 1: the demos reach below the box
    assert 0.0 < res.info["actions_out_of_bounds"] < 1.0


def test_exact_round_trips_with_a_box(boxed):
    agent, _ = boxed
    s = small_data()[0]
    a_h = np.random.default_rng(3).uniform(-2.0, 2.0, (16, D))  # outside the box too: γ = 0 leaves it alone
    for backend in ("numpy", "torch"):
        r = DiffusionBlender(agent, backend=backend).blend(a_h, s[:16], 0.0, rng=0)
        assert np.array_equal(r.action, a_h)
    out = DiffusionBlender(agent).blend(a_h, s[:16], 0.5, rng=0).action
    assert np.all(out[:, 3] == 0.25)  # the constant demo dimension decodes to its constant


def test_checkpoint_round_trip_of_the_box(boxed, tmp_path):
    agent, _ = boxed
    agent.save(tmp_path / "ck")
    back = load_agent(tmp_path / "ck")
    assert back.action_bounds is not None
    assert all(np.array_equal(x, y) for x, y in zip(back.action_bounds, agent.action_bounds, strict=True))
    s = small_data()[0][:8]
    assert np.array_equal(agent.sample(s, n=4, rng=5), back.sample(s, n=4, rng=5))


def test_a_checkpoint_without_a_box_loads_without_one(tmp_path):
    s, a, e = small_data()
    agent = DiffusionAgent(DiffusionConfig(steps=5, hidden=16, batch_size=16))
    agent.fit(s, a, e)
    agent.save(tmp_path / "ck")
    assert load_agent(tmp_path / "ck").action_bounds is None


def test_a_checkpoint_with_half_a_box_is_refused(boxed, tmp_path):
    from safetensors.torch import load_file, save_file

    agent, _ = boxed
    path = agent.save(tmp_path / "ck")
    tensors = load_file(str(path / "model.safetensors"))
    del tensors["bounds.action.high"]
    save_file(tensors, str(path / "model.safetensors"))
    meta = json.loads((path / "config.json").read_text())  # a consistent checkpoint, but for the box
    meta["weights_sha256"] = hashlib.sha256((path / "model.safetensors").read_bytes()).hexdigest()
    (path / "config.json").write_text(json.dumps(meta))
    with pytest.raises(CheckpointMismatchError, match=r"bounds\.action"):
        load_agent(path)


@pytest.mark.parametrize(
    ("bounds", "error"),
    [
        ((np.zeros(D - 1), np.ones(D - 1)), ShapeMismatchError),
        ((np.zeros(D),), ShapeMismatchError),
        ((np.ones(D), np.zeros(D)), InvalidFieldError),
        ((np.full(D, np.nan), np.ones(D)), InvalidFieldError),
    ],
)
def test_bad_bounds_are_refused_before_training(bounds, error):
    s, a, e = small_data()
    agent = DiffusionAgent(DiffusionConfig(steps=10_000))
    with pytest.raises(error):
        agent.fit(s, a, e, action_bounds=bounds)
    assert not agent.fitted


def test_action_box_accept_every_task_action():
    from dexshare.sim import make
    from dexshare.sim.bounds import action_bounds, action_box

    task = make("gripper_pick_place")
    low, high = action_box(task)
    r_low, r_high = action_bounds(task)
    assert np.all(low <= r_low) and np.all(high >= r_high)
    yaw = np.zeros(task.action_size)
    yaw[5] = high[5]  # one rotation axis at its bound: accepted without a clip
    assert task.check_action(yaw)[1] == ()
