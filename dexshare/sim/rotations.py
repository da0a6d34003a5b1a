"""Rotation helpers of the tasks: quaternions (MuJoCo order w, x, y, z) and axis rotations.

``quat_to_mat``, axis-angle ``so3_exp`` / ``so3_log`` and ``skew`` are :mod:`dexshare.geometry`'s (re-exported
here for the tasks).
"""

from __future__ import annotations

import numpy as np

from dexshare.geometry import quat_to_mat, skew, so3_exp, so3_log

__all__ = ["mat_to_quat", "quat_to_mat", "rot_x", "rot_y", "rot_z", "skew", "so3_exp", "so3_log"]


def mat_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix."""
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).reshape(9))
    return q if q[0] >= 0 else -q


def rot_z(yaw: float) -> np.ndarray:
    """Rotation by ``yaw`` [rad] about +z."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_x(angle: float) -> np.ndarray:
    """Rotation by ``angle`` [rad] about +x."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> np.ndarray:
    """Rotation by ``angle`` [rad] about +y."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
