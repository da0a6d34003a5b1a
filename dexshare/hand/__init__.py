"""Hand keypoints, estimators (MediaPipe, synthetic) and filters: the human side of teleoperation."""

from __future__ import annotations

from dexshare.hand.estimator import HandEstimator, HandFrame
from dexshare.hand.keypoints import FINGER_KEYPOINTS, HandKeypoints, check_keypoints, fit_wrist_frame

__all__ = [
    "FINGER_KEYPOINTS",
    "HandEstimator",
    "HandFrame",
    "HandKeypoints",
    "check_keypoints",
    "fit_wrist_frame",
]
