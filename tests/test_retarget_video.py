"""The real video end to end (shared/data/human_hand_video.mp4): MediaPipe -> filters -> retargeting -> guard."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import shared_file

from dexshare.hand.mediapipe_estimator import MediaPipeHandEstimator
from dexshare.hand.sources import read_video
from dexshare.retarget import load_retargeter
from dexshare.retarget.pipeline import PipelineConfig, RetargetPipeline

#: Frames blanked (black) to simulate dropouts: a long loss, a short one, a single frame.
BLANK = [*range(150, 166), 300, 301, 450]


@pytest.fixture(scope="module")
def files():
    return (
        shared_file("data/human_hand_video.mp4"),
        shared_file("models/hand_landmarker.task"),
        shared_file("data/human_joint_right.npy"),
    )


@pytest.fixture(scope="module")
def clean_run(files):
    video, model, _ = files
    pipe = RetargetPipeline(load_retargeter("allegro_right"))
    with MediaPipeHandEstimator(video, model_path=str(model)) as est:
        return list(pipe.run(est.frames(), overlap=True)), pipe


@pytest.fixture(scope="module")
def reference_q(files):
    """Joints from retargeting the recorded keypoints of the same motion (no vision, no filter)."""
    rt = load_retargeter("allegro_right")
    return np.array([rt.retarget(k).q for k in np.load(files[2])])


def test_video_end_to_end(clean_run, reference_q):
    steps, pipe = clean_run
    robot = pipe.retargeter.robot
    assert len(steps) == 621 and [s.frame for s in steps] == list(range(621))
    assert np.mean([s.detected for s in steps]) >= 0.95
    q = np.array([s.q for s in steps])
    assert all(robot.within_limits(x, tol=0.0) for x in q)
    dq = np.abs(np.diff(q, axis=0)).max(axis=1)
    ref_dq = np.abs(np.diff(reference_q, axis=0)).max(axis=1)
    # Joint steps stay within what the motion itself needs (the hand opens and closes within a few frames),
    # and the filter removes jitter: the mean joint acceleration is below that of the unfiltered recording.
    assert dq.max() <= ref_dq.max() + 0.1, (dq.max(), ref_dq.max())
    jitter, ref_jitter = (np.abs(np.diff(x, 2, axis=0)).mean() for x in (q, reference_q))
    assert jitter < 0.8 * ref_jitter, (jitter, ref_jitter)
    assert all(s.keypoints is not None and s.keypoints.shape == (21, 3) for s in steps if s.detected)
    assert all(np.isfinite(s.error) and s.error < 0.1 for s in steps if s.detected)


def test_dropouts_hold_then_reacquire_without_jump(files, clean_run):
    video, model, _ = files
    clean_steps, _ = clean_run
    clean_dq = np.abs(np.diff([s.q for s in clean_steps], axis=0)).max(axis=1)
    blend = 5
    pipe = RetargetPipeline(load_retargeter("allegro_right"), PipelineConfig(blend_frames=blend))
    est = MediaPipeHandEstimator(None, model_path=str(model))
    steps = []
    try:
        for i, t, rgb in read_video(video):
            steps.append(pipe.step(est.estimate(np.zeros_like(rgb) if i in BLANK else rgb, t, i)))
    finally:
        est.close()
    detected = np.array([s.detected for s in steps])
    assert not detected[BLANK].any() and detected.mean() >= 0.95 - len(BLANK) / 621
    q = np.array([s.q for s in steps])
    for start, end in ((150, 166), (300, 302), (450, 451)):
        # Held: the last command, flagged, with a zero wrist delta.
        for i in range(start, end):
            assert steps[i].info["tracking_lost"] and steps[i].info["lost_frames"] == i - start + 1
            np.testing.assert_array_equal(q[i], q[start - 1])
            assert np.all(steps[i].action[:6] == 0.0)
        # Re-acquired: blended over `blend` frames, each step at most the clean run's largest, no wrist jump.
        back = next(i for i in range(end, end + 30) if detected[i])
        assert steps[back].info["reacquiring"]
        np.testing.assert_array_equal(steps[back].action[:6], 0.0)
        jumps = np.abs(np.diff(q[back - 1 : back + blend + 1], axis=0)).max(axis=1)
        assert jumps.max() <= clean_dq.max() + 1e-9, (start, jumps)
        # The first step after the loss covers at most 1 / (blend + 1) of the gap to the new pose (+ motion).
        gap = np.abs(q[back + blend] - q[start - 1]).max()
        assert jumps[0] <= gap / (blend + 1) + clean_dq.max() / 2, (jumps[0], gap)
    assert all(pipe.retargeter.robot.within_limits(x, tol=0.0) for x in q)
