"""``hand_hammer``: the Allegro hand picks up a hammer and strikes a nail until it is driven into a board."""

from __future__ import annotations

from typing import Any

import numpy as np

from dexshare.sim.base import Expert
from dexshare.sim._phase_legacy import Phase, PhaseExpert, const
from dexshare.sim.mujoco_task import MujocoTask
from dexshare.sim.tasks._common import body_yaw, hand_palm_down
from dexshare.sim.tasks.hand_grasp import HAND_CLOSED, HAND_OPEN, PALM_DEPTH, PALM_REACH

DRIVEN = -0.025  # nail joint position [m] that counts as driven in
HANDLE_TOP = 0.06  # height of the handle's top when the hammer lies on the table [m]
HOVER = 0.2


class HandHammer(MujocoTask):
    """Pick up the hammer by its handle and strike the nail until it is 2.5 cm deep.

    The nail sits on a slide joint (range 0 to -3.5 cm) with 6 N of dry friction and 30 N s/m of damping; it
    moves only when the hammer's head pushes it. Initial state: hammer at x in [-0.1, 0.05], y in [-0.2, -0.12]
    [m], yaw in [-20, 20] deg (head towards +y); board at x in [-0.05, 0.08], y in [0.06, 0.14]; hand open,
    palm down, 0.2-0.25 m above the table.
    Success: the nail's slide joint is below -0.025 m.
    Task obs: hammer position (3), hammer quaternion (4), hammer face position (3), nail top position (3),
    nail depth (1).
    """

    task_name = "hand_hammer"
    robot_name = "allegro_right"
    description = "pick up a hammer and strike a nail until it is driven into a board"
    scene = "tasks/hand_hammer.xml"
    default_horizon = 250
    workspace = ((-0.4, -0.4, 0.03), (0.4, 0.4, 0.5))
    task_obs_layout = (("hammer_pos", 3), ("hammer_quat", 4), ("face_pos", 3), ("nail_top", 3), ("nail_depth", 1))
    relative_points = ("hammer_pos", "face_pos", "nail_top")

    def _task_reset(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        yaw = rng.uniform(-0.35, 0.35)
        c, s = np.cos(yaw), np.sin(yaw)
        pos = np.array([rng.uniform(-0.1, 0.05), rng.uniform(-0.2, -0.12), 0.045 + 1e-4])
        self.set_free_pose("hammer", pos, np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]))
        self.model.body("board").pos[:] = [rng.uniform(-0.05, 0.08), rng.uniform(0.06, 0.14), 0.0]
        p = np.array([rng.uniform(-0.15, 0.0), rng.uniform(-0.1, 0.1), rng.uniform(0.2, 0.25)])
        return p, hand_palm_down(rng.uniform(-0.3, 0.3)), HAND_OPEN.copy()

    def _task_obs(self) -> np.ndarray:
        j = self.data.joint("hammer")
        return np.concatenate(
            [j.qpos[:3], j.qpos[3:7], self.site_pos("hammer_face"), self.site_pos("nail_top"),
             self.data.joint("nail").qpos]
        )  # fmt: skip

    def _task_state(self) -> dict[str, Any]:
        p, R = self.body_pose("hammer")
        return {
            "hammer_pos": p,
            "hammer_R": R,
            "face_pos": self.site_pos("hammer_face"),
            "nail_top": self.site_pos("nail_top"),
            "nail_depth": float(self.data.joint("nail").qpos[0]),
        }

    def _task_success(self) -> bool:
        return bool(self.data.joint("nail").qpos[0] < DRIVEN)

    def make_expert(self) -> Expert:
        """Power grasp on the handle, lift, bring the head over the nail, then strike repeatedly."""
        grasp_z = HANDLE_TOP + PALM_DEPTH

        def plan(info: dict[str, Any]) -> list[Phase]:
            st = info["state"]
            R = hand_palm_down(body_yaw(st["hammer_R"]))
            f = R[:, 2]
            grip = st["hammer_pos"][:2] - PALM_REACH * f[:2]
            opened, closed = const(HAND_OPEN), const(HAND_CLOSED)

            def over_nail(height: float):
                def goal(i: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
                    s = i["state"]
                    p = i["T_world_wrist_cmd"][:3, 3] + (s["nail_top"] - s["face_pos"])
                    p[2] = i["T_world_wrist"][2, 3] + (s["nail_top"][2] + height - s["face_pos"][2])
                    return p, R

                return goal

            return [
                Phase("approach", lambda i: (np.array([*grip, HOVER]), R), opened, tol=0.01),
                Phase("descend", lambda i: (np.array([*grip, grasp_z]), R), opened, tol=0.003),
                Phase("close", lambda i: (np.array([*grip, grasp_z]), R), closed, min_steps=15),
                Phase("lift", lambda i: (np.array([*grip, HOVER]), R), closed, tol=0.01),
                Phase("align", over_nail(0.06), closed, tol=0.004, max_steps=40),
                Phase("strike", over_nail(-0.04), closed, speed=1.0, max_steps=6, on_fail=4),
            ]

        return PhaseExpert(plan, self.config.max_dp, self.config.max_dr)
