"""Every hand in a real browser: headless Chromium shows the white hand (left) with the orange keypoint skeleton
over it and the cyan hand (right), for a frame of the shared recording retargeted onto it."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import shared_file

import dexshare
import dexshare.robot
from dexshare.errors import HandPackageNotFoundError

pytest.importorskip("meshcat", reason="pages are drawn by dexshare.viz: pip install 'dexshare[viz]'")
pytest.importorskip("PIL", reason="the screenshot's pixels are counted with Pillow")

HANDS = [
    n for n in dexshare.robot.list_robots() if n != "human_hand" and dexshare.robot.load_robot_config(n).kind == "hand"
]
MIN_HAND_PIXELS = 1500


@pytest.fixture(scope="module")
def chromium() -> str:
    from dexshare.viz.browser import find_chromium

    exe = find_chromium()
    if exe is None:
        pytest.skip("needs headless Chromium (not found on PATH); install it (apt-get install chromium)")
    return exe


def _orange(png):
    from PIL import Image

    with Image.open(png) as img:
        rgb = np.asarray(img.convert("RGB"), dtype=np.int32)[30:]
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    orange = (r >= 190) & (g >= 80) & (g <= 190) & (b <= 90) & (r - g >= 50)
    lo, hi = rgb.min(axis=-1), rgb.max(axis=-1)
    white = (lo >= 170) & (hi - lo <= 40)
    return orange, white


#: One page per hand takes a headless-Chromium run (about a minute on two busy cores): two hands in the default
#: run (an MJCF one and a mirrored one), every hand in `make test-slow`.
FAST = {"shadow_right", "leap_left"}


@pytest.mark.parametrize("name", [n if n in FAST else pytest.param(n, marks=pytest.mark.slow) for n in HANDS])
def test_hand_page_shows_white_hand_with_skeleton_and_cyan_hand(name, chromium, tmp_path):
    from dexshare.hand.keypoints import HandKeypoints
    from dexshare.retarget import load_retargeter
    from dexshare.viz import HandView, palm_facing_wrist_pose
    from dexshare.viz.browser import count_hand_pixels, screenshot

    try:
        robot = dexshare.load_robot(name)
    except HandPackageNotFoundError as exc:
        pytest.skip(str(exc))
    kp = HandKeypoints(np.load(shared_file("data/human_joint_right.npy"))[300], side="right")
    if robot.side == "left":
        kp = kp.mirrored()
    q = load_retargeter(robot, "vector").retarget(kp).q
    view = HandView(robot)
    view.update(q_human=q, q_shared=q, keypoints=kp.positions, T_world_wrist=palm_facing_wrist_pose(robot))
    page = view.to_html(tmp_path / f"{name}.html")
    shot = screenshot(page, tmp_path / f"{name}.png", chromium=chromium, size=(1280, 720), virtual_time_ms=1500)
    px = count_hand_pixels(shot)
    assert px.white_left > MIN_HAND_PIXELS and px.cyan_right > MIN_HAND_PIXELS, px
    orange, white = _orange(shot)
    half = orange.shape[1] // 2
    # The skeleton is drawn (partly hidden inside the meshes) over the white hand only.
    assert orange[:, :half].sum() > 40 and orange[:, half:].sum() < 0.05 * orange[:, :half].sum()
    # Over the white hand: its centre inside the white hand's bounding box (the fingers a robot lacks, drawn
    # where the human's are, may reach out of it).
    ys, xs = np.nonzero(white[:, :half])
    oy, ox = np.nonzero(orange[:, :half])
    assert ys.min() <= oy.mean() <= ys.max() and xs.min() <= ox.mean() <= xs.max(), (oy.mean(), ox.mean())
