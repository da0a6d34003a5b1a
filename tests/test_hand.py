import numpy as np
import pytest

from dexshare.errors import InvalidKeypointsError
from dexshare.hand import HandKeypoints, fit_wrist_frame
from dexshare.hand.filters import LowPassFilter, OneEuroFilter, TrackingGuard
from dexshare.hand.synthetic import SyntheticHand, VisionNoise, pose_q, wrist_pose


def test_bad_keypoints_raise():
    with pytest.raises(InvalidKeypointsError):
        HandKeypoints(np.zeros((20, 3)))
    bad = np.zeros((21, 3))
    bad[3, 1] = np.nan
    with pytest.raises(InvalidKeypointsError, match="keypoints \\[3\\]"):
        HandKeypoints(bad)
    bad[3, 1] = np.inf
    with pytest.raises(InvalidKeypointsError):
        HandKeypoints(bad)


def test_canonical_frame_is_camera_independent(human_keypoints_file):
    ref = np.load(human_keypoints_file)[100]
    T = wrist_pose([0.1, -0.2, 0.6], [0.4, -1.0, 2.0])
    cam = HandKeypoints(ref @ T[:3, :3].T + T[:3, 3], frame="camera")
    back = cam.to_wrist()
    np.testing.assert_allclose(back.positions, ref, atol=1e-9)
    np.testing.assert_allclose(back.T_ref_wrist, T, atol=1e-9)
    # The recorded keypoints are already canonical: the fit there is the identity.
    np.testing.assert_allclose(fit_wrist_frame(ref)[0], np.eye(4), atol=1e-9)


def test_left_hand_mirrors_to_right():
    q = pose_q("power")
    T = wrist_pose([0.0, 0.1, 0.5], [0.3, 0.2, -0.5])
    right = SyntheticHand("right").clean_keypoints(q).positions
    left = SyntheticHand("left").clean_keypoints(q, T).to_wrist()
    assert left.positions[2, 1] < 0 < right[2, 1]  # the thumb lies on -y for a left hand
    mirrored = left.mirrored()
    assert mirrored.side == "right"
    np.testing.assert_allclose(mirrored.positions, right, atol=1e-9)
    assert np.linalg.det(mirrored.T_ref_wrist[:3, :3]) == pytest.approx(1.0)


def test_degenerate_frames_are_flagged_not_nan():
    for pts in (np.zeros((21, 3)), np.outer(np.arange(21), [0.0, 0.0, 0.01])):
        kp = HandKeypoints(pts, frame="camera").to_wrist()
        assert kp.info["degenerate_frame"] and np.all(np.isfinite(kp.positions))


def test_synthetic_poses():
    hand = SyntheticHand()
    kp = {n: hand.clean_keypoints(pose_q(n)).positions for n in ("open", "pinch", "power")}
    assert np.linalg.norm(kp["pinch"][4] - kp["pinch"][8]) < 0.015 < np.linalg.norm(kp["open"][4] - kp["open"][8])
    tips = [8, 12, 16, 20]
    assert np.all(np.linalg.norm(kp["power"][tips], axis=1) < np.linalg.norm(kp["open"][tips], axis=1) - 0.03)


def test_synthetic_noise_models():
    q = pose_q("open")
    noisy = SyntheticHand(noise=VisionNoise(jitter_m=0.003, depth_bias_m=0.05), seed=1)
    clean = SyntheticHand().clean_keypoints(q, np.eye(4)).positions
    kp = noisy.observe(q, np.eye(4))
    assert kp is not None
    offset = kp.positions - clean
    assert abs(offset[:, 2].mean() - 0.05) < 0.003 and 0.001 < offset[:, 0].std() < 0.005
    drops = SyntheticHand(noise=VisionNoise(dropout_prob=0.5), seed=2)
    seen = [drops.observe(q) is None for _ in range(200)]
    assert 60 < sum(seen) < 140
    lag = SyntheticHand(noise=VisionNoise(lag_frames=2))
    outs = [lag.observe(pose_q(n)) for n in ("open", "pinch", "power", "power")]
    np.testing.assert_allclose(outs[3].positions, lag.clean_keypoints(pose_q("pinch")).positions)


def test_filters():
    lp = LowPassFilter(0.5)
    assert lp(np.ones(3))[0] == 1.0 and lp(np.zeros(3))[0] == 0.5
    oe = OneEuroFilter(min_cutoff=1.0, beta=0.0)
    oe(np.zeros(2), 0.0)
    y = oe(np.ones(2), 1 / 30)
    assert 0 < y[0] < 0.3
    with pytest.raises(InvalidKeypointsError):
        oe(np.array([np.nan, 0.0]), 2 / 30)


def test_tracking_guard_holds_and_reacquires_without_jump():
    g = TrackingGuard(blend_frames=4)
    g.update(np.zeros(3))
    held, info = g.update(None)
    assert info["tracking_lost"] and np.all(held == 0)
    outs = [g.update(np.ones(3))[0] for _ in range(6)]
    steps = np.diff([0.0] + [o[0] for o in outs])
    assert np.all(steps >= 0) and steps.max() < 0.35 and outs[-1][0] == 1.0
