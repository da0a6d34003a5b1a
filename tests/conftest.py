"""Shared fixtures: the read-only ``../shared`` folder (recorded video, keypoints, hand model)."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"


def shared_file(relative: str) -> Path:
    """A file of ``../shared``, or skip the test saying which file is missing."""
    path = SHARED / relative
    if not path.is_file():
        pytest.skip(f"needs ../shared/{relative} (the project's shared data folder beside the checkout)")
    return path


@pytest.fixture
def human_keypoints_file() -> Path:
    return shared_file("data/human_joint_right.npy")


@pytest.fixture
def hand_video_file() -> Path:
    return shared_file("data/human_hand_video.mp4")


@pytest.fixture
def hand_model_file() -> Path:
    return shared_file("models/hand_landmarker.task")
