"""Helpers shared by the task definitions: standard orientations and yaw arithmetic."""

from __future__ import annotations

import numpy as np

from dexshare.sim.rotations import rot_x, rot_y, rot_z

#: The Panda hand's tool centre point on its z axis [m] (``panda_hand_tcp`` in the URDF).
PANDA_TCP = 0.1034
#: Gripper width when open [m].
PANDA_OPEN = 0.08


def gripper_down(yaw: float) -> np.ndarray:
    """R_world_hand of the Panda hand pointing down (+z_hand = -z_world), fingers closing along R @ (0, 1, 0)."""
    return rot_z(yaw) @ rot_x(np.pi)


def hand_palm_down(yaw: float = 0.0) -> np.ndarray:
    """R_world_palm of the Allegro palm facing down (+x_palm = -z_world), fingers along rot_z(yaw) @ +x_world."""
    return rot_z(yaw) @ rot_y(np.pi / 2)


def yaw_of(R: np.ndarray) -> float:
    """Heading [rad] of a rotation's x axis in the x-y plane."""
    return float(np.arctan2(R[1, 0], R[0, 0]))


def finger_yaw(R_world_palm: np.ndarray) -> float:
    """Heading [rad] of the Allegro's finger direction (+z_palm) in the x-y plane (:func:`hand_palm_down`'s yaw)."""
    return float(np.arctan2(R_world_palm[1, 2], R_world_palm[0, 2]))


def body_yaw(xmat: np.ndarray) -> float:
    """Heading of a body from its (9,) or (3, 3) rotation."""
    return yaw_of(np.asarray(xmat).reshape(3, 3))
