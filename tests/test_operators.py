import math

import numpy as np
import pytest

from dexshare.datasets.lerobot_format import dexshare_features
from dexshare.datasets.reader import DexshareDataset
from dexshare.datasets.writer import DatasetWriter
from dexshare.errors import InvalidFieldError, OperatorActionError, UnknownOperatorError
from dexshare.operators.base import (
    ActionReplayOperator,
    LaggyPilot,
    NoisyPilot,
    Operator,
    OperatorAction,
)
from dexshare.operators.registry import list_operators, make_operator

T, D = 2000, 7


def _recording(seed=0, n=T):
    rng = np.random.default_rng(seed)
    actions = np.cumsum(rng.normal(scale=0.01, size=(n, D)), axis=0)  # distinct every step
    keypoints = rng.normal(scale=0.05, size=(n, 21, 3))
    return actions, keypoints


def _roll(op, n=T, seed=None):
    op.reset(seed)
    return [op.act({"step": t}) for t in range(n)]


def _binomial_ok(k, n, p, z=4.5):
    sd = math.sqrt(n * p * (1 - p))
    return n * p - z * sd <= k <= n * p + z * sd


def test_replay_returns_the_recording_and_refuses_to_run_past_it():
    actions, kp = _recording(n=5)
    kp[2] = np.nan  # a dataset's missing keypoints
    op = ActionReplayOperator(actions, kp)
    outs = _roll(op, 5)
    np.testing.assert_array_equal(np.stack([o.action for o in outs]), actions)
    assert outs[2].hand_keypoints is None and outs[3].hand_keypoints.shape == (21, 3)
    with pytest.raises(OperatorActionError, match="no more actions"):
        op.act({})
    op.reset(0)
    np.testing.assert_array_equal(op.act({}).action, actions[0])


@pytest.mark.parametrize("epsilon", [0.1, 0.3, 0.7])
def test_noisy_pilot_random_fraction_is_binomial_and_draws_are_uniform(epsilon):
    actions, kp = _recording()
    low, high = -np.arange(1, D + 1) * 0.1, np.arange(1, D + 1) * 0.2
    op = NoisyPilot(ActionReplayOperator(actions, kp), epsilon, low, high, seed=3)
    outs = _roll(op, seed=11)
    random = np.array([o.info["random"] for o in outs])
    assert _binomial_ok(random.sum(), T, epsilon), random.sum()
    got = np.stack([o.action for o in outs])
    np.testing.assert_array_equal(got[~random], actions[~random])  # the others are exactly the base's
    draws = got[random]
    assert (draws >= low).all() and (draws <= high).all()
    # Uniform on [low, high]: each entry's mean is the midpoint within 4.5 standard errors.
    se = (high - low) / math.sqrt(12 * len(draws))
    assert (np.abs(draws.mean(axis=0) - (low + high) / 2) < 4.5 * se).all()
    for o, k in zip(outs, kp, strict=True):  # keypoints are always the camera's, random action or not
        np.testing.assert_array_equal(o.hand_keypoints, k)


@pytest.mark.parametrize("p", [0.2, 0.5, 0.9])
def test_laggy_pilot_repeat_fraction_is_binomial_and_repeats_the_previous_output(p):
    actions, kp = _recording()
    op = LaggyPilot(ActionReplayOperator(actions, kp), p, seed=5)
    outs = _roll(op, seed=2)
    repeated = np.array([o.info["repeated"] for o in outs])
    assert not repeated[0]
    assert _binomial_ok(repeated[1:].sum(), T - 1, p), repeated.sum()
    for t in range(1, T):
        if repeated[t]:
            np.testing.assert_array_equal(outs[t].action, outs[t - 1].action)
            np.testing.assert_array_equal(outs[t].hand_keypoints, outs[t - 1].hand_keypoints)
        else:
            np.testing.assert_array_equal(outs[t].action, actions[t])  # the base kept stepping meanwhile
            np.testing.assert_array_equal(outs[t].hand_keypoints, kp[t])


def test_edge_probabilities():
    actions, _ = _recording(n=50)
    for op in (
        NoisyPilot(ActionReplayOperator(actions), 0.0, -1, 1, seed=0),
        LaggyPilot(ActionReplayOperator(actions), 0.0),
    ):
        np.testing.assert_array_equal(np.stack([o.action for o in _roll(op, 50, seed=1)]), actions)
    outs = _roll(NoisyPilot(ActionReplayOperator(actions), 1.0, -1, 1, seed=0), 50, seed=1)
    assert all(o.info["random"] for o in outs)
    outs = _roll(LaggyPilot(ActionReplayOperator(actions), 1.0, seed=0), 50, seed=1)
    np.testing.assert_array_equal(np.stack([o.action for o in outs]), np.repeat(actions[:1], 50, axis=0))


def test_seeding_is_reproducible_and_seeds_differ():
    actions, kp = _recording(n=300)

    def run(wrapper_seed, reset_seed):
        base = ActionReplayOperator(actions, kp)
        op = LaggyPilot(NoisyPilot(base, 0.3, -1, 1, seed=wrapper_seed), 0.4, seed=wrapper_seed)
        return np.stack([o.action for o in _roll(op, 300, seed=reset_seed)])

    np.testing.assert_array_equal(run(1, 7), run(1, 7))
    assert not np.array_equal(run(1, 7), run(1, 8))
    assert not np.array_equal(run(1, 7), run(2, 7))
    # The same operator object, reset again with the same seed, repeats itself.
    op = NoisyPilot(ActionReplayOperator(actions, kp), 0.5, -1, 1, seed=4)
    a = np.stack([o.action for o in _roll(op, 300, seed=9)])
    b = np.stack([o.action for o in _roll(op, 300, seed=9)])
    np.testing.assert_array_equal(a, b)


def test_validation_names_what_is_valid():
    actions, _ = _recording(n=3)
    base = ActionReplayOperator(actions)
    with pytest.raises(InvalidFieldError, match=r"\[0, 1\]"):
        NoisyPilot(base, 1.5, -1, 1)
    with pytest.raises(InvalidFieldError, match=r"\[0, 1\]"):
        LaggyPilot(base, -0.1)
    with pytest.raises(InvalidFieldError, match="low"):
        NoisyPilot(base, 0.1, 1, -1)
    with pytest.raises(InvalidFieldError, match=r"\(7,\)"):
        NoisyPilot(base, 0.1, np.zeros(3), 1)
    with pytest.raises(InvalidFieldError, match="Operator"):
        LaggyPilot("not an operator", 0.1)  # type: ignore[arg-type]
    with pytest.raises(InvalidFieldError, match="seed"):
        base.reset(-3)

    class Broken(Operator):
        name = "broken"

        def _reset(self, seed):
            pass

        def _act(self, obs, info):
            return OperatorAction(np.zeros(3))

    with pytest.raises(OperatorActionError, match=r"shape \(7,\)"):
        Broken(7).act({})
    with pytest.raises(UnknownOperatorError, match="action_replay, expert, laggy_pilot, noisy_expert, noisy_pilot"):
        make_operator("telepathy")


def test_registry_and_results_are_immutable():
    assert {"action_replay", "laggy_pilot", "noisy_pilot"} <= set(list_operators())
    actions, _ = _recording(n=4)
    op = make_operator("laggy_pilot", base=make_operator("action_replay", actions=actions), p=0.5, seed=0)
    out = _roll(op, 1, seed=0)[0]
    with pytest.raises(ValueError):
        out.action[0] = 1.0
    with pytest.raises(TypeError):
        out.info["repeated"] = True  # type: ignore[index]


def test_replay_of_a_recorded_dataset_episode(tmp_path):
    actions, kp = _recording(n=12)
    with DatasetWriter(tmp_path / "ds", fps=10, features=dexshare_features(2, D)) as w:
        for t in range(12):
            w.add_frame(
                observation_state=[0, t],
                action=actions[t],
                action_human=actions[t],
                gamma=0.0,
                hand_keypoints=None if t == 4 else kp[t],
            )
        w.end_episode(task="t", success=True, mode="human", operator="me")
    op = ActionReplayOperator.from_dataset(DexshareDataset(tmp_path / "ds"), 0)
    outs = _roll(op, 12)
    np.testing.assert_allclose(np.stack([o.action for o in outs]), actions, atol=1e-6)  # float32 storage
    assert outs[4].hand_keypoints is None
    np.testing.assert_allclose(outs[5].hand_keypoints, kp[5], atol=1e-6)
