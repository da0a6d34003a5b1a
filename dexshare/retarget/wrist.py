"""Wrist motion -> actions: ``WristDelta`` (the change of the wrist pose between frames, ``a = f(P_t, P_t+1)``).

The delta is ``dp = p_t+1 - p_t`` and ``dr = log(R_t+1 R_t^T)`` (axis-angle), both in the frame the keypoints'
wrist pose is expressed in (``HandKeypoints.ref_frame``: the camera for an estimator), rotated into the world
frame by ``R_world_ref``. From a monocular camera the wrist rotation is well measured; its translation is
approximate (see ``dexshare.hand.mediapipe_estimator``: depth from the apparent hand size under assumed
intrinsics). :func:`apply_delta` applies a delta to a pose (``p' = p + dp``, ``R' = exp([dr]x) R``): the arm
retargeter integrates the commanded end-effector pose with it.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def rotvec(R: np.ndarray) -> np.ndarray:
    """Axis-angle vector [rad] of a rotation matrix (robust near 0 and pi; pinocchio's ``log3``)."""
    import pinocchio as pin

    return np.asarray(pin.log3(np.asarray(R, dtype=float)))


def apply_delta(T_world_ee: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """The pose ``T_world_ee`` moved by a world-frame delta ``[dp (3) [m], dr (3) [rad]]`` (README Conventions)."""
    import pinocchio as pin

    T = np.array(T_world_ee, dtype=float, copy=True)
    d = np.asarray(delta, dtype=float)
    T[:3, 3] = T[:3, 3] + d[:3]
    T[:3, :3] = pin.exp3(d[3:6]) @ T[:3, :3]
    return T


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
            dp = self.R_world_ref @ (T[:3, 3] - self.prev[:3, 3]) * self.translation_scale
            dr = self.R_world_ref @ rotvec(T[:3, :3] @ self.prev[:3, :3].T)
            delta = np.concatenate([dp, dr])
        self.prev = T.copy()
        return delta, info
