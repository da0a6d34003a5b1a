"""``hand_pick_place``: the Allegro hand grasps a block with a power grasp and places it into a container."""

from __future__ import annotations

from typing import Any

import numpy as np

from dexshare.sim.base import Expert
from dexshare.sim._phase_legacy import Phase, PhaseExpert, const, fixed
from dexshare.sim.mujoco_task import MujocoTask
from dexshare.sim.tasks._common import body_yaw, hand_palm_down
from dexshare.sim.tasks.hand_grasp import HAND_CLOSED, HAND_OPEN, PALM_DEPTH, PALM_REACH

BLOCK_HALF = np.array([0.03, 0.05, 0.035])
CONTAINER_INNER = (0.11, 0.09)  # half x, half y of the container's inside [m]
HOVER = 0.22


class HandPickPlace(MujocoTask):
    """Grasp the block (palm down, fingers and thumb around it) and place it into the container.

    Initial state: block at x in [-0.08, 0.08], y in [-0.2, -0.08] [m], yaw in [-30, 30] deg; container centre
    at x in [-0.08, 0.08], y in [0.14, 0.2]; hand open, palm down, 0.2-0.25 m above the table.
    Success: the block's centre is inside the container (|dx| < 0.11, |dy| < 0.09 m, z < 0.06 m), the block is
    still (speed < 0.05 m/s) and the hand does not touch it.
    Task obs: block position (3), block quaternion (4), container position (3).
    """

    task_name = "hand_pick_place"
    robot_name = "allegro_right"
    description = "grasp a block with the dexterous hand and place it into a container"
    scene = "tasks/hand_pick_place.xml"
    default_horizon = 200
    workspace = ((-0.4, -0.4, 0.03), (0.4, 0.4, 0.5))
    task_obs_layout = (("block_pos", 3), ("block_quat", 4), ("container_pos", 3))
    relative_points = ("block_pos", "container_pos")

    def _task_reset(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pos = np.array([rng.uniform(-0.08, 0.08), rng.uniform(-0.2, -0.08), BLOCK_HALF[2] + 1e-4])
        yaw = rng.uniform(-np.pi / 6, np.pi / 6)
        c, s = np.cos(yaw), np.sin(yaw)
        self.set_free_pose("block", pos, np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]))
        self.model.body("container").pos[:] = [rng.uniform(-0.08, 0.08), rng.uniform(0.14, 0.2), 0.0]
        p = np.array([rng.uniform(-0.15, 0.0), rng.uniform(-0.1, 0.1), rng.uniform(0.2, 0.25)])
        return p, hand_palm_down(rng.uniform(-0.3, 0.3)), HAND_OPEN.copy()

    def _task_obs(self) -> np.ndarray:
        j = self.data.joint("block")
        return np.concatenate([j.qpos[:3], j.qpos[3:7], self.data.body("container").xpos])

    def _task_state(self) -> dict[str, Any]:
        p, R = self.body_pose("block")
        return {"block_pos": p, "block_R": R, "container_pos": self.data.body("container").xpos.copy()}

    def _task_success(self) -> bool:
        pos = self.data.body("block").xpos
        rel = pos - self.data.body("container").xpos
        still = float(np.linalg.norm(self.data.joint("block").qvel[:3])) < 0.05
        inside = abs(rel[0]) < CONTAINER_INNER[0] and abs(rel[1]) < CONTAINER_INNER[1] and pos[2] < 0.06
        return bool(inside and still and not self.robot_contacts({"block"}))

    def make_expert(self) -> Expert:
        """Palm-down power grasp: hover over the block, descend, close fingers and thumb, lift, carry, release."""
        grasp_z = 2 * BLOCK_HALF[2] + PALM_DEPTH
        place_z = grasp_z + 0.008 + 0.015

        def plan(info: dict[str, Any]) -> list[Phase]:
            st = info["state"]
            yaw = body_yaw(st["block_R"])
            R = hand_palm_down(yaw)
            f = R[:, 2]  # finger direction
            box = st["container_pos"]

            def over_block(z: float):
                return lambda i: (np.array([*(i["state"]["block_pos"][:2] - PALM_REACH * f[:2]), z]), R)

            opened, closed = const(HAND_OPEN), const(HAND_CLOSED)
            drop = np.array([*(box[:2] - PALM_REACH * f[:2]), place_z])
            return [
                Phase("approach", over_block(HOVER), opened, tol=0.01),
                Phase("descend", over_block(grasp_z), opened, tol=0.003),
                Phase("close", over_block(grasp_z), closed, min_steps=15),
                Phase("lift", fixed([*(st["block_pos"][:2] - PALM_REACH * f[:2]), HOVER], R), closed, tol=0.01),
                Phase("carry", fixed([drop[0], drop[1], HOVER], R), closed, tol=0.01),
                Phase("lower", fixed(drop, R), closed, tol=0.004),
                Phase("release", fixed(drop, R), opened, min_steps=12),
                Phase("retreat", fixed([drop[0], drop[1], HOVER], R), opened, tol=0.01, max_steps=10**6),
            ]

        return PhaseExpert(plan, self.config.max_dp, self.config.max_dr)
