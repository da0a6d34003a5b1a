"""``HandActionStream`` (the LeRobot teleoperator's core) on a synthetic hand: holds, the γ ramp, γ = 0 exactness."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dexshare.agents import BCAgent, BCConfig
from dexshare.blend import LinearBlender
from dexshare.errors import InvalidFieldError, TeleopError
from dexshare.hand.estimator import HandFrame
from dexshare.hand.synthetic import SyntheticHand, pose_motion, wrist_pose
from dexshare.retarget import RetargetPipeline, load_retargeter
from dexshare.robot import load_robot
from dexshare.teleop.control import LiveRatio
from dexshare.teleop.link import SimLink, lookup, publish, withdraw
from dexshare.teleop.stream import HandActionStream, StreamConfig, action_layout, feature_names

ROBOT = "allegro_right"
LOST = range(14, 20)


@pytest.fixture(scope="module")
def frames() -> list[HandFrame]:
    qs = pose_motion(["open", "power", "open", "power"], frames_per_segment=10)
    poses = [wrist_pose([0.02 * i / len(qs), 0.0, 0.6]) for i in range(len(qs))]
    out = list(SyntheticHand().script(qs, poses).frames())
    return [dataclasses.replace(f, keypoints=None) if i in LOST else f for i, f in enumerate(out)]


@pytest.fixture(scope="module")
def agent() -> BCAgent:
    rng = np.random.default_rng(0)
    a = BCAgent(BCConfig(hidden=16, steps=30, seed=0))
    a.fit(rng.normal(size=(40, 5)), rng.normal(scale=0.2, size=(40, 22)))
    return a


def _stream(frames, agent=None, gamma=0.0, **config):
    pipe = RetargetPipeline(load_retargeter(ROBOT))
    blender = None if agent is None else LinearBlender(agent)
    ratio = LiveRatio(gamma, agent_available=agent is not None)
    return HandActionStream(frames, pipe, blender=blender, ratio=ratio, config=StreamConfig(overlap=False, **config))


def _actions(stream, n, state=None, commands=None):
    out = []
    for i in range(n):
        if commands and i in commands:
            stream.ratio.command(commands[i])
        out.append(stream.step(state))
    return out


def test_layout_names_match_the_tasks():
    from dexshare.sim import make

    for task in ("gripper_drawer", "hand_door"):
        t = make(task)
        assert action_layout(load_robot(t.spec.robot)) == t.spec.action_layout
    assert feature_names(action_layout(load_robot("panda_gripper"))) == (
        "dp[0]", "dp[1]", "dp[2]", "dr[0]", "dr[1]", "dr[2]", "width",
    )  # fmt: skip


def test_gamma_zero_with_an_agent_is_the_human_alone_bit_for_bit(frames, agent):
    state = np.linspace(-1, 1, 5)
    plain = _actions(_stream(frames), len(frames))
    shared0 = _actions(_stream(frames, agent, 0.0), len(frames), state)
    for a, b in zip(plain, shared0, strict=True):
        assert np.array_equal(a.action, b.action) and b.gamma == 0.0


def test_a_lost_hand_holds_the_last_command(frames, agent):
    steps = _actions(_stream(frames, agent, 0.5, gamma_rate=1e9), len(frames) + 2, np.zeros(5))
    before = steps[LOST.start - 1]
    assert before.gamma == 0.5 and not before.held
    for i in LOST:
        s = steps[i]
        assert s.held and s.info["tracking_lost"] and s.gamma == 0.0
        np.testing.assert_array_equal(s.action[:6], 0.0)
        np.testing.assert_array_equal(s.action[6:], before.action[6:])
    # Back: the joints move from the held shared command over rejoin_frames, never at once.
    back = steps[LOST.stop]
    assert back.info.get("rejoining")
    gap = np.abs(steps[LOST.stop + 4].action[6:] - before.action[6:]).max()
    assert np.abs(back.action[6:] - before.action[6:]).max() <= gap
    end = steps[-1]
    assert end.held and end.info["source_ended"] and end.frame == -1


def test_entering_and_leaving_shared_control_ramps(frames, agent):
    state = np.zeros(5)
    rate, hz = 3.0, 30.0
    steps = _actions(_stream(frames, agent, 0.0, gamma_rate=rate, control_hz=hz), 14, state, {2: "1", 9: "0"})
    g = np.array([s.gamma for s in steps])
    assert g[1] == 0.0 and g.max() > 0.5 and g[-1] < g.max()
    assert np.abs(np.diff(g)).max() <= rate / hz + 1e-12
    # The command changes from a change of γ by at most rate/hz of |a_agent - a_h| per step.
    for s, prev in zip(steps[3:], steps[2:], strict=False):
        assert abs(s.gamma - prev.gamma) <= rate / hz + 1e-12


def test_shared_control_needs_a_state(frames, agent):
    stream = _stream(frames, agent, 0.5)
    with pytest.raises(TeleopError, match="state"):
        stream.step(None)


@pytest.mark.parametrize("field,value", [("gamma_rate", 0.0), ("rejoin_frames", 0), ("control_hz", -1.0)])
def test_bad_stream_config(field, value):
    with pytest.raises(InvalidFieldError, match=field):
        StreamConfig(**{field: value})


def test_link_publish_lookup_withdraw():
    link = SimLink("gripper_drawer", "panda_gripper", ("width",), 16, 30.0, np.zeros(1))
    publish("test-link", link)
    assert lookup("test-link") is link and link.latest_state() is None
    link.publish_state(np.ones(16), 3)
    assert link.episode == 3 and np.array_equal(link.latest_state(), np.ones(16))
    withdraw("test-link", SimLink("x", "y", (), 0, 1.0, np.zeros(0)))  # another robot's link: kept
    assert lookup("test-link") is link
    withdraw("test-link", link)
    assert lookup("test-link") is None
