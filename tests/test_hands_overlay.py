"""The orange keypoint skeleton over the white hand, on every hand: it reaches the hand's fingertips, not past them."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import shared_file

import dexshare
import dexshare.robot

pytest.importorskip("meshcat", reason="the overlay is drawn by dexshare.viz: pip install 'dexshare[viz]'")

HANDS = [
    n for n in dexshare.robot.list_robots() if n != "human_hand" and dexshare.robot.load_robot_config(n).kind == "hand"
]


def _loadable(name):
    try:
        return dexshare.load_robot(name)
    except dexshare.errors.HandPackageNotFoundError as exc:
        pytest.skip(f"{name}: {exc}")


@pytest.fixture(scope="module")
def video():
    return np.load(shared_file("data/human_joint_right.npy"))[::20]


@pytest.mark.parametrize("name", HANDS)
def test_skeleton_tips_meet_the_retargeted_fingertips(name, video):
    from dexshare.hand.keypoints import HandKeypoints
    from dexshare.retarget import load_retargeter
    from dexshare.viz import HandView

    robot = _loadable(name)
    rt = load_retargeter(robot, "vector")
    view = HandView(robot)
    tips = {f: i for f, i in (("thumb", 4), ("index", 8), ("middle", 12), ("ring", 16), ("pinky", 20))}
    aligned, reach_robot, reach_skeleton = [], [], []
    for k in video:
        kp = HandKeypoints(k, side="right")
        if robot.side == "left":
            kp = kp.mirrored()
        q = rt.retarget(kp).q
        pts = view.skeleton_points(kp.positions)  # robot root frame
        for finger, frame in robot.config.fingertips.items():
            p_tip = robot.frame_positions(q, [frame])[0]
            aligned.append(np.linalg.norm(pts[tips[finger]] - p_tip))
        fk = robot.frame_positions(q, list(robot.config.fingertips.values()))
        reach_robot.append(np.linalg.norm(fk, axis=1).max())
        reach_skeleton.append(np.linalg.norm(pts[[tips[f] for f in robot.config.fingertips]], axis=1).max())
    # The skeleton's fingertips sit on the hand's: the aligned tip error is the retargeting residual (cm-scale).
    assert float(np.mean(aligned)) < 0.03, float(np.mean(aligned))
    ratio = float(np.median(reach_skeleton) / np.median(reach_robot))
    assert 0.8 < ratio < 1.2, ratio  # not 1.5x past the fingertips


def test_allegro_skeleton_no_longer_overshoots(video):
    """The old overlay (s R kp from the palm origin) reached ~1.5x past Allegro's tips; the new one does not."""
    from dexshare.viz import HandView

    robot = dexshare.load_robot("allegro_right")
    view = HandView(robot)
    kp = video[0]
    old = robot.config.scaling * kp @ robot.R_palm_human.T
    new = view.skeleton_points(kp)
    reach = np.linalg.norm(robot.frame_positions(robot.neutral(), list(robot.config.fingertips.values())), axis=1)
    assert np.linalg.norm(old[12]) > 1.3 * reach.max()
    assert np.linalg.norm(new[12]) < 1.15 * reach.max()
