"""``gripper_drawer``: the Panda gripper grasps a drawer's handle and pulls the drawer open."""

from __future__ import annotations

from typing import Any

import numpy as np

from dexshare.sim.base import Expert
from dexshare.sim.experts import Phase, PhaseExpert, const
from dexshare.sim.mujoco_task import MujocoTask
from dexshare.sim.rotations import rot_y, rot_z
from dexshare.sim.tasks._common import PANDA_OPEN, PANDA_TCP

OPEN_THRESHOLD = 0.12  # drawer opening [m] that counts as open


class GripperDrawer(MujocoTask):
    """Grasp the vertical bar handle and pull the drawer open.

    Initial state: cabinet at x in [0.12, 0.2], y in [-0.12, 0.12] [m], yaw in [-15, 15] deg, drawer closed;
    gripper open, pointing along the cabinet's +x (towards the front), 0.15-0.25 m in front of the handle.
    The drawer is a slide joint (range 0-0.18 m) with damping 3 N s/m and dry friction 1 N.
    Success: the drawer's slide joint is open more than 0.12 m.
    Task obs: handle position (3), drawer opening (1), cabinet yaw (1).
    """

    task_name = "gripper_drawer"
    robot_name = "panda_gripper"
    description = "grasp a drawer handle and pull the drawer open past 12 cm"
    scene = "tasks/gripper_drawer.xml"
    default_horizon = 150
    workspace = ((-0.5, -0.4, 0.04), (0.4, 0.4, 0.5))
    task_obs_layout = (("handle_pos", 3), ("drawer_opening", 1), ("cabinet_yaw", 1))
    relative_points = ("handle_pos",)

    def _task_reset(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        yaw = rng.uniform(-0.26, 0.26)
        self._yaw = yaw
        cab = self.model.body("cabinet")
        cab.pos[:] = [rng.uniform(0.12, 0.2), rng.uniform(-0.12, 0.12), 0.0]
        cab.quat[:] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        import mujoco

        mujoco.mj_kinematics(self.model, self.data)
        handle = self.data.site("handle").xpos.copy()
        R = self._approach_R(yaw + rng.uniform(-0.2, 0.2))
        back = rng.uniform(0.15, 0.25) + PANDA_TCP
        p = handle - R[:, 2] * back + np.array([0.0, rng.uniform(-0.05, 0.05), rng.uniform(0.03, 0.1)])
        return p, R, np.array([PANDA_OPEN])

    @staticmethod
    def _approach_R(yaw: float) -> np.ndarray:
        """Gripper pointing along heading ``yaw`` (+z_hand horizontal), fingers closing horizontally."""
        return rot_z(yaw) @ rot_y(np.pi / 2)

    def _task_obs(self) -> np.ndarray:
        return np.concatenate([self.data.site("handle").xpos, self.data.joint("drawer").qpos, [self._yaw]])

    def _task_state(self) -> dict[str, Any]:
        return {
            "handle_pos": self.data.site("handle").xpos.copy(),
            "opening": float(self.data.joint("drawer").qpos[0]),
            "cabinet_R": self.data.body("cabinet").xmat.reshape(3, 3).copy(),
        }

    def _task_success(self) -> bool:
        return bool(self.data.joint("drawer").qpos[0] > OPEN_THRESHOLD)

    def make_expert(self) -> Expert:
        """Approach the handle along the drawer axis, close on the bar, pull straight back."""

        def plan(info: dict[str, Any]) -> list[Phase]:
            st = info["state"]
            u = st["cabinet_R"][:, 0]  # into the cabinet
            R = self._approach_R(float(np.arctan2(u[1], u[0])))

            def at(offset: float):
                return lambda i: (i["state"]["handle_pos"] - u * (PANDA_TCP + offset), R)

            opened, closed = const(PANDA_OPEN), const(0.0)
            return [
                Phase("pre_grasp", at(0.08), opened, tol=0.005),
                Phase("approach", at(-0.004), opened, tol=0.003),
                Phase("close", at(-0.004), closed, min_steps=8),
                Phase("pull", at(0.2), closed, tol=0.005, speed=0.4, max_steps=10**6),
            ]

        return PhaseExpert(plan, self.config.max_dp, self.config.max_dr)
