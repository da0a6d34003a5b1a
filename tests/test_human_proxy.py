"""BCProxyOperator (a BC agent trained on a few demonstrations) and ReplayOperator (recorded keypoints, video)."""

from __future__ import annotations

import numpy as np
import pytest

from dexshare.errors import InvalidFieldError, ReplayError
from dexshare.operators import BCProxyOperator, ReplayOperator, make_operator
from dexshare.operators.human import SimulatedHuman
from dexshare.sim import make


@pytest.fixture(scope="module")
def drawer():
    task = make("gripper_drawer")
    yield task
    task.close()


def test_replay_npy_through_the_retargeter(human_keypoints_file):
    kp = np.load(human_keypoints_file)
    op = ReplayOperator(human_keypoints_file, "allegro_right", fps=30.0, control_hz=20.0)
    assert op.horizon == (len(kp) - 1) * 2 // 3 + 1
    op.reset()
    outs = [op.act(None) for _ in range(op.horizon)]
    for t, out in enumerate(outs):
        assert out.action.shape == (22,) and np.isfinite(out.action).all()
        assert np.array_equal(out.action[:6], np.zeros(6))  # wrist-frame keypoints carry no wrist motion
        assert out.info["frame"] == (3 * t) // 2
        assert np.allclose(out.hand_keypoints, kp[(3 * t) // 2])
    fingers = np.stack([o.action[6:] for o in outs])
    assert np.ptp(fingers, axis=0).max() > 0.3  # the recorded fingers move, so do the robot's
    with pytest.raises(ReplayError, match="reset"):
        op.act(None)
    op.reset()
    assert np.allclose(op.act(None).action, outs[0].action)


def test_replay_gripper_and_dropouts_are_held(human_keypoints_file):
    kp = np.load(human_keypoints_file)[:40].copy()
    kp[10:13] = np.nan  # three frames without a hand
    op = make_operator("replay", source=kp, robot="panda_gripper", fps=20.0, control_hz=20.0)
    op.reset()
    outs = [op.act(None) for _ in range(40)]
    widths = np.array([o.action[6] for o in outs])
    assert ((widths >= 0) & (widths <= 0.08)).all()
    for t in (10, 11, 12):
        assert outs[t].info["tracking_lost"] and outs[t].hand_keypoints is None
        assert outs[t].action[6] == outs[9].action[6]
    assert not outs[13].info["tracking_lost"]


def test_replay_video_through_the_estimator(hand_video_file, hand_model_file):
    op = ReplayOperator(
        hand_video_file,
        "allegro_right",
        control_hz=20.0,
        estimator_options={"model_path": str(hand_model_file), "max_frames": 46},
    )
    assert op.source_kind == "video" and op.fps == pytest.approx(30.0, rel=1e-3)
    assert op.horizon == 31
    op.reset()
    outs = [op.act(None) for _ in range(op.horizon)]
    assert all(np.isfinite(o.action).all() for o in outs)
    assert all(o.hand_keypoints is not None for o in outs)  # every frame of the video has the hand
    moved = np.linalg.norm(np.stack([o.action[:3] for o in outs[1:]]), axis=1)
    assert moved.max() > 1e-4  # camera-frame keypoints: the estimated wrist moves


def test_replay_bad_input():
    with pytest.raises(ReplayError, match=r"\(N, 21, 3\)"):
        ReplayOperator(np.zeros((5, 20, 3)))
    with pytest.raises(ReplayError, match="no such file"):
        ReplayOperator("/nonexistent/keypoints.npy")
    with pytest.raises(InvalidFieldError, match="rotation"):
        ReplayOperator(np.zeros((5, 21, 3)) + np.arange(21)[None, :, None] * 0.01, R_world_camera=2 * np.eye(3))


def test_bc_proxy_trained_on_a_few_demonstrations(drawer):
    demo = SimulatedHuman(drawer, "expert", noise="calibrated", seed=0)
    proxy, report = BCProxyOperator.train(drawer, episodes=2, operator=demo, steps=300, seed=0)
    assert report["successes"] == 2 and report["samples"] > 40
    assert report["fit"]["loss_last"] < 0.5 * report["fit"]["loss_first"]
    # the proxy imitates: closer to the demonstrated actions than their mean is
    obs, info = drawer.reset(seed=0)
    demo.reset(0)
    states, actions = [], []
    for _ in range(30):
        a = demo.act(obs, info).action
        states.append(obs)
        actions.append(a)
        obs, _, terminated, truncated, info = drawer.step(a)
        if terminated or truncated:
            break
    proxy.reset(0)
    pred = np.stack([proxy.act(s).action for s in states])
    A = np.stack(actions)
    assert np.mean((pred - A) ** 2) < np.mean((A - A.mean(axis=0)) ** 2)
    out = proxy.act(states[0])
    assert out.hand_keypoints is None and out.info["proxy"] == "bc"
    assert isinstance(make_operator("proxy", agent=proxy.agent), BCProxyOperator)


def test_bc_proxy_wraps_any_act_and_rejects_bad_agents():
    class Constant:
        def act(self, state):
            return np.full(3, float(np.sum(state)))

    op = BCProxyOperator(Constant(), action_dim=3)
    op.reset(0)
    assert np.allclose(op.act(np.ones(4)).action, 4.0)
    with pytest.raises(InvalidFieldError, match="act"):
        BCProxyOperator(object(), action_dim=3)
    from dexshare.agents import BCAgent

    with pytest.raises(InvalidFieldError, match="action_dim"):
        BCProxyOperator(BCAgent())  # not fitted: no action size yet
