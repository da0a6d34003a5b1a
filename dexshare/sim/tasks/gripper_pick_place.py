"""``gripper_pick_place``: the Panda gripper picks a 4 cm cube and places it into an open container."""

from __future__ import annotations

from typing import Any

import numpy as np

from dexshare.sim.base import Expert
from dexshare.sim.experts import Phase, PhaseExpert, const, fixed
from dexshare.sim.mujoco_task import MujocoTask
from dexshare.sim.tasks._common import PANDA_OPEN, PANDA_TCP, body_yaw, gripper_down, wrap_quarter

CUBE_HALF = 0.02
CONTAINER_INNER = 0.07  # half width of the container's inside [m]
CONTAINER_WALL_TOP = 0.05
HOVER = 0.25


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
        """Top-down grasp aligned with the cube's faces, carry over the container, lower, release."""
        grasp_z = CUBE_HALF + PANDA_TCP - 0.005
        place_z = 0.008 + CUBE_HALF + PANDA_TCP + 0.015

        def plan(info: dict[str, Any]) -> list[Phase]:
            st = info["state"]
            R = gripper_down(wrap_quarter(body_yaw(st["cube_R"])))
            box = st["container_pos"]
            opened, closed = const(PANDA_OPEN), const(0.0)

            def above_cube(z: float):
                return lambda i: (np.array([*i["state"]["cube_pos"][:2], z]), R)

            return [
                Phase("approach", above_cube(HOVER), opened, tol=0.01),
                Phase("descend", above_cube(grasp_z), opened, tol=0.003),
                Phase("close", above_cube(grasp_z), closed, min_steps=8),
                Phase("lift", fixed([*st["cube_pos"][:2], HOVER], R), closed, tol=0.01),
                Phase("carry", fixed([box[0], box[1], HOVER], R), closed, tol=0.01),
                Phase("lower", fixed([box[0], box[1], place_z], R), closed, tol=0.004),
                Phase("release", fixed([box[0], box[1], place_z], R), opened, min_steps=6),
                Phase("retreat", fixed([box[0], box[1], HOVER], R), opened, tol=0.01, max_steps=10**6),
            ]

        return PhaseExpert(plan, self.config.max_dp, self.config.max_dr)
