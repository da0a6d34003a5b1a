"""Smoke test: examples/retarget_video.py on the shared recording."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_retarget_video_example_runs(hand_video_file, hand_model_file):
    cmd = [
        sys.executable,
        str(ROOT / "examples" / "retarget_video.py"),
        str(hand_video_file),
        "--model",
        str(hand_model_file),
        "--max-frames",
        "40",
        "--robot",
        "panda_gripper",
    ]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=True).stdout
    assert "40 frames, 40 with a hand (100.0%)" in out
    assert "joints within limits on every frame: True" in out
