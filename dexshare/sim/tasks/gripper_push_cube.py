"""``gripper_push_cube``: the Panda gripper pushes a cube across a line into a target disc."""

from __future__ import annotations

from typing import Any

import numpy as np

from dexshare.sim.base import Expert
from dexshare.sim.experts import Phase, PhaseExpert, const
from dexshare.sim.mujoco_task import MujocoTask
from dexshare.sim.tasks._common import PANDA_TCP, gripper_down

CUBE_HALF = 0.025
TARGET_RADIUS = 0.05
PUSH_WIDTH = 0.03  # gripper width while pushing: two finger pads side by side [m]
HOVER = 0.12


class GripperPushCube(MujocoTask):
    """Push the cube across the line x = 0 into the target disc (the cube cannot be lifted by pushing).

    Initial state: cube at x in [-0.18, -0.1], y in [-0.12, 0.12] [m], yaw in [-45, 45] deg; target disc centre
    (radius 0.05 m) at x in [0.1, 0.18], y in [-0.12, 0.12]; gripper pointing down, 0.12-0.2 m above the table.
    Success: the cube's centre is beyond the line (x > 0), within 0.05 m of the target centre, on the table.
    Task obs: cube position (3), cube quaternion (4), target position (2).
    """

    task_name = "gripper_push_cube"
    robot_name = "panda_gripper"
    description = "push a cube across a line into a target region"
    scene = "tasks/gripper_push_cube.xml"
    default_horizon = 200
    workspace = ((-0.4, -0.4, 0.03 + PANDA_TCP - 0.02), (0.4, 0.4, 0.5))
    task_obs_layout = (("cube_pos", 3), ("cube_quat", 4), ("target_xy", 2))
    relative_points = ("cube_pos",)

    def _task_reset(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cube = np.array([rng.uniform(-0.18, -0.1), rng.uniform(-0.12, 0.12), CUBE_HALF + 1e-4])
        yaw = rng.uniform(-np.pi / 4, np.pi / 4)
        c, s = np.cos(yaw), np.sin(yaw)
        self.set_free_pose("cube", cube, np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]))
        self.model.body("target").pos[:] = [rng.uniform(0.1, 0.18), rng.uniform(-0.12, 0.12), 0.0]
        p = np.array([rng.uniform(-0.25, -0.1), rng.uniform(-0.1, 0.1), rng.uniform(0.12, 0.2) + PANDA_TCP])
        return p, gripper_down(rng.uniform(-0.3, 0.3)), np.array([PUSH_WIDTH])

    def _task_obs(self) -> np.ndarray:
        j = self.data.joint("cube")
        return np.concatenate([j.qpos[:3], j.qpos[3:7], self.model.body("target").pos[:2]])

    def _task_state(self) -> dict[str, Any]:
        return {"cube_pos": self.data.body("cube").xpos.copy(), "target_pos": self.model.body("target").pos.copy()}

    def _task_success(self) -> bool:
        cube = self.data.body("cube").xpos
        d = float(np.linalg.norm(cube[:2] - self.model.body("target").pos[:2]))
        return bool(cube[0] > 0.0 and d < TARGET_RADIUS and cube[2] < CUBE_HALF + 0.01)

    def make_expert(self) -> Expert:
        """Stand behind the cube on the cube-target line, then push, re-aiming at the contact point each step.

        If the cube drifts off the pushing line (more than 2 cm) the expert lifts and approaches again.
        """
        push_z = 0.02 + PANDA_TCP  # finger pads at 2 cm height, below the cube's centre of mass

        def direction(info: dict[str, Any]) -> np.ndarray:
            st = info["state"]
            d = st["target_pos"][:2] - st["cube_pos"][:2]
            return d / max(float(np.linalg.norm(d)), 1e-9)

        def behind(z: float, gap: float):
            def goal(info: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
                d = direction(info)
                xy = info["state"]["cube_pos"][:2] - d * (CUBE_HALF + 0.012 + gap)
                return np.array([xy[0], xy[1], z]), gripper_down(float(np.arctan2(d[1], d[0])))

            return goal

        def off_line(info: dict[str, Any]) -> bool:
            # lateral offset of the fingers from the line through the cube along the push direction
            d = direction(info)
            rel = info["T_world_wrist"][:2, 3] - info["state"]["cube_pos"][:2]
            return abs(float(d[0] * rel[1] - d[1] * rel[0])) > 0.02 or float(d @ rel) > 0.0

        fingers = const(PUSH_WIDTH)

        def plan(info: dict[str, Any]) -> list[Phase]:
            return [
                Phase(
                    "lift",
                    lambda i: (
                        np.array([*i["T_world_wrist_cmd"][:2, 3], HOVER + PANDA_TCP]),
                        i["T_world_wrist_cmd"][:3, :3],
                    ),
                    fingers,
                    tol=0.01,
                ),
                Phase("approach", behind(HOVER + PANDA_TCP, 0.04), fingers, tol=0.006),
                Phase("descend", behind(push_z, 0.04), fingers, tol=0.004),
                Phase("push", behind(push_z, -0.03), fingers, speed=0.35, max_steps=10**6, abort=off_line, on_fail=0),
            ]

        return PhaseExpert(plan, self.config.max_dp, self.config.max_dr)
