"""RetargetPipeline on synthetic hands: filters, the tracking guard, handedness, bad input."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from dexshare.errors import HandednessError, InvalidKeypointsError, UnknownChoiceError
from dexshare.hand.estimator import HandFrame
from dexshare.hand.synthetic import SyntheticHand, VisionNoise, pose_motion, wrist_pose
from dexshare.retarget import PipelineConfig, RetargetPipeline, load_retargeter
from dexshare.retarget.pipeline import keypoint_frames


def _motion(n_per_segment=12):
    qs = pose_motion(["open", "pinch", "power", "open"], n_per_segment)
    poses = [wrist_pose([0.01 * np.sin(i / 5), 0.0, 0.5], [0.0, 0.02 * i, 0.0]) for i in range(len(qs))]
    return qs, poses


@pytest.mark.parametrize("robot", ["allegro_right", "panda_gripper", "panda_arm"])
def test_dropouts_are_held_and_flagged(robot):
    qs, poses = _motion()
    hand = SyntheticHand(noise=VisionNoise(jitter_m=0.002, dropout_prob=0.3), seed=3).script(qs, poses)
    pipe = RetargetPipeline(load_retargeter(robot), PipelineConfig(joint_filter="one_euro"))
    steps = list(pipe.run(hand.frames()))
    lost = [s for s in steps if not s.detected]
    assert 0 < len(lost) < len(steps)
    for prev, s in itertools.pairwise(steps):
        assert pipe.retargeter.robot.within_limits(s.q, tol=0.0) and np.all(np.isfinite(s.action))
        if not s.detected and prev.info.get("no_hand_yet") is None:
            np.testing.assert_array_equal(s.q, prev.q)
            assert s.info["tracking_lost"] and np.all(s.action[:6] == 0) and s.keypoints is None
        if s.detected and not prev.detected and prev.info.get("no_hand_yet") is None:
            assert s.info["reacquiring"] and np.all(s.action[:6] == 0)


def test_before_the_first_hand_the_start_pose_is_reported():
    pipe = RetargetPipeline(load_retargeter("allegro_right"))
    step = pipe.step(HandFrame(0, 0.0, None))
    assert not step.detected and step.info["no_hand_yet"] and step.info["tracking_lost"]
    np.testing.assert_array_equal(step.q, pipe.retargeter.robot.neutral())


def test_left_hand_needs_mirroring():
    qs, poses = _motion(4)
    left = SyntheticHand(side="left").script(qs, poses)
    with pytest.raises(HandednessError, match="mirror=True"):
        list(RetargetPipeline(load_retargeter("allegro_right")).run(left.frames()))
    steps = list(RetargetPipeline(load_retargeter("allegro_right", mirror=True)).run(left.frames(), overlap=True))
    right = list(RetargetPipeline(load_retargeter("allegro_right")).run(SyntheticHand().script(qs, poses).frames()))
    np.testing.assert_allclose([s.q for s in steps], [s.q for s in right], atol=1e-6)


def test_bad_config_and_keypoint_arrays():
    with pytest.raises(UnknownChoiceError, match="one_euro"):
        PipelineConfig(keypoint_filter="kalman")
    arr = np.zeros((3, 21, 3))
    arr[1, 4, 0] = np.nan  # a partly NaN frame is bad input; an all-NaN frame is a frame without a hand
    with pytest.raises(InvalidKeypointsError, match="frame 1"):
        list(keypoint_frames(arr))
    arr[1] = np.nan
    assert [f.detected for f in keypoint_frames(arr)] == [True, False, True]
    with pytest.raises(InvalidKeypointsError, match=r"\(N, 21, 3\)"):
        list(keypoint_frames(np.zeros((3, 21))))
