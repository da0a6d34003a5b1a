"""Hand keypoints, estimators (MediaPipe, synthetic) and filters: the human side of teleoperation."""

from __future__ import annotations

from dexshare.hand.estimator import HandEstimator, HandFrame
from dexshare.hand.keypoints import FINGER_KEYPOINTS, HandKeypoints, check_keypoints, fit_wrist_frame
from dexshare.hand.mediapipe_estimator import MediaPipeConfig, MediaPipeHandEstimator
from dexshare.hand.model_bundle import download_hand_model, find_hand_model

__all__ = [
    "FINGER_KEYPOINTS",
    "HandEstimator",
    "HandFrame",
    "HandKeypoints",
    "MediaPipeConfig",
    "MediaPipeHandEstimator",
    "check_keypoints",
    "download_hand_model",
    "find_hand_model",
    "fit_wrist_frame",
]
