"""``gripper_pick_place``: the Panda gripper picks a 4 cm cube and places it into an open container."""

from __future__ import annotations

from typing import Any

import numpy as np

from dexshare.sim.base import Expert
from dexshare.sim.experts import Decision, ReactiveExpert, Scene, nearest_yaw, rot_error, up_face_yaw
from dexshare.sim.mujoco_task import MujocoTask
from dexshare.sim.rotations import quat_to_mat
from dexshare.sim.tasks._common import PANDA_OPEN, PANDA_TCP, gripper_down, yaw_of

CUBE_HALF = 0.02
CONTAINER_INNER = 0.07  # half width of the container's inside [m]
CONTAINER_WALL_TOP = 0.05
#: Wrist heights [m]: carrying (cube bottom 3 cm over the walls), approaching, grasping, placing.
CARRY_Z = CONTAINER_WALL_TOP + 0.03 + 2 * CUBE_HALF + PANDA_TCP
CLEAR_Z = 2 * CUBE_HALF + 0.04 + PANDA_TCP
GRASP_Z = CUBE_HALF + PANDA_TCP - 0.005
PLACE_Z = 0.008 + CUBE_HALF + PANDA_TCP + 0.015
#: Gripper width [m] that counts as open: clear of the cube, and within what an operator's hand reaches.
OPEN_ENOUGH = 0.055


class GripperPickPlace(MujocoTask):
    """Pick the cube and place it into the container.

    Initial state: cube at x in [-0.12, 0.12], y in [-0.2, -0.06] [m], yaw in [-45, 45] deg; container centre at
    x in [-0.1, 0.1], y in [0.12, 0.2]; gripper open, pointing down, 0.25-0.3 m above the table.
    Success: the cube's centre is inside the container (|dx|, |dy| < 0.07 m, z < 0.05 m), the cube is still
    (speed < 0.05 m/s) and no part of the gripper touches it.
    Task obs: cube position (3), cube quaternion (4), container position (3).
    """

    task_name = "gripper_pick_place"
    robot_name = "panda_gripper"
    description = "pick a 4 cm cube and place it into an open container"
    scene = "tasks/gripper_pick_place.xml"
    default_horizon = 200
    workspace = ((-0.4, -0.4, 0.06), (0.4, 0.4, 0.5))
    task_obs_layout = (("cube_pos", 3), ("cube_quat", 4), ("container_pos", 3))
    relative_points = ("cube_pos", "container_pos")

    def _task_reset(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cube = np.array([rng.uniform(-0.12, 0.12), rng.uniform(-0.2, -0.06), CUBE_HALF + 1e-4])
        yaw = rng.uniform(-np.pi / 4, np.pi / 4)
        c, s = np.cos(yaw), np.sin(yaw)
        self.set_free_pose("cube", cube, np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]))
        self.model.body("container").pos[:] = [rng.uniform(-0.1, 0.1), rng.uniform(0.12, 0.2), 0.0]
        p = np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(0.25, 0.3)])
        return p, gripper_down(rng.uniform(-0.3, 0.3)), np.array([PANDA_OPEN])

    def _task_obs(self) -> np.ndarray:
        j = self.data.joint("cube")
        return np.concatenate([j.qpos[:3], j.qpos[3:7], self.data.body("container").xpos])

    def _task_state(self) -> dict[str, Any]:
        p, R = self.body_pose("cube")
        return {"cube_pos": p, "cube_R": R, "container_pos": self.data.body("container").xpos.copy()}

    def _task_success(self) -> bool:
        cube = self.data.body("cube").xpos
        rel = cube - self.data.body("container").xpos
        still = float(np.linalg.norm(self.data.joint("cube").qvel[:3])) < 0.05
        inside = abs(rel[0]) < CONTAINER_INNER and abs(rel[1]) < CONTAINER_INNER and cube[2] < CONTAINER_WALL_TOP
        return bool(inside and still and not self.robot_contacts({"cube"}))

    def make_expert(self) -> Expert:
        """A :class:`PickPlaceExpert` for this task's observation."""
        return PickPlaceExpert(self.spec, self.object_space, ("cube_pos", "container_pos"))


class PickPlaceExpert(ReactiveExpert):
    """Top-down grasp on the cube's faces, carry over the container, lower, release, withdraw; from ``obs`` alone.

    The scene, each step: the cube is *held* when the gripper width is that of a closed grasp on the cube
    (between 3 and 4.8 cm) and the cube's centre is within 2 cm (xy) / 2.5 cm (z) of the tool centre point; it
    is *in the container* when its centre is inside the walls and below their top. Rules, first match:

    - in the container: open; once open (width > 5.5 cm) rise over it (``release``, ``retreat``);
    - held: rise to the carry height, move the cube over the container (1.5 cm), lower it (``lift``, ``carry``,
      ``lower``); the container rule then releases it;
    - not held: with the gripper over the cube (1 cm, 0.1 rad of the nearest face yaw) and the fingertips at
      the cube's centre (1 cm), or already closing around it (width < 5.5 cm, cube within 1.5 cm), close
      (``close``); over it and open, descend (``descend``); else open and go
      over the cube at a clearance height, rising first if low and more than 2 cm off (``approach``).
    """

    def decide(self, s: Scene) -> Decision:
        """The rules above, applied to the scene ``s``."""
        cube, box = s["cube_pos"], s["container_pos"]
        yaw = nearest_yaw(up_face_yaw(quat_to_mat(s["cube_quat"])), yaw_of(s.R), np.pi / 2)
        R = gripper_down(yaw)
        tcp = s.p + s.R[:, 2] * PANDA_TCP
        width = float(s.fingers[0])
        rel = cube - tcp
        opened, closed = np.array([PANDA_OPEN]), np.array([0.0])
        off_box = cube[:2] - box[:2]
        if np.all(np.abs(off_box) < CONTAINER_INNER) and cube[2] < CONTAINER_WALL_TOP:
            if width < OPEN_ENOUGH:
                return Decision("release", s.p, R, opened)
            return Decision("retreat", np.array([*s.p[:2], CARRY_Z]), R, opened)
        held = 0.03 < width < 0.048 and float(np.linalg.norm(rel[:2])) < 0.02 and abs(float(rel[2])) < 0.025
        if held:
            if float(np.linalg.norm(off_box)) > 0.015:
                if s.p[2] < CARRY_Z - 0.02:
                    return Decision("lift", np.array([*s.p[:2], CARRY_Z]), R, closed)
                return Decision("carry", np.array([*(s.p[:2] - off_box), CARRY_Z]), R, closed)
            return Decision("lower", np.array([*(s.p[:2] - off_box), PLACE_Z]), R, closed)
        off = float(np.linalg.norm(rel[:2]))
        aligned = off < 0.01 and rot_error(R, s.R) < 0.1
        over = np.array([*(s.p[:2] + rel[:2]), 0.0])
        closing = width < OPEN_ENOUGH and off < 0.015 and abs(float(rel[2])) < 0.015
        if (aligned and abs(float(rel[2])) < 0.01) or closing:
            return Decision("close", over + np.array([0.0, 0.0, GRASP_Z]), R, closed)
        if aligned and width > OPEN_ENOUGH:
            return Decision("descend", over + np.array([0.0, 0.0, GRASP_Z]), R, opened)
        clear_z = CLEAR_Z if off > 0.01 else max(float(s.p[2]), GRASP_Z + 0.02)
        if off > 0.02 and tcp[2] < cube[2] + CUBE_HALF + 0.02:
            return Decision("approach", np.array([*s.p[:2], CLEAR_Z]), R, opened)
        return Decision("approach", over + np.array([0.0, 0.0, clear_z]), R, opened)
