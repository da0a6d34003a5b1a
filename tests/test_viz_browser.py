"""The static page in a real browser: headless Chromium renders `dexshare viz demo --html` and the screenshot's
pixels must show a white hand (left) and a cyan hand (right)."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

import dexshare
from dexshare.cli import main
from dexshare.viz import HandView
from dexshare.viz.browser import count_hand_pixels, find_chromium, screenshot

MIN_HAND_PIXELS = 2000  # a hand at 1280x720 covers ~15-20k pixels; its absence leaves (nearly) none


@pytest.fixture(scope="module")
def chromium() -> str:
    """The headless Chromium to render with; tests never install it (``.ci/run`` does)."""
    exe = find_chromium()
    if exe is None:
        pytest.skip(
            "needs headless Chromium (not found on PATH); install it (apt-get install chromium, as .ci/run does)"
        )
    return exe


def test_demo_page_shows_a_white_and_a_cyan_hand(chromium, tmp_path):
    page = tmp_path / "page.html"
    result = CliRunner().invoke(main, ["viz", "demo", "--html", str(page), "--frames", "30"])
    assert result.exit_code == 0, result.output
    shot = screenshot(page, tmp_path / "page.png", chromium=chromium, size=(1280, 720), virtual_time_ms=3000)
    px = count_hand_pixels(shot)
    assert px.white_left > MIN_HAND_PIXELS, px
    assert px.cyan_right > MIN_HAND_PIXELS, px
    # each colour on its own side: the white hand is the human-only one (left), the cyan the shared one (right)
    assert px.white_right < 0.05 * px.white_left and px.cyan_left < 0.05 * px.cyan_right, px


def test_page_without_the_human_hand_has_no_white_hand(chromium, tmp_path):
    """The control: the same scene with the human-only hand hidden leaves no white pixels to count."""
    robot = dexshare.load_robot("allegro_right")
    view = HandView(robot)
    view.update(q_human=None, q_shared=robot.neutral())
    page = view.to_html(tmp_path / "cyan_only.html")
    px = count_hand_pixels(screenshot(page, tmp_path / "cyan_only.png", chromium=chromium, size=(1280, 720)))
    assert px.cyan_right > MIN_HAND_PIXELS and px.white_left + px.white_right < 50, px
