"""Wrist motion -> actions: ``WristDelta`` (the change of the wrist pose between frames, ``a = f(P_t, P_t+1)``).

The delta is ``dp = p_t+1 - p_t`` and ``dr = log(R_t+1 R_t^T)`` (axis-angle), both in the frame the keypoints'
wrist pose is expressed in (``HandKeypoints.ref_frame``: the camera for an estimator), rotated into the world
frame by ``R_world_ref``. From a monocular camera the wrist rotation is well measured; its translation is
approximate (see ``dexshare.hand.mediapipe_estimator``: depth from the apparent hand size under assumed
intrinsics). The rotations and deltas are those of :mod:`dexshare.geometry` (:func:`~dexshare.geometry.pose_delta`;
:func:`~dexshare.geometry.apply_pose_delta` applies a delta, ``p' = p + dp``, ``R' = exp([dr]x) R``: the arm
retargeter integrates the commanded end-effector pose with it).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dexshare.geometry import apply_pose_delta, pose_delta, so3_log

#: The axis-angle vector [rad] of a rotation matrix: :func:`dexshare.geometry.so3_log`.
rotvec = so3_log
#: A pose moved by a delta ``[dp, dr]`` in its parent frame: :func:`dexshare.geometry.apply_pose_delta`.
apply_delta = apply_pose_delta


class WristDelta:
    """Turns successive wrist poses ``T_ref_wrist`` into ``[dp (3) [m], dr (3) [rad]]`` world-frame deltas.

    Args:
        R_world_ref: (3, 3) rotation from the keypoints' reference frame (camera) to the world frame.
        translation_scale: robot metres per human metre of wrist motion.

    """

    def __init__(self, R_world_ref: np.ndarray | None = None, translation_scale: float = 1.0) -> None:
        self.R_world_ref = np.eye(3) if R_world_ref is None else np.asarray(R_world_ref, dtype=float)
        self.translation_scale = float(translation_scale)
        self.prev: np.ndarray | None = None
        self._rotate = not np.array_equal(self.R_world_ref, np.eye(3))  # the identity leaves [dp, dr] as they are

    def reset(self) -> None:
        """Forget the previous pose: the next delta is zero (re-acquisition without a jump)."""
        self.prev = None

    def step(self, T_ref_wrist: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        """The world-frame delta from the previous pose to ``T_ref_wrist`` (zero on the first call)."""
        T = np.asarray(T_ref_wrist, dtype=float)
        info: dict[str, Any] = {}
        if self.prev is None:
            delta = np.zeros(6)
            info["wrist_first_frame"] = True
        else:
            delta = pose_delta(self.prev, T)
            if self._rotate:
                delta[:3] = self.R_world_ref @ delta[:3]
                delta[3:] = self.R_world_ref @ delta[3:]
            if self.translation_scale != 1.0:
                delta[:3] *= self.translation_scale
        self.prev = T.copy()
        return delta, info
