"""panda_arm: wrist delta -> end-effector target -> DLS arm IK with hard joint limits; aperture -> gripper."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from dexshare.errors import DegenerateKeypointsError, HandednessError, InvalidKeypointsError
from dexshare.hand import HandKeypoints
from dexshare.hand.synthetic import SyntheticHand, pose_q, wrist_pose
from dexshare.retarget import load_retargeter
from dexshare.retarget.wrist import apply_delta, rotvec


@pytest.fixture
def arm():
    return load_retargeter("panda_arm")


def test_wrist_motion_moves_the_end_effector_by_the_same_delta(arm):
    hand = SyntheticHand()
    assert arm.method == "arm" and arm.robot.within_limits(arm.q, tol=0.0)
    T0 = arm.ee_pose(arm.q)
    first = arm.retarget(hand.clean_keypoints(pose_q("open"), wrist_pose([0.0, 0.0, 0.5])))
    assert first.action.shape == (7,) and np.all(first.action[:6] == 0) and first.info["wrist_first_frame"]
    T_prev = T0
    for k in range(1, 16):
        T_cam = wrist_pose([0.004 * k, -0.003 * k, 0.5 + 0.002 * k], [0.0, 0.01 * k, 0.02 * k])
        res = arm.retarget(hand.clean_keypoints(pose_q("open"), T_cam))
        T = arm.ee_pose(res.q)
        # The end effector moved by the action's delta (world frame = robot base, R_world_ref = identity).
        np.testing.assert_allclose(T[:3, 3] - T_prev[:3, 3], res.action[:3], atol=1e-4)
        np.testing.assert_allclose(rotvec(T[:3, :3] @ T_prev[:3, :3].T), res.action[3:6], atol=1e-3)
        np.testing.assert_allclose(T, apply_delta(T_prev, res.action[:6]), atol=1e-4)
        assert not res.info["ik_unreachable"] and arm.robot.within_limits(res.q, tol=0.0)
        T_prev = T
    np.testing.assert_allclose(T_prev[:3, 3] - T0[:3, 3], [0.06, -0.045, 0.03], atol=1e-3)


def test_aperture_drives_the_gripper(arm):
    hand = SyntheticHand()
    widths = {}
    for name in ("open", "power", "pinch"):
        arm.reset()
        widths[name] = arm.retarget(hand.clean_keypoints(pose_q(name), np.eye(4))).action[-1]
    assert widths["open"] > widths["power"] > widths["pinch"] >= 0.0


def test_unreachable_targets_are_flagged_and_limits_hold(arm):
    hand = SyntheticHand()
    rng = np.random.default_rng(0)
    kp = hand.clean_keypoints(pose_q("open"))
    res = None
    unreachable = 0
    for k in range(80):  # a large, random wrist walk: out of the workspace and against the limits
        T = wrist_pose(
            rng.normal(0.0, 0.4, 3) + np.array([0.0, 0.0, 0.5]) if k % 2 else [0.03 * k, 0.0, 0.5],
            rng.normal(0.0, 1.0, 3),
        )
        res = arm.retarget(HandKeypoints(kp.positions, frame="wrist", T_ref_wrist=T))
        assert arm.robot.within_limits(res.q, tol=0.0) and np.all(np.isfinite(res.action))
        unreachable += res.info["ik_unreachable"]
        if res.info["ik_unreachable"]:
            # Re-anchored: the commanded pose is the reached one (no hidden offset builds up).
            np.testing.assert_allclose(arm.T_cmd, arm.ee_pose(res.q), atol=1e-12)
    assert unreachable > 0
    arm.reset()
    np.testing.assert_allclose(arm.q, arm.home)


_ARM = {}


@settings(max_examples=40, deadline=None)
@given(
    kind=st.sampled_from(["zeros", "collinear", "far", "noise"]),
    noise=arrays(np.float64, (21, 3), elements=st.floats(-1.0, 1.0)),
    motion=arrays(np.float64, (6,), elements=st.floats(-2.0, 2.0)),
)
def test_every_finite_input_gives_arm_joints_within_limits_or_a_named_error(kind, noise, motion):
    """Finite input: in-limit joints, or a named keypoint error for points that are no hand (always for all
    zeros and collinear points)."""
    arm = _ARM.setdefault("arm", load_retargeter("panda_arm"))
    if kind == "zeros":
        pts = np.zeros((21, 3))
    elif kind == "collinear":
        pts = np.outer(np.linspace(0, 1, 21), noise[0])
    elif kind == "far":
        pts = SyntheticHand().clean_keypoints(pose_q("open")).positions + np.array([10.0, 0.0, 0.0])
    else:
        pts = noise
    T = wrist_pose(motion[:3], motion[3:])
    kp = HandKeypoints(pts @ T[:3, :3].T + T[:3, 3], frame="camera")
    if kind in ("zeros", "collinear"):
        with pytest.raises(DegenerateKeypointsError):
            arm.retarget(kp)
        return
    try:
        res = arm.retarget(kp)
    except (InvalidKeypointsError, HandednessError) as exc:
        assert kind == "noise", exc
        return
    assert np.all(np.isfinite(res.q)) and arm.robot.within_limits(res.q, tol=0.0)
    assert np.all(np.isfinite(res.error)) and np.all(np.isfinite(res.action))
